"""One benchmark unit: a scene x experiment kind x planner, run in a fresh process.

The process sets OMPL's seed before its first sampler exists, so serial,
parallel and distributed runs give the same results for the same seeds.  It
runs ``ompl.tools.Benchmark`` on the unit's planner and returns the OMPL log
text with, per run, the run properties the log lacks (:data:`EXTRA_COLUMNS`,
and the clocks of :func:`run_clock`) and the progress samples of
:func:`progress_samples`; :mod:`.ompllog` merges the units of one experiment
into one OMPL log.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from ompl import base as ob
from ompl import geometric as og
from ompl import tools as ot
from ompl import util as ou

from ..candidates import enumerate_grasps
from ..config import parse_config
from ..ompl.goal import PathLengthObjective, pregrasp_goal
from ..plan import configured_planner
from ..planners import PLANNERS, grasp_planner, make_planner, ompl_planner_names, pipeline_class
from ..problem import build_problem
from ..quality import QualityModel
from ..warmup import guided_config, warmup

__all__ = [
    "EXTRA_COLUMNS",
    "PROGRESS_PROPERTIES",
    "experiment_name",
    "units_of",
    "run_unit",
    "run_clock",
    "grasp_history",
    "progress_samples",
]

#: Run properties added to OMPL's, with their SQLite types.
EXTRA_COLUMNS = {
    "grasp_found": "INTEGER",
    "grasp_stable": "INTEGER",
    "focus_distance": "REAL",
    "time_to_first_grasp": "REAL",
    "validity_checks": "INTEGER",
    # the clocks (run_clock): OMPL's own measurement of solve(), and the fields' share of ``time``
    "solve_time": "REAL",
    "fields_time": "REAL",
    # the best grasp of the run (NULL without one): overlap (cells) and quality
    "overlap": "REAL",
    "epsilon": "REAL",
    "robust": "REAL",
    "force_closure": "INTEGER",
}

#: Progress properties of the end-to-end runs (every planner alike), with their types.
PROGRESS_PROPERTIES = {
    "time": "REAL",
    "grasps_found": "INTEGER",
    "best_focus_distance": "REAL",
    "best_overlap": "REAL",
}


def experiment_name(scene: str, kind: str) -> str:
    """``scene.kind``: the OMPL experiment that holds every planner's runs on one problem."""
    return f"{scene}.{kind}"


def units_of(suite: dict) -> list[dict]:
    """The units of a suite (:func:`~.suite.load_suite`): every scene x experiment kind x planner.

    Only the OMPL planners have ``approach`` units: the paper's planner has no
    pre-grasp goal (it finds its grasps), and an antipodal pipeline's approach
    is its OMPL planner's.
    """
    ompl = ompl_planner_names()
    return [
        {
            "scene": scene["name"],
            "raw": scene["raw"],
            "planner": planner,
            "experiment": experiment,
            "runs": suite["runs"],
            "time_limit": suite["time_limit"],
            "seed": suite["seed"],
        }
        for scene in suite["scenes"]
        for experiment in suite["experiments"]
        for planner in suite["planners"]
        if experiment == "end_to_end" or planner in ompl
    ]


def run_unit(unit: dict) -> dict:
    """Run one unit in a fresh Python process.

    Returns
    -------
    dict
        The unit's keys, and ``log`` (the OMPL log text, None when the unit
        failed or was skipped), ``per_run`` (per run: ``properties``, the extra
        run properties, and ``progress``, the progress samples or None) and
        ``skipped`` (why there is no log, or None).
    """
    proc = subprocess.run(
        [sys.executable, "-m", "omplgrasp.benchmark", "--unit", json.dumps(unit)],
        capture_output=True,
        text=True,
        check=False,
    )
    lines = [line for line in proc.stdout.splitlines() if line.startswith("{")]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        return {
            "log": None,
            "per_run": [],
            "skipped": f"unit failed (exit {proc.returncode}): {tail}",
            **unit,
        }
    out = json.loads(lines[-1])
    out.update(unit)
    return out


