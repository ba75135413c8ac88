"""The seeded RRT-Connect's tree: its nearest-node array grown by doubling holds every node."""

from __future__ import annotations

import numpy as np

from omplgrasp.ompl.space import motion_distances
from omplgrasp.planners import connect


def test_the_tree_finds_the_nearest_of_all_its_nodes_as_it_grows_past_its_capacity():
    rng = np.random.default_rng(3)
    tree = connect._Tree(rng.uniform(0, 100, (3, 4)))
    for n in range(200):
        q = rng.uniform(0, 100, 4)
        assert tree.add(q, int(rng.integers(len(tree.q)))) == n + 3
        probe = rng.uniform(0, 100, 4)
        want = int(np.argmin(motion_distances(np.array(tree.q), probe, 7.0)))
        assert tree.nearest(probe, 7.0) == want
    # a branch runs from its node to one of the roots
    branch = tree.branch(len(tree.q) - 1)
    assert branch[0] is tree.q[-1] and any(branch[-1] is r for r in tree.q[:3])
