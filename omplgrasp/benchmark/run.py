"""Run a suite: its units in fresh processes, one OMPL log per experiment, the
database, the plots and the report; and the ``omplgrasp benchmark`` command."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

from ..config import apply_override
from ..errors import ConfigError, OutputError
from .database import format_scene_table, format_summary, scene_table, summarize, write_database
from .ompllog import merge_logs, parse_log
from .report import plot, write_report
from .suite import load_suite
from .unit import EXTRA_COLUMNS, PROGRESS_PROPERTIES, experiment_name, run_unit, units_of

__all__ = ["run_suite", "write_logs", "run_benchmark_cli"]


def run_suite(
    suite: dict,
    out_dir: str | os.PathLike,
    *,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    progress: Callable[[int, int, dict], None] | None = None,
) -> dict:
    """Run every unit of ``suite`` and write the results to ``out_dir``.

    Parameters
    ----------
    suite : dict
        From :func:`~.suite.load_suite`.
    out_dir : path-like
        Gets ``logs/SCENE.KIND.log`` (one OMPL log per experiment; the
        folder's older ``.log`` files are removed), ``benchmark.db``,
        ``summary.json``, the plots and ``report.md``.
    jobs : int
        Units run at once by the local executor.
    executor : {"local", "dask"}
        Local processes, or a Dask distributed cluster at ``scheduler``
        (default: a local one).
    progress : callable, optional
        ``progress(done, total, result)`` after each unit.

    Returns
    -------
    dict
        :func:`~.database.summarize`'s summary with ``skipped``, the units
        that gave no log and why.
    """
    out = Path(out_dir)
    logs_dir = out / "logs"
    logs_dir.mkdir(parents=True, exist_ok=True)
    units = units_of(suite)
    order = {(u["scene"], u["experiment"], u["planner"]): i for i, u in enumerate(units)}
    results = _execute(units, jobs=jobs, executor=executor, scheduler=scheduler, progress=progress)
    results.sort(key=lambda r: order[(r["scene"], r["experiment"], r["planner"])])
    for old in logs_dir.glob("*.log"):
        old.unlink()
    logs = write_logs(results, logs_dir)
    db = out / "benchmark.db"
    if db.exists():
        db.unlink()
    skipped = [
        f"{r['scene']} {r['experiment']} {r['planner']}: {r['skipped']}" for r in results if r.get("skipped")
    ]
    summary = {"rows": []}
    if logs:
        write_database(logs, db)
        summary = summarize(db)
        write_report(db, out, plot(db, out), skipped)
    summary["skipped"] = skipped
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def write_logs(results: list[dict], folder: Path) -> list[Path]:
    """One OMPL log per experiment (scene and kind) from the units' results, in
    their order: each unit's planner block gains its extra run properties and
    progress samples (:mod:`.unit`); returns the paths written."""
    groups: dict[str, list] = {}
    for r in results:
        if not r.get("log"):
            continue
        log = parse_log(r["log"])
        (block,) = log.planners
        block.set_runs([run["properties"] for run in r["per_run"]], EXTRA_COLUMNS)
        if any(run["progress"] is not None for run in r["per_run"]):
            block.set_progress([run["progress"] or [] for run in r["per_run"]], PROGRESS_PROPERTIES)
        groups.setdefault(experiment_name(r["scene"], r["experiment"]), []).append(log)
    paths = []
    for name, logs in groups.items():
        path = folder / f"{name}.log"
        path.write_text(merge_logs(name, logs).text())
        paths.append(path)
    return paths


def _execute(units, *, jobs, executor, scheduler, progress) -> list[dict]:
    results = []
    tick = progress or (lambda done, total, unit: None)
    if executor == "dask":
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed

        client = _dask_client(scheduler) if scheduler else Client(processes=False)
        try:
            futures = [client.submit(run_unit, u, pure=False) for u in units]
            for i, fut in enumerate(dask_completed(futures), 1):
                r = fut.result()
                results.append(r)
                tick(i, len(units), r)
        finally:
            client.close()
        return results
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(run_unit, u) for u in units]
        for i, fut in enumerate(as_completed(futures), 1):
            r = fut.result()
            results.append(r)
            tick(i, len(units), r)
    return results


#: Seconds a Dask scheduler is given to answer (Dask's own default is 30).
SCHEDULER_TIMEOUT_S = 5.0


def _dask_client(scheduler: str):
    """A Dask client of the scheduler at ``scheduler``, or a one-line
    :class:`ConfigError` when it cannot be reached in :data:`SCHEDULER_TIMEOUT_S`."""
    from dask.distributed import Client

    try:
        return Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
    except (OSError, ValueError, TypeError) as exc:  # refused, timed out, or not an address
        reason = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
        raise ConfigError(
            f"--scheduler: cannot reach a Dask scheduler at {scheduler!r} in {SCHEDULER_TIMEOUT_S:g} s "
            f"({reason[:200]}); start it there, or leave --scheduler out for a local cluster"
        ) from None


# -- command line -------------------------------------------------------------------------------------
def run_benchmark_cli(args: argparse.Namespace, say: Callable[[str], None]) -> int:
    """``omplgrasp benchmark``: every value checked before anything is written or run."""
    if args.jobs < 1:
        raise ConfigError(f"--jobs: {args.jobs} must be a whole number >= 1")
    planners = [p.strip() for p in args.planners.split(",")] if args.planners is not None else None
    suite = load_suite(args.config, planners=planners, runs=args.runs, time_limit=args.time_limit)
    if getattr(args, "overrides", None):
        for scene in suite["scenes"]:
            for item in args.overrides:
                apply_override(scene["raw"], item)
    if args.executor == "dask" and args.scheduler:
        _dask_client(args.scheduler).close()  # reached before anything is written
    _output_folder(args.out)
    n = len(units_of(suite))
    say(
        f"{len(suite['scenes'])} scenes x {len(suite['planners'])} planners x {suite['runs']} runs "
        f"({n} units, {args.jobs} jobs)"
    )
    bar = _progress_bar(n, quiet=args.quiet)
    t0 = time.perf_counter()
    summary = run_suite(
        suite, args.out, jobs=args.jobs, executor=args.executor, scheduler=args.scheduler, progress=bar
    )
    if hasattr(bar, "close"):
        bar.close()
    print(format_summary(summary))
    out = Path(args.out)
    if (out / "benchmark.db").exists():
        print()
        print(format_scene_table(scene_table(out / "benchmark.db")))
        say(
            f"wrote {out / 'benchmark.db'} (open it in Planner Arena), the plots and {out / 'report.md'}; "
            f"{time.perf_counter() - t0:.0f} s"
        )
    return 0


def _output_folder(out: str) -> None:
    """Make the benchmark's output folder, or a one-line :class:`OutputError`
    (a regular file, a folder under a file, no permission)."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise OutputError(f"--out: {out!r} is not a folder; give a folder for the logs, database and plots")
    try:
        path.mkdir(parents=True, exist_ok=True)
        (path / "logs").mkdir(exist_ok=True)
    except OSError as exc:
        raise OutputError(f"--out: cannot make the folder {out!r} ({exc.strerror}); choose another") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise OutputError(f"--out: {out!r} is not a folder you can write to; choose another")


def _progress_bar(total: int, *, quiet: bool):
    if quiet or not sys.stderr.isatty():
        return lambda done, total, unit: None
    from tqdm import tqdm

    bar = tqdm(total=total, unit="unit", file=sys.stderr)

    class Tick:
        def __call__(self, done, total_, unit):
            bar.set_postfix_str(f"{unit['scene']} {unit['planner']}", refresh=False)
            bar.update(1)

        def close(self):
            bar.close()

    return Tick()