# -- the clocks ------------------------------------------------------------------------------------
def run_clock(fields_s: float, solve_s: float, first_grasp_s: float | None) -> dict:
    """The clocks of one run, the same for every planner.

    Both ``time`` and ``time_to_first_grasp`` start when planning starts:
    the problem's fields (with the paper's planner's graspable-contour
    lattice) are computed first, so their time ``fields_s`` is part of both;
    the grasp enumeration of a two-phase pipeline runs inside ``solve`` and
    is part of both too.

    Parameters
    ----------
    fields_s : float
        Seconds to compute the fields (0 for the ``approach`` experiment,
        whose problem is the motion alone).
    solve_s : float
        OMPL's ``time`` of the run: the wall-clock seconds of ``solve``.
    first_grasp_s : float or None
        Seconds from the start of ``solve`` to the first stable grasp with a
        path from the start (the planner's ``stats()["first_grasp_s"]``).

    Returns
    -------
    dict
        ``time`` (``fields_s + solve_s``), ``time_to_first_grasp``
        (``fields_s + first_grasp_s``, None without a grasp), ``solve_time``
        and ``fields_time``; ``time >= time_to_first_grasp``, since the first
        grasp is found inside ``solve``.
    """
    return {
        "time": fields_s + solve_s,
        "time_to_first_grasp": None if first_grasp_s is None else fields_s + first_grasp_s,
        "solve_time": solve_s,
        "fields_time": fields_s,
    }


def grasp_history(planner: ob.Planner) -> list[tuple[float, int, float, float]]:
    """``(seconds since solve began, grasps found, best focus distance, its overlap)``
    after every change of a planner's grasps in its last solve.

    A grasp planner's ``progress()``: the paper's planner records it as it
    searches; for one without that record, such as the two-phase pipeline,
    it is made from its grasps and their times.  Empty for a plain OMPL planner.
    """
    gp = grasp_planner(planner)
    return [] if gp is None else list(gp.progress())


def progress_samples(
    history: list[tuple[float, int, float, float]], fields_s: float, total_s: float, period: float
) -> list[dict]:
    """What a planner's progress properties would have read every ``period``
    seconds of the run (as OMPL's Benchmark samples them), on the clock of
    :func:`run_clock`.

    Parameters
    ----------
    history : list
        :func:`grasp_history` of the run (times from the start of ``solve``).
    fields_s, total_s : float
        The fields' time and the run's ``time``.
    period : float
        The sampling period (the request's ``timeBetweenUpdates``).

    Returns
    -------
    list of dict
        One sample (:data:`PROGRESS_PROPERTIES`) at every multiple of
        ``period`` up to ``total_s``: before the first grasp, 0 grasps and no
        best grasp (None).
    """
    samples, i = [], 0
    state = (0, None, None)
    for k in range(1, int(total_s / period + 1e-9) + 1):
        t = round(k * period, 9)
        while i < len(history) and fields_s + history[i][0] <= t:
            state = history[i][1:]
            i += 1
        samples.append(
            {"time": t, "grasps_found": state[0], "best_focus_distance": state[1], "best_overlap": state[2]}
        )
    return samples


