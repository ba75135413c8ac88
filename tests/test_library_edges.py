"""Rough edges of the library a user meets (issue 22, "bugs and warts"): the first-grasp
mode searches on past a grasp without a verified path; ``plan`` and ``plan_all`` repeat
for a seed in one process even when the rescue's RRT-Connect runs; numpy arrays are
taken wherever lists are; library errors name parameters, not command-line options;
every public error is exported."""

from __future__ import annotations

import copy
import importlib
import inspect
import json

import numpy as np
import pytest
from ompl import base as ob
from support import BOX_CONFIG, SMALL_GRIPPER, run_cli, write_yaml

import omplgrasp
from omplgrasp import errors
from omplgrasp.config import parse_config
from omplgrasp.ompl.validity import verify_path
from omplgrasp.planners import make_planner
from omplgrasp.problem import build_problem


def box(x, y, w, h):
    return [[x, y], [x + w, y], [x + w, y + h], [x, y + h]]


# -- first grasp only ---------------------------------------------------------------------


def test_first_grasp_mode_searches_on_past_a_grasp_without_a_verified_path():
    # a top-down gripper (no palm) from the automatic start: the first stable grasp the
    # search meets has no verified path through its pre-grasp; it used to end the run
    # as no_verified_path after 79 expansions of a 30 s limit
    cfg = {
        "scene": {"polygons": {"shape": [200, 200], "target": [[50, 50], [90, 60], [60, 95]]}},
        "gripper": {"finger_length": 30, "finger_thickness": 6, "palm_thickness": 0, "max_opening": 60},
        "start": "auto",
        "planner": {"stop": "first", "time_limit": 30.0},
    }
    res = omplgrasp.plan(cfg)
    assert res.solved, (res.status, res.reason)
    problem = build_problem(parse_config(cfg))
    assert verify_path(problem, res.path) < 0
    assert np.allclose(res.path[-1], res.grasps[0].q)


def test_a_grasp_the_verifier_refuses_does_not_end_the_first_grasp_mode():
    problem = build_problem(parse_config(copy.deepcopy(BOX_CONFIG)))
    planner = make_planner("potential_bfs", problem.si, {"first_grasp_only": True})
    asked = []

    def verify(found):
        asked.append(found.q)
        return len(asked) > 1  # the first grasp has "no path"

    planner.set_grasp_verifier(verify)
    problem.ss.setPlanner(planner)
    calls = iter(range(100_000))
    problem.ss.solve(ob.PlannerTerminationCondition(lambda: next(calls, None) is None))
    assert len(asked) == 2 and not np.allclose(asked[0], asked[1])
    assert [g.q for g in planner.grasps()] == [asked[1]]
    assert planner.stats()["unverified_grasps"] == 1


def test_first_grasps_without_any_verified_path_say_so(monkeypatch):
    plan_module = importlib.import_module("omplgrasp.plan")
    monkeypatch.setattr(plan_module, "_verifier", lambda problem, planner, cfg: lambda found: False)
    cfg = parse_config(copy.deepcopy(BOX_CONFIG) | {"planner": {"stop": "first"}})
    calls = iter(range(300))  # the termination condition is asked about once a batch of expansions
    res = plan_module.run_problem(build_problem(cfg), cfg, termination=lambda: next(calls, None) is None)
    assert not res.solved and res.status == "timeout"
    assert res.reason_code == "no_verified_path" and "stable grasp(s) have none" in res.reason


# -- the same result for a seed, rescue included --------------------------------------------

#: A wall between the start and the target: after one batch of expansions without a grasp
#: (join_after 1) the best-grasp phase cannot join the lattice's grasps to the tree by
#: straight motions, and RRT-Connect reaches a pre-grasp from the start.
WALLED = {
    "scene": {
        "polygons": {"shape": [160, 160], "target": box(110, 60, 16, 20), "obstacles": [box(78, 0, 8, 128)]}
    },
    "gripper": SMALL_GRIPPER,
    "start": [30, 30, 0.0, 40],
    "planner": {"time_limit": 60.0, "stop": "first", "params": {"join_after": 1}},
}


def _outcome(res):
    return res.status, [g.q for g in res.grasps], res.path.tolist()


def test_a_rescued_plan_repeats_in_one_process():
    # OMPL's RRTConnect drew from OMPL's process-wide generator: the second path differed
    first, second = omplgrasp.plan(copy.deepcopy(WALLED)), omplgrasp.plan(copy.deepcopy(WALLED))
    assert first.solved
    assert _outcome(first) == _outcome(second)


