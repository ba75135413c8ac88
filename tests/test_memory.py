"""A long-running process does not grow: every plan's problem is freed after it.

The OMPL objects of a problem (the space information, its validity checker and
motion validator) are C++ objects that hold the Python objects attached to them;
a Python reference back from one of those to an OMPL object that owns it is a
cycle through C++ that Python's garbage collector cannot see.  These tests count
the live :class:`~omplgrasp.model.GraspModel` objects (a problem's grid model,
its largest part), which is deterministic where resident memory is not.
"""

from __future__ import annotations

import copy
import gc
import subprocess
import sys
import weakref
from pathlib import Path

import shapely
from support import BOX_CONFIG

import omplgrasp
from omplgrasp.config import parse_config
from omplgrasp.model import GraspModel
from omplgrasp.problem import build_problem
from omplgrasp.scene import Scene

ROOT = Path(__file__).resolve().parents[1]


def live_models() -> int:
    gc.collect()
    return sum(isinstance(o, GraspModel) for o in gc.get_objects())


def test_fifty_plans_leave_no_problem_alive():
    cfg = parse_config(BOX_CONFIG)
    before = live_models()
    refs = []
    for _ in range(50):
        result = omplgrasp.plan(cfg)
        assert result.status == "exact_solution"
        refs.append(weakref.ref(result.model))
        del result
        assert live_models() == before  # not one more per plan
    assert not any(r() for r in refs)


def test_two_phase_plans_and_a_problem_driven_by_hand_are_freed():
    before = live_models()
    for name in ("rrtconnect", "antipodal_rrtconnect"):
        raw = copy.deepcopy(BOX_CONFIG)
        raw["planner"].update(name=name, time_limit=1.0)
        for _ in range(3):
            omplgrasp.plan(parse_config(raw))
        assert live_models() == before, name
    problem = build_problem(parse_config(BOX_CONFIG))
    ref = weakref.ref(problem.model)
    problem.ss.setGoal(problem.pregrasp_goal(k=2))
    from ompl import geometric as og

    problem.ss.setPlanner(og.RRTConnect(problem.si))
    problem.ss.solve(1.0)
    del problem
    gc.collect()
    assert ref() is None


def test_replanner_frames_keep_at_most_the_current_problem():
    rp = omplgrasp.Replanner(parse_config(BOX_CONFIG))
    before = live_models()
    searched = 0
    for i in range(12):
        scene = Scene.from_polygons(shapely.box(48 + i, 50, 68 + i, 70), shape=(120, 120))
        result = rp.plan(target=scene.target, obstacles=scene.obstacles)
        assert result.status == "exact_solution"
        searched += not result.stats["reused"]
        del result
        assert live_models() <= before + 1  # the last frame's problem, kept for the next
    assert searched >= 8  # frames that built a new problem
    del rp
    assert live_models() == before


def test_a_script_that_plans_prints_no_nanobind_leaks():
    script = (
        "import omplgrasp\n"
        "r = omplgrasp.plan(omplgrasp.load_config('configs/paper_fig3_far.yaml'))\n"
        "print(r.status)\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "exact_solution"
    assert "leaked" not in run.stderr, run.stderr[:2000]
