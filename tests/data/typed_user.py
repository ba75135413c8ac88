"""A user's script, type-checked by tests/test_typing.py (never run): the public
API as a manipulation stack uses it, with the types it must have."""

from __future__ import annotations

from typing import assert_type

import numpy as np

import omplgrasp
from omplgrasp import (
    Config,
    ConfigError,
    Grasp,
    GraspProblem,
    OmplgraspError,
    OutputError,
    PickResult,
    PlanResult,
    Reason,
    Replanner,
    Status,
    build_problem,
    load_config,
    plan,
    plan_all,
)
from omplgrasp.planners import GraspPlanner, PotentialBestFirst, make_pipeline, make_planner


def use() -> None:
    cfg = load_config("configs/paper_fig3_far.yaml", overrides={"planner.time_limit": 2.0})
    assert_type(cfg, Config)
    result = plan(cfg)
    assert_type(result, PlanResult)
    assert_type(result.status, Status)
    if result.status == "exact_solution" and result.status is Status.EXACT_SOLUTION and result.solved:
        best = result.grasps[0]
        assert_type(best, Grasp)
        x, y, theta, d = best.q
        print(x + y + theta + d, best.overlap + best.focus_distance, result.path.shape)
        if best.quality is not None and best.quality.robust is not None:
            print(best.quality.robust * 2.0)
    if result.reason_code is not None:
        assert_type(result.reason_code, Reason)
    assert_type(result.stats["time_s"], float)
    first = result.stats.get("first_grasp_s")
    print(None if first is None else first * 1000.0, result.to_json()[:10], result.to_dict()["status"])
    again = plan(
        {"scene": {"polygons": {"shape": [120, 120], "target": [[50, 50], [70, 50], [70, 70]]}}},
        start=np.array([60.0, 20.0, 0.0, 40.0]),
    )
    print(again.status.value)

    problem = build_problem(cfg)
    assert_type(problem, GraspProblem)
    paper = make_planner("potential_bfs", problem.si, {"max_grasps": 3})
    assert_type(paper, PotentialBestFirst)
    pipeline = make_pipeline("rrtconnect", problem.si)
    assert_type(pipeline, GraspPlanner)
    problem.ss.setPlanner(paper)

    replanner = Replanner(cfg)
    frame = replanner.plan(obstacles=np.zeros((10, 10), bool), start=(1.0, 2.0, 0.0, 40.0))
    assert_type(frame, PlanResult)

    picks = plan_all(cfg)
    assert_type(picks, PickResult)
    assert_type(picks.stats["plans"], int)
    for entry in picks.picks:
        print(entry.order, entry.label, entry.result.status, entry.retreat)

    try:
        omplgrasp.plan("missing.yaml")
    except OutputError as exc:
        print(exc.errno)
    except ConfigError as exc:
        print(exc.problems)
    except OmplgraspError as exc:
        print(str(exc))
