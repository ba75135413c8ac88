"""Plots per scene and a Markdown report of a benchmark database.

:func:`plot` draws, per experiment kind and measure, one panel per scene
with a box per planner over its successful runs (the count ``n`` under each
box), and the success of each planner on each scene as bars labelled
``successes/runs``.  :func:`write_report` writes ``report.md``: what was run,
the clocks, a table per experiment kind (a row per scene and planner) and
the plots.
"""

from __future__ import annotations

import math
import sqlite3
from pathlib import Path

from .database import planner_order, read_runs, scene_table, succeeded

__all__ = ["plot", "write_report", "PLOTS", "CLOCKS"]

#: ``(experiment kind, run column, axis label, log scale)`` of each box plot.
PLOTS = (
    ("end_to_end", "time_to_first_grasp", "time to the first stable grasp (s)", True),
    ("end_to_end", "time", "time (s)", True),
    ("end_to_end", "focus_distance", "focus distance of the best grasp (cells)", False),
    ("approach", "time", "approach planning time (s)", True),
    ("approach", "solution_length", "approach path length (space distance)", False),
)

#: What the clocks measure (docs/BENCHMARKS.md says the same).
CLOCKS = (
    "`time` and `time_to_first_grasp` run on one clock for every planner, from the start of "
    "planning: the fields (with the paper's planner's graspable-contour lattice), any grasp "
    "enumeration and the search are inside both. `time` is the fields' time plus OMPL's own "
    "measurement of `solve` (kept as `solve_time`; the fields' share is `fields_time`); "
    "`time_to_first_grasp` is the fields' time plus the time from the start of `solve` to the "
    "first stable grasp with a path from the start, so `time >= time_to_first_grasp`. The "
    "approach experiment's problem is the motion alone: its `time` is OMPL's `solve` time."
)

_KIND_TITLE = {"end_to_end": "End to end", "approach": "Approach"}


def _colours(planners: list[str]) -> dict[str, tuple]:
    import matplotlib

    cmap = matplotlib.colormaps["tab10"]
    return {p: cmap(i % 10) for i, p in enumerate(planners)}


