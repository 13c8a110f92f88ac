"""gymnax is imported without its renderers' plotting libraries
(``qjax.envs._gymnax``), and they still work once used."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def _run(code: str) -> str:
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_a_task_is_built_without_importing_seaborn_and_pyplot_which_still_work():
    out = _run(
        """
        import sys
        import matplotlib
        matplotlib.use("Agg")
        import jax
        import qjax
        qjax.Study(jax.random.key(0), qjax.Config(), 2)  # builds CartPole-v0
        assert "gymnax" in sys.modules
        for name in ("seaborn", "matplotlib.pyplot"):
            print(name, type(sys.modules[name]).__name__)
        for name in ("pandas", "scipy.stats"):
            print(name, name in sys.modules)
        # A user's import gets the stand-in, which imports the real module
        # on first use and hands sys.modules back to it.
        import seaborn as sns
        print("palette", len(sns.color_palette("deep", 3)))
        print("seaborn", type(sys.modules["seaborn"]).__name__)
        import matplotlib.pyplot as plt
        figure = plt.figure()
        print("figure", type(figure).__name__)
        print("pyplot", sys.modules["matplotlib.pyplot"] is matplotlib.pyplot)
        # gymnax's own modules keep the stand-ins, which answer as the real ones.
        from gymnax.environments.bsuite import catch
        print("catch", catch.plt.figure is plt.figure)
        """
    )
    assert out.split("\n")[:4] == [
        "seaborn Deferred",
        "matplotlib.pyplot Deferred",
        "pandas False",
        "scipy.stats False",
    ], out
    assert "palette 3" in out and "seaborn module" in out, out
    assert "figure Figure" in out and "pyplot True" in out, out
    assert "catch True" in out, out


def test_a_process_that_imported_them_first_keeps_them():
    out = _run(
        """
        import sys
        import seaborn
        import qjax
        from qjax.envs._gymnax import import_gymnax
        import_gymnax()
        print(sys.modules["seaborn"] is seaborn,
              type(sys.modules["matplotlib.pyplot"]).__name__)
        """
    )
    assert out.split() == ["True", "module"], out


def test_the_module_examples_run():
    import doctest

    from qjax.envs import _gymnax

    assert doctest.testmod(_gymnax).failed == 0
