"""The performance page's tables, generated from ``benchmarks/*.json``.

Each table names once the machine, the date and the command that wrote its
file (``machine``, ``date`` and ``command`` in the JSON; ``benchmarks/bench.py``
records them in ``machine``, ``defaults.py`` per section). Figures are medians
of the runs the file holds, as the scripts compute them.
"""

from __future__ import annotations

import json
import math
import pathlib
from collections.abc import Callable
from typing import Any

from qjax_text import escape, table

ROOT = pathlib.Path(__file__).resolve().parents[2]
BENCH = ROOT / "benchmarks"


def _load(name: str) -> dict:
    return json.loads((BENCH / name).read_text())


def _rows_named(rows: list[str] | str) -> str:
    return ", ".join(rows) if isinstance(rows, list) else rows


def _where(machine: dict) -> str:
    return (
        f"{machine.get('cpu_count')} CPU cores ({machine.get('processor')},"
        f" {machine.get('platform')}), Python {machine.get('python')},"
        f" JAX {machine.get('jax')}"
    )


def _provenance(data: dict, *, date: str | None = None, command: str | None = None):
    machine = data.get("machine", {})
    if isinstance(machine, dict):
        where = _where(machine)
        date = date or machine.get("date")
        command = command or machine.get("command")
    else:
        where = str(machine) if machine else "not recorded"
    date = date or data.get("date") or "not recorded"
    command = command or data.get("command")
    # Rows measured again by a later, partial run (bench.py --task-ids).
    merges = machine.get("merged", []) if isinstance(machine, dict) else []
    merged = [
        f":rows measured again: {escape(_rows_named(m['rows']))}"
        f" on {escape(m['date'])} by ``{m['command']}``"
        # A partial run on another machine says which.
        + (
            ""
            if m.get("jax") is None or _where(m) == where
            else f", {escape(_where(m))}"
        )
        for m in merges
    ]
    return [
        f":machine: {escape(where)}",
        f":date: {escape(date)}",
        f":command: ``{command}``" if command else ":command: not recorded",
        *merged,
        "",
    ]


def _f(value: Any, digits: int = 2, scale: float = 1.0) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, (int, float)):
        return f"{value / scale:,.{digits}f}"
    return escape(str(value))


def _mega(value: Any) -> str:
    return _f(value, 2, 1e6)


def _times(value: Any) -> str:
    text = _f(value, 2)
    return f"{text}x" if text else ""


def _config(config: dict) -> str:
    if not config:
        return "``Config()``"
    args = ", ".join(f"{k}={v!r}" for k, v in config.items())
    return f"``Config({args})``"


# --- benchmarks/results.json ----------------------------------------------------------


def study() -> list[str]:
    data = _load("results.json")
    header = (
        "seeds",
        "loops",
        "compile (s)",
        "run (s)",
        "end to end (s)",
        "M transitions/s",
        "work on stopped seeds",
        "peak RSS (MiB)",
    )
    rows = []
    for key, loops in (("study", "fused"), ("study_kernel_by_kernel", "kernels")):
        for r in data.get(key, []):
            rows.append(
                (
                    f"{r['num_seeds']:,}",
                    loops,
                    _f(r.get("compile_s"), 1),
                    _f(r.get("run_s")),
                    _f(r.get("end_to_end_s"), 1),
                    _mega(r.get("transitions_per_s")),
                    _f(100 * r["wasted_fraction"], 0) + "%",
                    _f(r.get("peak_rss_mib"), 0),
                )
            )
    return (
        _provenance(data)
        + [f"``qjax.study`` of ``{escape(data.get('config', ''))}``.", ""]
        + table(header, rows)
    )


def baselines() -> list[str]:
    data = _load("results.json")
    rows = []
    article = data.get("article", {})
    if article:
        rows.append(
            (
                "the article's Python loop on Gymnasium",
                f"{article['num_seeds']:,}",
                _mega(article["transitions_per_s"]),
            )
        )
    gymnax = data.get("gymnax_random", {})
    if gymnax:
        rows.append(
            (
                "gymnax's CartPole stepped by random actions (vmap)",
                f"{gymnax['num_seeds']:,}",
                _mega(gymnax["env_steps_per_s"]),
            )
        )
    vmapped = data.get("vmap_train", {})
    if vmapped:
        rows.append(
            (
                "``jax.vmap(qjax.train)``",
                f"{vmapped['num_seeds']:,}",
                _mega(vmapped["transitions_per_s"]),
            )
        )
    c_loop = data.get("c_loop", {})
    if c_loop and "transitions_per_s" in c_loop:
        rows.append(
            (
                "the article's learner in C"
                f" (``c_loop.c``, {c_loop['threads']} threads)",
                f"{c_loop['num_seeds']:,}",
                _mega(c_loop["transitions_per_s"]),
            )
        )
    out = _provenance(data) + table(("baseline", "seeds", "M transitions/s"), rows)
    ratios = data.get("ratios", {})
    if ratios:
        names = {
            "over_article": "article's loop",
            "over_gymnax_random": "random stepping",
            "over_vmap_train": "vmap(train)",
            "over_c_loop": "C loop",
        }
        header = ("largest study", *(f"over the {n}" for n in names.values()))
        rows = [
            (
                "fused" if key == "study" else "kernel by kernel",
                *(_times(value.get(k)) for k in names),
            )
            for key, value in ratios.items()
        ]
        out += ["The largest study's rate over each baseline's:", ""]
        out += table(header, rows)
    return out


