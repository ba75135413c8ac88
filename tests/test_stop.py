"""``planner.stop``: when the paper's planner returns (first grasp, converged, time limit)."""

from pathlib import Path

import pytest

from omplgrasp.config import STOPS, load_config
from omplgrasp.errors import ConfigError
from omplgrasp.plan import run_problem
from omplgrasp.problem import build_problem

FIG3_OVER = Path(__file__).resolve().parents[1] / "configs" / "paper_fig3_over.yaml"


def _run(stop: str):
    cfg = load_config(FIG3_OVER, overrides={"planner.stop": stop})
    calls = iter(range(100_000))  # counted, not the clock: the same on every machine
    return run_problem(build_problem(cfg), cfg, termination=lambda: next(calls, None) is None)


def test_converged_stops_once_the_best_grasp_no_longer_improves():
    anytime, converged = _run("time_limit"), _run("converged")
    assert anytime.solved and converged.solved
    assert len(anytime.grasps) == 16 and not anytime.stats["converged"]  # max_grasps ended it
    assert converged.stats["converged"] and len(converged.grasps) < 16
    assert converged.stats["expansions"] < anytime.stats["expansions"]
    # it lost nothing of the best (this scene's nearest grasps come early)
    assert converged.grasps[0].focus_distance == anytime.grasps[0].focus_distance


def test_first_stops_at_the_first_grasp():
    first = _run("first")
    assert first.solved and len(first.grasps) == 1


def test_stop_is_checked():
    assert STOPS == ("converged", "first", "time_limit")
    expected = "planner.stop: 'convergd' is not a stop rule; did you mean 'converged'"
    with pytest.raises(ConfigError, match=expected):
        load_config(FIG3_OVER, overrides={"planner.stop": "convergd"})
    assert load_config(FIG3_OVER).planner.stop == "converged"


def test_zero_converge_and_connect_samples_are_accepted():
    from omplgrasp.errors import PlanningError
    from omplgrasp.planners.potential_bfs import PotentialBestFirst

    assert PotentialBestFirst.check_param("converge", 0) == 0.0
    assert PotentialBestFirst.check_param("connect_samples", 0) == 0
    with pytest.raises(PlanningError, match="planner.params.fine_step: 0 must be a number > 0"):
        PotentialBestFirst.check_param("fine_step", 0)
    cfg = load_config(FIG3_OVER, overrides={"planner.params": {"converge": 0, "max_grasps": 2}})
    assert cfg.planner.params["converge"] == 0
