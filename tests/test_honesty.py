"""Trust: ``infeasible`` only with a proof, every search watches the clock, OMPL stays quiet.

* a lattice without a grasp is ``exhausted`` (not a proof) and the reason says
  what it covered; the unreachable target is still ``infeasible``;
* the up-front "too wide" lattice and the two-phase enumeration stop when the
  termination condition says so (counted calls, not the clock) and report
  ``timeout`` with what they covered;
* concurrent ``plan()`` calls in threads print none of OMPL's info lines.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import threading
import time

import pytest
import shapely
import shapely.affinity
from ompl import base as ob
from ompl import util as ou
from support import GRIPPER, SMALL_GRIPPER, write_yaml

import omplgrasp
from omplgrasp.candidates import BATCH_POSES, enumerate_grasps, enumerate_lattice
from omplgrasp.cli import main
from omplgrasp.config import parse_config
from omplgrasp.feasibility import diagnose
from omplgrasp.gripper import Gripper
from omplgrasp.plan import plan, run_problem
from omplgrasp.problem import GraspProblem, build_problem
from omplgrasp.result import STATUSES
from omplgrasp.scene import Scene
from omplgrasp.warmup import warmup

NOT_A_PROOF = "this does not prove that none exists"


@pytest.fixture(scope="module", autouse=True)
def warm():
    return warmup()


def _counted(n: int):
    """A termination function that says stop from its ``n + 1``-th call on."""
    calls = iter(range(n))
    return lambda: next(calls, None) is None


# -- a grasp exists, the lattice misses it ------------------------------------------------

#: A 20 x 80 bar turned by 45 degrees: its stable grasps close across the bar, at
#: about 45 (or 225) degrees; a lattice of 4 orientations (0, 90, 180, 270) holds none.
_BAR = shapely.affinity.rotate(shapely.box(60, 30, 80, 110), 45, origin=(70, 70))
_BAR_RAW = {
    "scene": {"polygons": {"shape": [160, 160], "target": _BAR.wkt}},
    "gripper": {**GRIPPER, "max_opening": 40},
    "start": [125, 135, 0.0, 40],
    "planner": {"name": "rrtconnect", "time_limit": 5.0, "orientations": 4},
}


def _bar_config(**planner):
    raw = copy.deepcopy(_BAR_RAW)
    raw["planner"].update(planner)
    return parse_config(raw)


def test_the_bar_has_grasps_off_a_four_orientation_lattice():
    problem = build_problem(_bar_config())
    assert not enumerate_grasps(problem.checker, problem.fields.focus, orientations=4)
    assert enumerate_grasps(problem.checker, problem.fields.focus, orientations=8)


def test_two_phase_lattice_without_a_grasp_is_exhausted_not_infeasible():
    cfg = _bar_config()
    res = run_problem(build_problem(cfg), cfg)
    assert res.status == "exhausted" and not res.grasps
    assert res.reason.startswith("no stable grasp on the enumeration lattice (4 orientations, spacing 1 cell")
    assert NOT_A_PROOF in res.reason
    assert f"{res.stats['poses']} poses tried" in res.reason and res.stats["poses"] > 0
    assert res.stats["orientations_searched"] == 4


def test_the_papers_planner_grasps_the_bar():
    cfg = _bar_config(name="potential_bfs", params={"max_grasps": 1}, time_limit=30.0)
    res = run_problem(build_problem(cfg), cfg)
    assert res.solved, (res.status, res.reason)


def test_command_line_exit_code_of_an_exhausted_lattice_is_1(tmp_path, capsys):
    path = write_yaml(tmp_path / "bar.yaml", _BAR_RAW)
    out = tmp_path / "r.json"
    assert main(["plan", str(path), "--json", str(out), "--quiet"]) == 1
    doc = json.loads(out.read_text())
    assert doc["status"] == "exhausted" and NOT_A_PROOF in doc["reason"]
    assert doc["reason_code"] in ("too_wide", "lattice_exhausted")
    assert capsys.readouterr().err == ""


# -- proofs stay proofs ----------------------------------------------------------------------

_RING = "POLYGON ((40 40, 80 40, 80 80, 40 80, 40 40), (44 44, 76 44, 76 76, 44 76, 44 44))"
_SMALL_RAW = {
    "scene": {"polygons": {"shape": [120, 120], "target": [[50, 50], [70, 50], [70, 70], [50, 70]]}},
    "gripper": SMALL_GRIPPER,
    "start": [60, 20, 0.0, 40],
    "planner": {"name": "potential_bfs", "time_limit": 5.0, "seed": 1},
}


def _small_config(scene: dict | None = None, **planner):
    raw = copy.deepcopy(_SMALL_RAW)
    raw["scene"]["polygons"].update(scene or {})
    raw["planner"].update(planner)
    return parse_config(raw)


def _wide_config(target: str):
    """A target wider than the small gripper's 40-cell opening in every direction."""
    raw = copy.deepcopy(_SMALL_RAW)
    raw["scene"]["polygons"] = {"shape": [140, 140], "target": target}
    raw["start"] = [70, 20, 0.0, 40]
    return parse_config(raw)


