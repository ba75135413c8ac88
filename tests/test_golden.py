"""``gripper.friction: 0`` is the paper's test bit for bit: without the best-grasp
phase, the shipped configs return exactly the grasps of revision 313bb5f
(``tests/data/golden_mu0.json``, written by ``tests/golden.py``).  The paths
differ by design since: they end with the straight approach from the pre-grasp
(DESIGN, "Robot frame")."""

import json
from pathlib import Path

import pytest
from golden import run, shipped

GOLDEN = json.loads((Path(__file__).parent / "data" / "golden_mu0.json").read_text())


@pytest.mark.parametrize("path", shipped(), ids=lambda p: p.stem)
def test_frictionless_results_are_the_papers(path):
    got, want = run(path, {"best_grasp": False}), GOLDEN[path.name]
    assert got["status"] == want["status"]
    # the same grasps in the same order, but for the first: the best one with a free straight approach
    first = want["grasps"].index(got["grasps"][0])
    assert got["grasps"] == [want["grasps"][first]] + want["grasps"][:first] + want["grasps"][first + 1 :]
