"""A long-running process does not grow: every plan's problem is freed after it.

The OMPL objects of a problem (the space information, its validity checker and
motion validator) are C++ objects that hold the Python objects attached to them;
a Python reference back from one of those to an OMPL object that owns it is a
cycle through C++ that Python's garbage collector cannot see.  These tests count
the live :class:`~omplgrasp.model.GraspModel` objects (a problem's grid model,
its largest part), which is deterministic where resident memory is not: every
one made during the test is held weakly (:func:`models`), and counted after
one garbage collection once the plans are done (a model that outlives its plan
is still alive then; a collection per plan cost seconds in the full suite's heap).
"""

from __future__ import annotations

import copy
import gc
import subprocess
import sys
import weakref
from pathlib import Path

import pytest
import shapely
from support import BOX_CONFIG

import omplgrasp
from omplgrasp.config import parse_config
from omplgrasp.model import GraspModel
from omplgrasp.problem import build_problem
from omplgrasp.scene import Scene

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def models(monkeypatch):
    """``live()``: the number of :class:`GraspModel` objects made during the test
    that are still alive after a garbage collection."""
    made: weakref.WeakSet = weakref.WeakSet()
    init = GraspModel.__init__

    def tracked(self, *args, **kwargs):
        init(self, *args, **kwargs)
        made.add(self)

    monkeypatch.setattr(GraspModel, "__init__", tracked)

    def live() -> int:
        gc.collect()
        return len(made)

    return live


def test_twenty_plans_leave_no_problem_alive(models):
    cfg = parse_config(BOX_CONFIG)
    refs = []
    for _ in range(20):
        result = omplgrasp.plan(cfg)
        assert result.status == "exact_solution"
        refs.append(weakref.ref(result.model))
        del result
    assert models() == 0  # not one per plan
    assert not any(r() for r in refs) and len(refs) == 20


def test_two_phase_plans_and_a_problem_driven_by_hand_are_freed(models):
    for name in ("rrtconnect", "antipodal_rrtconnect"):
        raw = copy.deepcopy(BOX_CONFIG)
        raw["planner"].update(name=name, time_limit=1.0)
        for _ in range(3):
            assert omplgrasp.plan(parse_config(raw)).solved
        assert models() == 0, name
    problem = build_problem(parse_config(BOX_CONFIG))
    ref = weakref.ref(problem.model)
    problem.ss.setGoal(problem.pregrasp_goal(k=2))
    from ompl import geometric as og

    problem.ss.setPlanner(og.RRTConnect(problem.si))
    problem.ss.solve(1.0)
    assert models() == 1
    del problem
    gc.collect()
    assert ref() is None and models() == 0


def test_replanner_frames_keep_at_most_the_current_problem(models):
    rp = omplgrasp.Replanner(parse_config(BOX_CONFIG))
    searched = 0
    for i in range(12):
        scene = Scene.from_polygons(shapely.box(48 + i, 50, 68 + i, 70), shape=(120, 120))
        result = rp.plan(target=scene.target, obstacles=scene.obstacles)
        assert result.status == "exact_solution"
        searched += not result.stats["reused"]
        del result
    assert searched >= 8  # frames that built a new problem
    # the last problem built whole and, when the last frame was tracked, that frame's
    # view of it (its own collision grid and checker); none of the frames before
    assert models() <= 2
    del rp
    assert models() == 0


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