def startup() -> list[str]:
    data = _load("results.json")
    start = data.get("startup", {})
    keys = (
        ("launch_s", "launch"),
        ("import_s", "import"),
        ("setup_s", "setup"),
        ("compile_s", "compile"),
        ("run_s", "run"),
        ("result_s", "result"),
        ("wall_s", "wall"),
    )
    rows = [
        (
            cache,
            f"{start[cache]['num_seeds']:,}",
            *(_f(start[cache].get(k)) for k, _ in keys),
        )
        for cache in ("cold", "warm")
        if cache in start
    ]
    if not rows:
        return []
    header = ("compile cache", "seeds", *(f"{name} (s)" for _, name in keys))
    return _provenance(data) + table(header, rows)


# --- benchmarks/results_tasks.json ----------------------------------------------------


def tasks() -> list[str]:
    data = _load("results_tasks.json")
    header = (
        "config",
        "seeds",
        "M transitions/s",
        "over random stepping",
        "over NumPy",
        "over the C loop",
        "return, last 100 (C's)",
        "date",
    )
    rows = []
    for r in data.get("tasks", []):
        config = dict(r.get("config", {}))
        cap = r.get("max_episodes_cap")
        name = _config(config) + (f", {cap:,} episodes" if cap else "")
        c_return = r.get("c_last_100_return")
        learned = _f(r.get("last_100_return"))
        if learned and c_return is not None:
            learned += f" ({_f(c_return)})"
        rows.append(
            (
                name,
                f"{r['num_seeds']:,}",
                _mega(r.get("transitions_per_s")),
                _times(r.get("over_random_stepping")),
                _times(r.get("over_numpy")),
                _times(r.get("over_c_loop")),
                learned,
                escape(r.get("date", data["machine"].get("date", ""))),
            )
        )
    out = _provenance(data) + table(header, rows)
    frozen = data.get("c_loop_frozenlake")
    if frozen:
        out += [
            "FrozenLake-v1's study against its hand-written C loop"
            f" (``c_loop_frozenlake.c``, {frozen['num_seeds']:,} seeds,"
            f" {frozen['threads']} threads): the study"
            f" {_mega(frozen.get('study_transitions_per_s'))} M transitions/s, the"
            f" C loop {_mega(frozen.get('transitions_per_s'))} M"
            f" ({_times(frozen.get('study_over_c_loop'))}).",
            "",
        ]
    blackjack = data.get("blackjack")
    if blackjack:
        out += [
            "Blackjack-v1 against Gymnasium's tutorial loop, per episode: the"
            f" study {_f(blackjack.get('study_episodes_per_s'), 0)} episodes/s,"
            f" the tutorial {_f(blackjack.get('python_episodes_per_s'), 0)}"
            f" ({_times(blackjack.get('over_python'))}).",
            "",
        ]
    return out


# --- benchmarks/results_threads.json, results_n_steps.json ----------------------------


def threads() -> list[str]:
    data = _load("results_threads.json")
    header = (
        "config",
        "seeds",
        "run (s), one thread per core",
        "run (s), one thread",
        "one over default",
    )
    rows = [
        (
            _config(r.get("config", {})),
            f"{r['num_seeds']:,}",
            _f(r["default"].get("run_s")),
            _f(r["one"].get("run_s")),
            _times(r.get("one_over_default")),
        )
        for r in data.get("threads", [])
    ]
    return _provenance(data) + table(header, rows)


def n_steps() -> list[str]:
    data = _load("results_n_steps.json")
    rows = [
        (
            str(r["n"]),
            f"{r['num_seeds']:,}",
            _f(r.get("setup_s")),
            _f(r.get("compile_s")),
        )
        for r in data.get("n_steps", [])
    ]
    return _provenance(data) + table(
        ("n", "seeds", "setup (s)", "cold compile (s)"), rows
    )


# --- benchmarks/defaults.json, presets.json ----------------------------------------


def _score(r: dict) -> str:
    if r.get("median") is None:
        return ""
    return f"{r['score']} {_f(r['median'])} ({_f(r['worst'])}, {_f(r['best'])})"