@pytest.mark.parametrize("name", ["potential_bfs", "rrtconnect"])
def test_enclosed_target_is_infeasible_with_its_proof(name):
    target = [[55, 55], [65, 55], [65, 65], [55, 65]]
    cfg = _small_config({"target": target, "obstacles": [_RING]}, name=name)
    res = run_problem(build_problem(cfg), cfg)
    assert res.status == "infeasible" and not res.grasps
    assert res.reason.startswith("unreachable: the target is enclosed by obstacles")
    assert NOT_A_PROOF not in res.reason


def test_enclosure_is_not_claimed_for_a_gripper_the_proof_does_not_cover():
    """Parts under sqrt(2) cells across could slip between two occupied cells:
    no "unreachable" proof for them, the search decides."""
    from omplgrasp.feasibility import proof_applies

    target = [[55, 55], [65, 55], [65, 65], [55, 65]]
    cfg = _small_config({"target": target, "obstacles": [_RING]})
    problem = build_problem(cfg)
    assert proof_applies(problem.gripper)
    assert diagnose(problem) is not None
    thin = copy.deepcopy(SMALL_GRIPPER) | {"finger_thickness": 1.2}
    problem = GraspProblem(problem.scene, Gripper(**thin), start=cfg.start)
    assert not proof_applies(problem.gripper)
    assert diagnose(problem) is None


def test_too_wide_target_is_exhausted_and_says_what_was_searched():
    cfg = _wide_config("POLYGON ((35 35, 95 35, 95 95, 35 95, 35 35))")
    res = run_problem(build_problem(cfg), cfg)
    assert res.status == "exhausted" and not res.grasps
    assert res.reason.startswith("too wide: the target is wider than gripper.max_opening (40 cells)")
    assert "(36 orientations, spacing 1 cell, 3 openings" in res.reason and NOT_A_PROOF in res.reason


def test_exhausted_search_of_the_papers_planner_is_not_a_proof():
    """A pocket walled in on every side but for a one-cell slit (free space leaks
    out, the gripper does not): the search runs out of configurations."""
    frame = shapely.box(2, 2, 22, 22).difference(shapely.box(4, 4, 20, 20))
    frame = frame.difference(shapely.box(11.5, 1, 12.5, 5))
    scene = Scene.from_polygons(shapely.box(30, 30, 35, 35), [frame], shape=(40, 40))
    gripper = Gripper(finger_length=6, finger_thickness=1.5, palm_thickness=1.5, min_opening=0, max_opening=6)
    problem = GraspProblem(scene, gripper, start=(12.0, 12.0, 0.0, 6.0))
    assert diagnose(problem) is None  # the slit lets free space out: no proof up front
    cfg = _small_config(time_limit=30.0)
    res = run_problem(problem, cfg)
    assert res.status == "exhausted" and not res.grasps
    assert res.reason.startswith("the search exhausted the configurations reachable on its lattice")
    assert f"{res.stats['expansions']} expansions" in res.reason and NOT_A_PROOF in res.reason


def test_every_status_is_documented():
    assert set(STATUSES) == {"exact_solution", "timeout", "exhausted", "infeasible", "invalid_start"}


# -- the clock --------------------------------------------------------------------------------


def test_enumeration_stops_when_the_termination_condition_says_so():
    """3600 orientations; the condition says stop at its 4th call: 3 batches run."""
    cfg = _small_config(name="rrtconnect", orientations=3600)
    problem = build_problem(cfg)
    res = run_problem(problem, cfg, termination=_counted(3))
    assert res.status == "timeout" and not res.grasps
    during = "no stable grasp within the time limit: it came during the grasp enumeration ("
    assert res.reason.startswith(during)
    searched = res.stats["orientations_searched"]
    assert 0 < searched < 3600 and f"({searched} of 3600 orientations" in res.reason
    assert 0 < res.stats["poses"] <= 3 * BATCH_POSES
    assert f"{res.stats['poses']} poses tried" in res.reason


def test_enumeration_stops_on_the_time_limit():
    """The same through the default timed condition (nothing asserted on the clock)."""
    cfg = _small_config(name="rrtconnect", orientations=3600, time_limit=0.2)
    res = run_problem(build_problem(cfg), cfg)
    assert res.status == "timeout" and "of 3600 orientations" in res.reason
    assert res.reason_code == "time_limit" and res.reason_code is omplgrasp.Reason.TIME_LIMIT
    assert res.stats["orientations_searched"] < 3600