@pytest.fixture(scope="module")
def walled_picks():
    """One ``plan_all`` of :data:`WALLED` in this process, for the tests that repeat it."""
    return omplgrasp.plan_all(copy.deepcopy(WALLED), progress=lambda line: None)


def _picks(result):
    return [(e.label, e.order, e.retreat, *_outcome(e.result)) for e in result.objects]


def test_plan_all_repeats_in_one_process(walled_picks):
    again = omplgrasp.plan_all(copy.deepcopy(WALLED), progress=lambda line: None)
    assert walled_picks.picks
    assert _picks(walled_picks) == _picks(again)


def _timeless(doc):
    """A JSON document without its clock readings (keys ending in ``_s``)."""
    if isinstance(doc, dict):
        return {k: _timeless(v) for k, v in doc.items() if not k.endswith("_s")}
    if isinstance(doc, list):
        return [_timeless(v) for v in doc]
    return doc


def test_plan_all_on_the_command_line_repeats(tmp_path, walled_picks):
    """A fresh process writes the document of the run in this one (after the tests before it)."""
    cfg = write_yaml(tmp_path / "walled.yaml", WALLED)
    proc = run_cli("plan", str(cfg), "--all", "--json", "-", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc.pop("config") == str(cfg.resolve())
    assert doc["picked"] >= 1
    assert _timeless(doc) == _timeless(json.loads(json.dumps(walled_picks.to_dict())))


def test_the_rescue_with_another_seed_gives_a_valid_path():
    other = copy.deepcopy(WALLED)
    other["planner"]["seed"] = 7
    res = omplgrasp.plan(other)
    assert res.solved and verify_path(build_problem(parse_config(copy.deepcopy(WALLED))), res.path) < 0


# -- numpy arrays wherever lists are ---------------------------------------------------------


def test_numpy_arrays_and_scalars_are_taken_where_lists_and_numbers_are():
    raw = copy.deepcopy(BOX_CONFIG)
    transform = [[0.0, -0.001, 0.4], [-0.001, 0.0, 0.1]]
    lists = parse_config(copy.deepcopy(raw) | {"camera": {"transform": transform}})
    raw["scene"]["polygons"]["target"] = np.array(raw["scene"]["polygons"]["target"])
    raw["scene"]["polygons"]["shape"] = np.array(raw["scene"]["polygons"]["shape"])
    raw["scene"]["focus"] = np.array([[60.0, 60.0]])
    raw["gripper"] = {k: np.int64(v) for k, v in raw["gripper"].items()}
    raw["camera"] = {"transform": np.array(transform)}
    arrays = parse_config(raw, path=None)
    assert arrays.camera == lists.camera and arrays.gripper == lists.gripper
    res = omplgrasp.plan(raw, start=np.array([60.0, 20.0, 0.0, 40.0]))
    assert res.solved and res.start == (60.0, 20.0, 0.0, 40.0)
    near = omplgrasp.plan(copy.deepcopy(BOX_CONFIG), start={"near": np.array([60.0, 20.0, 0.0])})
    assert near.solved
    rp = omplgrasp.Replanner(copy.deepcopy(BOX_CONFIG), start=np.array([60.0, 20.0, 0.0, 40.0]))
    assert rp.cfg.start == (60.0, 20.0, 0.0, 40.0)


# -- errors ----------------------------------------------------------------------------------


def test_every_public_error_is_exported():
    public = [
        name
        for name, obj in inspect.getmembers(errors, inspect.isclass)
        if issubclass(obj, errors.OmplgraspError) and obj.__module__ == errors.__name__
    ]
    assert "OutputError" in public
    for name in public:
        assert getattr(omplgrasp, name) is getattr(errors, name)
        assert name in omplgrasp.__all__


def test_library_errors_name_parameters_not_options(tmp_path):
    pytest.importorskip("rosbags")
    from omplgrasp.export import write_bag

    doc = omplgrasp.plan(copy.deepcopy(BOX_CONFIG)).to_dict()
    (tmp_path / "bag").mkdir()
    with pytest.raises(errors.OutputError) as info:
        write_bag(doc, tmp_path / "bag")
    message = str(info.value)
    assert message.startswith("write_bag: path: ") and "already exists" in message
    assert "--" not in message
