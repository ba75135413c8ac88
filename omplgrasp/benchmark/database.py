"""The benchmark database: OMPL's SQLite schema, read back into summaries.

:func:`write_database` runs the wheel's ``ompl_benchmark_statistics`` on the
merged logs (one experiment per scene and experiment kind).  The readers
take a database without some of the extra columns (say, from an older
version) and give None ("-" in the tables) for what it lacks.
"""

from __future__ import annotations

import math
import sqlite3
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np

__all__ = [
    "write_database",
    "read_runs",
    "succeeded",
    "summarize",
    "scene_table",
    "format_summary",
    "format_scene_table",
]


def write_database(logs: list[Path], db: Path) -> None:
    """A new database ``db`` from OMPL benchmark logs (``ompl_benchmark_statistics``)."""
    if db.exists():
        db.unlink()
    subprocess.run(
        [sys.executable, "-m", "ompl.ompl_benchmark_statistics", *map(str, logs), "-d", str(db)],
        check=True,
        capture_output=True,
    )


def read_runs(db: Path) -> list[dict]:
    """Every run with its experiment's name, ``scene`` and ``kind``, and its planner's short name."""
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    try:
        rows = con.execute(
            "SELECT experiments.name AS experiment, plannerConfigs.name AS planner, runs.* FROM runs "
            "JOIN experiments ON runs.experimentid = experiments.id "
            "JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id ORDER BY runs.id"
        ).fetchall()
    finally:
        con.close()
    out = []
    for row in rows:
        r = dict(row)
        r["scene"], r["kind"] = r["experiment"].rsplit(".", 1)
        r["planner"] = r["planner"].removeprefix("geometric_")
        out.append(r)
    return out


def succeeded(run: dict) -> bool:
    """An end-to-end run that ended in a stable grasp; an approach run that reached a pre-grasp."""
    return bool(run.get("grasp_stable") if run["kind"] == "end_to_end" else run.get("solved"))


def _values(runs, key) -> list[float]:
    return [
        float(v)
        for v in (r.get(key) for r in runs)
        if v is not None and not (isinstance(v, float) and math.isnan(v))
    ]


def _median(values) -> float | None:
    return statistics.median(values) if values else None


def _iqr(values) -> tuple[float, float] | None:
    """The first and third quartiles (linear interpolation), or None without values."""
    if not values:
        return None
    q1, q3 = np.percentile(values, [25, 75])
    return float(q1), float(q3)


def _group_stats(runs: list[dict]) -> dict:
    """Success, and the medians (with quartiles of the times) over the successful runs."""
    ok = [r for r in runs if succeeded(r)]
    first, time = _values(ok, "time_to_first_grasp"), _values(ok, "time")
    return {
        "runs": len(runs),
        "successes": len(ok),
        "success_pct": 100.0 * len(ok) / len(runs),
        "median_time_s": _median(_values(runs, "time")),
        "median_ok_time_s": _median(time),
        "iqr_ok_time_s": _iqr(time),
        "median_first_grasp_s": _median(first),
        "iqr_first_grasp_s": _iqr(first),
        "median_path_length": _median(_values(ok, "solution_length")),
        "median_focus_distance": _median(_values(ok, "focus_distance")),
        "median_epsilon": _median(_values(ok, "epsilon")),
        "median_robust": _median(_values(ok, "robust")),
        "median_overlap": _median(_values(ok, "overlap")),
    }


def planner_order(planner: str) -> tuple:
    """The paper's planner first, then the others by name."""
    return (not planner.startswith("Potential"), planner)


def summarize(db: Path) -> dict:
    """Per experiment kind and planner, pooled over the scenes: success %,
    median time (of every run), and over the successful runs the median time
    to the first grasp, path length, focus distance and the best grasp's
    epsilon, robust and overlap (end-to-end runs; None for the approach)."""
    groups: dict[tuple, list[dict]] = {}
    for r in read_runs(db):
        groups.setdefault((r["kind"], r["planner"]), []).append(r)
    keys = sorted(groups, key=lambda k: (k[0], planner_order(k[1])))
    return {"rows": [{"experiment": k, "planner": p, **_group_stats(groups[(k, p)])} for k, p in keys]}


def scene_table(db: Path, kind: str = "end_to_end") -> list[dict]:
    """Per scene and planner of one experiment kind: :func:`summarize`'s numbers,
    with the quartiles of the time to the first grasp and of the time."""
    groups: dict[tuple, list[dict]] = {}
    for r in read_runs(db):
        if r["kind"] == kind:
            groups.setdefault((r["scene"], r["planner"]), []).append(r)
    return [{"scene": s, "planner": p, **_group_stats(runs)} for (s, p), runs in groups.items()]


def _f(v, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def format_scene_table(rows: list[dict]) -> str:
    """Two blocks, a row per scene and a column per planner: the first stable
    grasp (median time / success / focus distance), then the quality of the
    best grasp (median epsilon / robust / overlap)."""
    planners = sorted({r["planner"] for r in rows}, key=planner_order)
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    cell = {(r["scene"], r["planner"]): r for r in rows}
    head = f"{'scene':12} " + " ".join(f"{p[:22]:>22}" for p in planners)
    blocks = (
        (
            "first stable grasp: median s / success % / median focus distance (cells)",
            lambda r: (
                f"{_f(r['median_first_grasp_s'], '.3f')} / {r['success_pct']:.0f} / "
                f"{_f(r['median_focus_distance'], 'g')}"
            ),
        ),
        (
            "best grasp: median epsilon / median robust / median overlap (cells)",
            lambda r: (
                f"{_f(r['median_epsilon'], '.4f')} / {_f(r['median_robust'], '.2f')} / "
                f"{_f(r['median_overlap'], '.1f')}"
            ),
        ),
    )
    lines = []
    for title, text in blocks:
        if lines:
            lines.append("")
        lines += [title, head]
        for sc in scenes:
            parts = [f"{'-' if cell.get((sc, p)) is None else text(cell[(sc, p)]):>22}" for p in planners]
            lines.append(f"{sc:12} " + " ".join(parts))
    return "\n".join(lines)


def format_summary(summary: dict) -> str:
    """:func:`summarize`'s rows as a text table, then the skipped units."""
    head = (
        f"{'experiment':11} {'planner':34} {'runs':>4} {'success':>8} {'time s':>8} {'1st grasp s':>11} "
        f"{'path len':>9} {'focus d':>8} {'epsilon':>8} {'robust':>6} {'overlap':>7}"
    )
    lines = [head, "-" * len(head)]
    for r in summary["rows"]:
        lines.append(
            f"{r['experiment']:11} {r['planner'][:34]:34} {r['runs']:>4} {r['success_pct']:>7.0f}% "
            f"{_f(r['median_time_s'], '.3f'):>8} {_f(r['median_first_grasp_s'], '.3f'):>11} "
            f"{_f(r['median_path_length'], '.1f'):>9} {_f(r['median_focus_distance'], '.1f'):>8} "
            f"{_f(r['median_epsilon'], '.4f'):>8} {_f(r['median_robust'], '.2f'):>6} "
            f"{_f(r['median_overlap'], '.1f'):>7}"
        )
    for s in summary.get("skipped", []):
        lines.append(f"skipped: {s}")
    return "\n".join(lines)
