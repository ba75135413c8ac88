"""``gripper.friction: 0`` is the paper's test bit for bit: without the best-grasp
phase, the shipped configs return exactly the grasps and paths of revision 313bb5f
(``tests/data/golden_mu0.json``, written by ``tests/golden.py``)."""

import json
from pathlib import Path

import pytest
from golden import run, shipped

GOLDEN = json.loads((Path(__file__).parent / "data" / "golden_mu0.json").read_text())


@pytest.mark.parametrize("path", shipped(), ids=lambda p: p.stem)
def test_frictionless_results_are_the_papers(path):
    got = run(path, {"best_grasp": False})
    assert got == GOLDEN[path.name]