def plot(db: Path, out: Path) -> list[Path]:
    """Box plots per scene (:data:`PLOTS`) and success bars per scene; returns the PNGs written.

    Each figure is ``KIND_MEASURE.png`` (``KIND_success.png`` for the bars) in ``out``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = read_runs(db)
    planners = sorted({r["planner"] for r in runs}, key=planner_order)
    colour = _colours(planners)
    written = []
    for kind, metric, label, log in PLOTS:
        of_kind = [r for r in runs if r["kind"] == kind]
        scenes = list(dict.fromkeys(r["scene"] for r in of_kind))
        names = [p for p in planners if any(r["planner"] == p for r in of_kind)]
        data = {
            (s, p): [
                float(r[metric])
                for r in of_kind
                if r["scene"] == s and r["planner"] == p and succeeded(r) and r.get(metric) is not None
            ]
            for s in scenes
            for p in names
        }
        if not any(data.values()):
            continue
        cols = min(len(scenes), 4)
        rows = math.ceil(len(scenes) / cols)
        fig, axes = plt.subplots(
            rows, cols, figsize=(2.2 + 0.55 * len(names) * cols, 2.6 * rows + 0.8), squeeze=False
        )
        for ax, s in zip(axes.flat, scenes):
            _boxes(ax, s, [(p, data[(s, p)]) for p in names], colour, log)
        for ax in list(axes.flat)[len(scenes) :]:
            ax.set_visible(False)
        _legend(fig, names, colour)
        fig.supylabel(label, fontsize=9)
        fig.suptitle(
            f"{kind.replace('_', ' ')}: successful runs per scene (n under each box)", fontsize=10, y=0.99
        )
        fig.tight_layout(rect=(0, 0, 1, 0.86))
        p = out / f"{kind}_{metric}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    for kind in _KIND_TITLE:
        p = _success_bars(db, out, kind, colour, plt)
        if p is not None:
            written.append(p)
    return written


def _boxes(ax, scene: str, groups: list[tuple[str, list[float]]], colour: dict, log: bool) -> None:
    """One scene's panel: a box per planner (``groups``: planner, values), ``n`` under each;
    a log scale when ``log`` and the values span more than a factor of 10."""
    from matplotlib import ticker

    filled = [(i, values, p) for i, (p, values) in enumerate(groups) if values]
    if filled:
        box = ax.boxplot(
            [v for _, v, _ in filled],
            positions=[i for i, _, _ in filled],
            widths=0.6,
            patch_artist=True,
            medianprops={"color": "black"},
        )
        for patch, (_, _, p) in zip(box["boxes"], filled):
            patch.set_facecolor(colour[p])
        low = min(min(v) for _, v, _ in filled)
        high = max(max(v) for _, v, _ in filled)
        if log and low > 0 and high > 10 * low:
            ax.set_yscale("log")
            ax.yaxis.set_major_locator(ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
            ax.yaxis.set_major_formatter(ticker.FuncFormatter(lambda v, _: f"{v:g}"))
            ax.yaxis.set_minor_formatter(ticker.NullFormatter())
    ax.set_xticks(range(len(groups)), [f"n={len(v)}" for _, v in groups], fontsize=7)
    ax.set_xlim(-0.6, len(groups) - 0.4)
    ax.set_title(scene, fontsize=9)
    ax.tick_params(axis="y", labelsize=7)


def _legend(fig, names: list[str], colour: dict) -> None:
    from matplotlib.patches import Patch

    handles = [Patch(facecolor=colour[p], label=p) for p in names]
    fig.legend(
        handles=handles, loc="upper center", ncol=min(len(names), 4), fontsize=7, bbox_to_anchor=(0.5, 0.94)
    )


def _success_bars(db: Path, out: Path, kind: str, colour: dict, plt) -> Path | None:
    rows = scene_table(db, kind)
    if not rows:
        return None
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    names = sorted({r["planner"] for r in rows}, key=planner_order)
    cell = {(r["scene"], r["planner"]): r for r in rows}
    width = 0.8 / len(names)
    fig, ax = plt.subplots(figsize=(max(6, 0.5 * len(names) * len(scenes) + 1.5), 3.8))
    for j, p in enumerate(names):
        for i, s in enumerate(scenes):
            r = cell.get((s, p))
            if r is None:
                continue
            x = i - 0.4 + (j + 0.5) * width
            ax.bar(x, r["success_pct"], width, color=colour[p], label=p if i == 0 else None)
            ax.text(
                x,
                r["success_pct"] + 1,
                f"{r['successes']}/{r['runs']}",
                ha="center",
                va="bottom",
                fontsize=6,
                rotation=90,
            )
    ax.set_xticks(range(len(scenes)), scenes, fontsize=8, rotation=30, ha="right")
    ax.set_ylim(0, 125)
    ax.set_yticks(range(0, 101, 25))
    ax.set_ylabel("success (%)")
    ended = "a stable grasp" if kind == "end_to_end" else "a pre-grasp"
    ax.set_title(f"{kind.replace('_', ' ')}: runs that ended in {ended} (successes/runs)", fontsize=9)
    ax.legend(fontsize=7, ncol=min(len(names), 4), loc="upper center")
    fig.tight_layout()
    p = out / f"{kind}_success.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def _span(median, iqr, fmt: str) -> str:
    """``median [q1, q3]``, or "-"."""
    if median is None:
        return "-"
    return f"{median:{fmt}} [{iqr[0]:{fmt}}, {iqr[1]:{fmt}}]"


def _cell(v, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def _table(rows: list[dict], kind: str) -> list[str]:
    """A Markdown table of :func:`~.database.scene_table` rows, a row per scene and planner."""
    head = ["scene", "planner", "success", "time s, median [IQR]"]
    if kind == "end_to_end":
        head[3:3] = ["first grasp s, median [IQR]"]
        head += ["focus distance", "overlap", "epsilon", "robust"]
    else:
        head += ["path length"]

    def line(r: dict) -> str:
        cells = [
            r["scene"],
            r["planner"],
            f"{r['successes']}/{r['runs']} ({r['success_pct']:.0f}%)",
            _span(r["median_ok_time_s"], r["iqr_ok_time_s"], ".3f"),
        ]
        if kind == "end_to_end":
            cells[3:3] = [_span(r["median_first_grasp_s"], r["iqr_first_grasp_s"], ".3f")]
            cells += [
                _cell(r["median_focus_distance"], "g"),
                _cell(r["median_overlap"], ".1f"),
                _cell(r["median_epsilon"], ".4f"),
                _cell(r["median_robust"], ".2f"),
            ]
        else:
            cells.append(_cell(r["median_path_length"], ".1f"))
        return "| " + " | ".join(cells) + " |"

    scenes = {s: i for i, s in enumerate(dict.fromkeys(r["scene"] for r in rows))}  # the suite's order
    rows = sorted(rows, key=lambda r: (scenes[r["scene"]], planner_order(r["planner"])))
    return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head), *map(line, rows)]


def _about(db: Path) -> dict:
    con = sqlite3.connect(db)
    try:
        row = con.execute(
            "SELECT version, hostname, date, timelimit, runcount, seed, COUNT(*) FROM experiments"
        ).fetchone()
    finally:
        con.close()
    keys = ("version", "host", "date", "time_limit", "runs", "seed", "experiments")
    return dict(zip(keys, row))


def write_report(db: Path, out: Path, plots: list[Path], skipped: list[str] = ()) -> Path:
    """``out/report.md``: what was run, the clocks, a table per experiment kind
    (success, times with their quartiles, focus distance and quality per
    planner and scene; medians over the successful runs) and the plots."""
    from .. import __version__

    about = _about(db)
    text = [
        "# Benchmark report",
        "",
        f"omplgrasp {__version__}, {about['version']}, on {about['host']}, started {about['date']}. "
        f"{about['runs']} runs per planner and scene, {about['time_limit']:g} s per run, "
        f"seed {about['seed']}; "
        f"{about['experiments']} experiments (one per scene and experiment kind) in "
        "[benchmark.db](benchmark.db) (open it in Planner Arena); their OMPL logs are in [logs/](logs/).",
        "",
        "## Clocks",
        "",
        CLOCKS,
        "",
        "Medians, quartiles, focus distance and quality are over the successful runs: for the end-to-end "
        "experiment, runs that ended in a stable grasp; for the approach, runs that reached a pre-grasp. "
        "Focus distance (cells), overlap (cells), epsilon and robust describe the run's best grasp.",
    ]
    names = {p.name for p in plots}
    for kind, title in _KIND_TITLE.items():
        rows = scene_table(db, kind)
        if not rows:
            continue
        text += ["", f"## {title}", "", *_table(rows, kind), ""]
        for k, metric, label, _ in PLOTS:
            if k == kind and f"{kind}_{metric}.png" in names:
                text.append(f"![{label}]({kind}_{metric}.png)")
        if f"{kind}_success.png" in names:
            text.append(f"![success]({kind}_success.png)")
    if skipped:
        text += ["", "## Skipped", "", *(f"- {s}" for s in skipped)]
    path = out / "report.md"
    path.write_text("\n".join(text) + "\n")
    return path
