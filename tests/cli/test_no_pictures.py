"""``qjax train --no-pictures``: the run directory without its pictures, and no
plotting library imported for them."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys
import textwrap

import qjax

# gymnax's own import brings matplotlib, seaborn and scipy; what the command
# imports on top of that is what qjax asked for.
_PROBE = textwrap.dedent(
    """
    import json, sys
    import gymnax
    before = set(sys.modules)
    from qjax.cli import main
    status = main(sys.argv[1:])
    new = sorted(m.split(".")[0] for m in set(sys.modules) - before)
    print(json.dumps({"status": status, "new": sorted(set(new))}))
    """
)
PLOTTING = {"matplotlib", "seaborn", "pandas", "scipy", "PIL", "imageio"}


def test_no_pictures_draws_nothing_and_imports_no_plotting(tmp_path):
    env = dict(os.environ, JAX_PLATFORMS="cpu", QJAX_CACHE_DIR=str(tmp_path / "c"))
    root = str(pathlib.Path(qjax.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    args = ["train", "--seeds", "2", "--max-episodes", "20", "--no-pictures"]
    args += ["--no-progress", "--out", str(tmp_path / "run")]
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, *args], env=env, capture_output=True,
        text=True, timeout=1800, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["status"] == 0
    assert not PLOTTING & set(report["new"]), report["new"]
    files = {p.name for p in (tmp_path / "run").iterdir() if not p.name.startswith(".")}
    assert {"config.json", "run.json", "results.npz", "summary.json"} <= files
    assert not files & {"learning_curve.png", "policy.gif", "policy.png"}