def test_enumerate_lattice_reports_what_it_covered():
    problem = build_problem(_small_config())
    full = enumerate_lattice(problem.checker, problem.fields.focus, orientations=12)
    assert full.complete and full.covered == 12 and full.candidates
    assert full.describe() == f"12 orientations, spacing 1 cell, 3 openings, {full.poses} poses tried"
    assert [c.q for c in full.candidates] == [
        c.q for c in enumerate_grasps(problem.checker, problem.fields.focus, orientations=12)
    ]
    cut = enumerate_lattice(problem.checker, problem.fields.focus, orientations=12, stop=_counted(2))
    assert not cut.complete and cut.covered < 12 and cut.poses < full.poses
    assert cut.describe().startswith(f"{cut.covered} of 12 orientations")


def test_too_wide_test_stops_when_the_termination_condition_says_so():
    """The up-front lattice (one batch per orientation here) stops at the 3rd call."""
    cfg = _wide_config(shapely.Point(70, 70).buffer(30).wkt)
    res = run_problem(build_problem(cfg), cfg, termination=_counted(2))
    assert res.status == "timeout" and not res.grasps
    assert "up-front grasp lattice search" in res.reason and "(2 of 36 orientations" in res.reason


# -- OMPL's log level under concurrent plan() calls ----------------------------------------------


def test_concurrent_plans_print_no_ompl_info(capfd):
    """Two threads plan at once, round after round: a short plan enters first and
    leaves while a longer one runs (the one restoring OMPL's level under the other
    is the race).  OMPL writes on file descriptor 1 itself: capfd sees it."""
    level = ou.getLogLevel()
    # the control: at LOG_INFO, OMPL's lines do reach the captured descriptor
    problem = build_problem(_small_config(name="rrtconnect"))
    ou.setLogLevel(ou.LOG_INFO)
    try:
        problem.ss.solve(ob.PlannerTerminationCondition(_counted(1)))
    finally:
        ou.setLogLevel(level)
    assert "Info:" in capfd.readouterr().out

    short = _small_config(params={"max_grasps": 1})
    longer = [_small_config(name="rrtconnect"), _small_config(name="rrt", orientations=24)]
    rounds = 4
    barrier = threading.Barrier(2)
    results, errors = [], []

    def work(cfgs, delay):
        try:
            for _ in range(rounds):
                barrier.wait()
                time.sleep(delay)
                for c in cfgs:
                    results.append(plan(c).status)
        except BaseException as exc:  # reported below
            errors.append(exc)
            barrier.abort()

    ou.setLogLevel(ou.LOG_INFO)
    try:
        threads = [
            threading.Thread(target=work, args=([short], 0.0)),
            threading.Thread(target=work, args=(longer, 0.002)),
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        after = ou.getLogLevel()
    finally:
        ou.setLogLevel(level)
    assert not errors, errors
    assert results.count("exact_solution") == 3 * rounds, results
    captured = capfd.readouterr()
    assert "Info:" not in captured.out, captured.out[:2000]
    assert "Warning:" not in captured.err, captured.err[:2000]
    assert after == ou.LOG_INFO  # the last to leave put the level back


def test_plan_restores_the_log_level():
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_WARN)
    try:
        plan(_small_config(params={"max_grasps": 1}))
        assert ou.getLogLevel() == ou.LOG_WARN
    finally:
        ou.setLogLevel(level)


@pytest.mark.parametrize("potential", ["paper", "navigation", "combined"])
def test_papers_planner_stops_when_the_whole_target_lattice_holds_no_grasp(potential):
    """An L of arms 50 cells wide (the opening is 40): not nearly convex, so the up-front
    "too wide" test passes it by; the best-grasp phase's lattice over the whole target
    finds no grasp and the search ends there, not at the time limit.  Guided, too: the
    guide's goals were only those near the start's component, and it joined none, so the
    rescue enumerates the whole target."""
    ell = "POLYGON ((10 10, 60 10, 60 80, 130 80, 130 130, 10 130, 10 10))"
    cfg = _wide_config(ell).with_planner("potential_bfs", time_limit=60.0, params={"potential": potential})
    cfg = dataclasses.replace(cfg, start=(105.0, 30.0, 0.0, 40.0))
    res = run_problem(build_problem(cfg), cfg)
    assert res.status == "exhausted" and not res.grasps
    assert res.reason.startswith("no stable grasp on a lattice over the whole target (36 orientations")
    assert NOT_A_PROOF in res.reason