# -- the unit's process --------------------------------------------------------------------------
def unit_main(unit: dict) -> dict:
    """Run one unit in this process (see :func:`run_unit`); OMPL's seed is set first."""
    ou.setLogLevel(ou.LOG_ERROR)
    ou.RNG.setSeed(max(1, int(unit["seed"])))  # first thing: before any OMPL sampler exists
    raw = json.loads(json.dumps(unit["raw"]))
    raw.setdefault("planner", {})["time_limit"] = unit["time_limit"]
    cfg = parse_config(raw)
    warmup(guided_config(cfg))
    name, experiment = unit["planner"], unit["experiment"]
    end_to_end = experiment == "end_to_end"
    problem = build_problem(
        cfg, graspable_contour=pipeline_class(name).needs_graspable_contour and end_to_end
    )
    fields_s = problem.fields.time_s if end_to_end else 0.0
    ss = problem.ss if end_to_end else _approach_setup(problem, name)
    if ss is None:
        return {"log": None, "per_run": [], "skipped": "no stable grasp to approach"}
    bench = ot.Benchmark(ss, experiment_name(unit["scene"], experiment))
    req = ot.Request(
        maxTime=float(unit["time_limit"]),
        maxMem=8192.0,
        runCount=int(unit["runs"]),
        displayProgress=False,
        saveConsoleOutput=False,
    )
    runs: list[dict] = []
    checks = [0]

    def allocate(si):
        if end_to_end:  # as plan() makes it: planner.stop, and the scene's params for its own planner
            return configured_planner(cfg, si, name, seed=unit["seed"])
        return make_planner(name, si, {})

    def seed_of_run() -> int:  # the run's seed: the paper's planner's (see pre), and its quality's
        return unit["seed"] + len(runs)

    def pre(planner):
        checks[0] = problem.validity.checks
        gp = grasp_planner(planner)
        if gp is not None:
            gp.reseed(seed_of_run())

    def post(planner, run):
        gp = grasp_planner(planner)  # None: an OMPL planner of the approach
        st = gp.stats() if gp is not None else {}
        clock = run_clock(fields_s, float(run.to_dict()["time REAL"]), st.get("first_grasp_s"))
        extra = {"validity_checks": problem.validity.checks - checks[0]}
        progress = None
        if end_to_end:
            found = planner.grasps()
            check = problem.checker.check(found[0].q) if found else None
            stable = check is not None and check.stable
            extra.update(
                grasp_found=int(bool(found)),
                grasp_stable=int(stable),
                focus_distance=found[0].focus_distance if found else None,
            )
            extra["validity_checks"] += int(st.get("validity_checks", 0)) if gp.counts_own_checks else 0
            extra.update(_best_grasp_quality(problem, cfg, check if stable else None, seed_of_run()))
            progress = progress_samples(
                grasp_history(planner), fields_s, clock["time"], req.timeBetweenUpdates
            )
        if gp is not None and gp.has_search_tree:  # the wheel cannot call a Python getPlannerData
            _, parents = gp.search_tree()
            extra.update(graph_states=len(parents), graph_motions=int((parents >= 0).sum()))
        extra.update(clock)
        runs.append({"properties": extra, "progress": progress})

    bench.addPlannerAllocator(allocate)
    bench.setPreRunEvent(pre)
    bench.setPostRunEvent(post)
    bench.benchmark(req)
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "unit.log"
        bench.saveResultsToFile(str(log))
        text = log.read_text()
    return {"log": text, "per_run": runs, "skipped": None}


def _approach_setup(problem, name: str):
    """The ``approach`` problem: start to the pre-grasps of the best 50 enumerated
    grasps, with the planner's objective; None when the enumeration finds none."""
    cands = enumerate_grasps(problem.checker, problem.fields.focus)
    if not cands:
        return None
    ss = og.SimpleSetup(problem.si)
    ss.setStartState(problem.state(problem.start))
    ss.setGoal(pregrasp_goal(problem.si, problem.grasp_space, [c.pregrasp for c in cands[:50]]))
    kind = PLANNERS[name].objective
    if kind == "python":
        ss.setOptimizationObjective(PathLengthObjective(problem.si))
    elif kind == "cpp":
        ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(problem.si))
    return ss


def _best_grasp_quality(problem, cfg, check, seed: int) -> dict:
    """The ``overlap``, ``epsilon``, ``robust`` and ``force_closure`` columns of a run
    whose best grasp re-checked as ``check`` (a stable :class:`~omplgrasp.grasp.GraspCheck`,
    or None: all NULL): measured as :func:`omplgrasp.plan` measures it, with
    ``planner.seed = seed``."""
    if check is None:
        return {"overlap": None, "epsilon": None, "robust": None, "force_closure": None}
    model = QualityModel.configured(problem.checker, cfg.quality, seed)
    quality = model.measure(check)
    return {
        "overlap": _real(check.overlap),
        "epsilon": float(quality.epsilon),
        "robust": None if quality.robust is None else float(quality.robust),
        "force_closure": int(quality.force_closure),
    }


def _real(v) -> float | None:
    """A finite float, or None (NULL in the database, null in JSON)."""
    v = float(v)
    return v if math.isfinite(v) else None


def main() -> None:
    """``python -m omplgrasp.benchmark --unit JSON``: run one unit, print its result as JSON."""
    ap = argparse.ArgumentParser(description="run one benchmark unit (internal)")
    ap.add_argument("--unit", required=True)
    args = ap.parse_args()
    out = unit_main(json.loads(args.unit))
    sys.stdout.write(json.dumps(out) + "\n")
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