def defaults() -> list[str]:
    data = _load("defaults.json")
    header = (
        "task",
        "table",
        "greedy score: median (worst, best)",
        "threshold",
        "seeds at threshold",
        "episodes (median)",
        "wall (s)",
    )
    rows = [
        (
            f"``{r['env_id']}``",
            f"{r['rows']:,} x {r['actions']}",
            _score(r),
            _f(r.get("threshold")),
            (
                f"{r['seeds_reaching_threshold']} of {data.get('num_seeds')}"
                if r.get("seeds_reaching_threshold") is not None
                else ""
            ),
            _f(r.get("median_episodes"), 0),
            _f(r.get("wall_s"), 1),
        )
        for r in data.get("tasks", [])
    ]
    intro = [
        f"{data.get('num_seeds')} seeds of ``qjax.Config(env_id=X)``, then"
        f" {data.get('eval_episodes')} greedy episodes per seed.",
        "",
    ]
    return (
        _provenance(
            data, date=data.get("tasks_date"), command=data.get("tasks_command")
        )
        + intro
        + table(header, rows)
    )


def algorithms() -> list[str]:
    data = _load("defaults.json")
    header = (
        "algorithm",
        "task",
        "exact greedy score: median (worst, best)",
        "optimum",
        "fraction of optimum: median, worst",
        "online return, last 100",
        "wall (s)",
    )
    rows = []
    for r in data.get("algorithms", []):
        exact = r.get("exact") or {}
        rows.append(
            (
                f"``{r['algorithm']}``",
                f"``{r['env_id']}``",
                _score(exact | {"score": exact.get("score", r.get("score"))})
                if exact
                else _score(r),
                _f(exact.get("optimum"), 3),
                (
                    f"{_f(exact.get('median_fraction'), 3)},"
                    f" {_f(exact.get('worst_fraction'), 3)}"
                    if exact
                    else ""
                ),
                _f(r.get("online_return_last_100")),
                _f(r.get("wall_s"), 1),
            )
        )
    intro = [
        f"{data.get('num_seeds')} seeds of ``qjax.Config(env_id=X, algorithm=name)``"
        " with the task's defaults; each seed's greedy policy scored exactly.",
        "",
    ]
    return (
        _provenance(
            data,
            date=data.get("algorithms_date"),
            command=data.get("algorithms_command"),
        )
        + intro
        + table(header, rows)
    )


def presets() -> list[str]:
    data = _load("presets.json")
    header = (
        "preset",
        "task",
        "optimum",
        "median value",
        "fraction of optimum: median, worst",
        "seeds at 90%, 95%, 99%",
        "cold, warm wall (s)",
    )
    rows = [
        (
            f"``{r['preset']}``",
            f"``{r['env_id']}``",
            _f(r.get("optimum"), 3),
            _f(r.get("median_value"), 3),
            f"{_f(r.get('median_fraction'), 3)}, {_f(r.get('worst_fraction'), 3)}",
            ", ".join(
                f"{100 * r[k]:.0f}%"
                for k in ("share_at_0.90", "share_at_0.95", "share_at_0.99")
                if r.get(k) is not None
            ),
            f"{_f(r.get('cold_wall_s'), 1)}, {_f(r.get('warm_wall_s'), 1)}",
        )
        for r in data.get("presets", [])
    ]
    intro = [
        f"{data.get('num_seeds')} seeds of ``qjax.preset(name)``; each seed's"
        " greedy policy measured exactly with ``qjax.greedy_value``.",
        "",
    ]
    return _provenance(data) + intro + table(header, rows)


# --- benchmarks/layouts.json, layouts_algorithms.json -------------------------------


def _median(runs: list[dict], key: str) -> float | None:
    values = sorted(r[key] for r in runs if key in r)
    return values[len(values) // 2] if values else None


def _layouts(name: str) -> list[str]:
    data = _load(name)
    layouts = sorted({layout for row in data["rows"].values() for layout in row})
    header = (
        "row",
        *(f"{layout}: compile / run (s) / M transitions/s" for layout in layouts),
    )
    rows = []
    for label, by_layout in data["rows"].items():
        cells = []
        for layout in layouts:
            runs = by_layout.get(layout, [])
            done = [r for r in runs if "timed_out_s" not in r]
            if not done:
                cells.append("stopped" if runs else "")
                continue
            cells.append(
                f"{_f(_median(done, 'compile_s'), 1)} / {_f(_median(done, 'run_s'))}"
                f" / {_mega(_median(done, 'transitions_per_s'))}"
            )
        rows.append((escape(label), *cells))
    note = [escape(data["note"]), ""] if data.get("note") else []
    intro = [f"{data.get('num_seeds'):,} seeds per study; medians of the runs.", ""]
    return _provenance(data) + intro + note + table(header, rows)


TABLES: dict[str, Callable[[], list[str]]] = {
    "study": study,
    "baselines": baselines,
    "startup": startup,
    "tasks": tasks,
    "threads": threads,
    "n_steps": n_steps,
    "defaults": defaults,
    "algorithms": algorithms,
    "presets": presets,
    "layouts": lambda: _layouts("layouts.json"),
    "layouts_algorithms": lambda: _layouts("layouts_algorithms.json"),
}


def lines(which: str | None = None) -> list[str]:
    if which not in TABLES:
        raise ValueError(f"qjax-benchmarks: {which!r} is not one of {sorted(TABLES)}")
    return TABLES[which]()
