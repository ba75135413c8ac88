"""RRT-Connect with a seeded generator and a counted budget, for the paper's
planner's rescue (:meth:`~omplgrasp.planners.best_grasp.BestGraspPhase.connect`).

OMPL's ``RRTConnect`` draws from OMPL's process-global generator, which can be
seeded only before its first use, and a rescue bounded in seconds depends on
the machine: a search that turns to it would differ from run to run.  This
one draws from a :class:`numpy.random.Generator` the search seeds from its
``seed`` and stops after a number of samples, so the same problem and seed
give the same path in any process, on any machine.  It is Kuffner and
LaValle's RRT-Connect (a tree from the start and one from the goals, each
extended towards a sample in turn and the other connected greedily to the new
node), with the space's metric (:func:`omplgrasp.ompl.space.motion_distances`)
and every motion checked by the caller's ``motion_free``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..angles import turn, wrap
from ..ompl.space import motion_distances

__all__ = ["rrt_connect"]

#: RRT-Connect's step: this fraction of the space's extent (OMPL's default range).
RANGE_FRACTION = 0.2


class _Tree:
    """Configurations (N, 4) and their parents (-1 at a root).

    The nearest-node search reads the configurations as one array, grown by
    doubling its capacity (amortised O(1) a node, not a copy of the tree each).
    """

    def __init__(self, roots: np.ndarray):
        self.q = [np.asarray(r, float) for r in roots]
        self.parent = [-1] * len(self.q)
        self._array = np.empty((max(16, 2 * len(self.q)), 4))
        self._array[: len(self.q)] = self.q

    def add(self, q: np.ndarray, parent: int) -> int:
        n = len(self.q)
        if n == len(self._array):
            grown = np.empty((2 * n, 4))
            grown[:n] = self._array
            self._array = grown
        self._array[n] = q
        self.q.append(q)
        self.parent.append(parent)
        return n

    def nearest(self, q: np.ndarray, yaw_weight: float) -> int:
        return int(np.argmin(motion_distances(self._array[: len(self.q)], q, yaw_weight)))

    def branch(self, node: int) -> list[np.ndarray]:
        """The configurations from ``node`` to its root."""
        out = []
        while node >= 0:
            out.append(self.q[node])
            node = self.parent[node]
        return out


def _toward(a: np.ndarray, b: np.ndarray, step: float, yaw_weight: float) -> tuple[np.ndarray, bool]:
    """``b``, or the configuration ``step`` (space metric) from ``a`` towards it; whether it is ``b``."""
    dist = float(motion_distances(b[None], a, yaw_weight)[0])
    if dist <= step:
        return b, True
    dq = b - a
    dq[2] = turn(a[2], b[2])  # the arc OMPL's interpolation and the motion checks sweep
    q = a + dq * (step / dist)
    q[2] = wrap(q[2])
    return q, False


def rrt_connect(
    start: Sequence[float] | np.ndarray,
    goals: Sequence[Sequence[float]] | np.ndarray,
    *,
    is_free: Callable[[np.ndarray], bool],
    motion_free: Callable[[np.ndarray, np.ndarray], bool],
    low: Sequence[float],
    high: Sequence[float],
    yaw_weight: float,
    rng: np.random.Generator,
    samples: int,
    stop: Callable[[], bool] = lambda: False,
) -> tuple[np.ndarray, int] | None:
    """A free path from ``start`` to one of ``goals``, or None within ``samples`` samples.

    Parameters
    ----------
    start : 4 floats
        ``(x, y, theta, d)`` (cells, radians), free.
    goals : sequence of 4 floats
        The goal configurations, free.
    is_free, motion_free : callable
        The footprint test of a configuration and of the straight motion
        between two.
    low, high : 4 floats
        The bounds of the samples (cells, radians).
    yaw_weight : float
        Cells per radian of the space's metric.
    rng : numpy.random.Generator
        The only source of randomness.
    samples : int
        The budget: random samples drawn at most.
    stop : callable, optional
        Asked once per sample: True ends the search (a termination condition).

    Returns
    -------
    tuple of (N, 4) ndarray and int, or None
        The path (its motions free, from ``start`` to the goal) and the goal's
        index in ``goals``.
    """
    lo, hi = np.asarray(low, float), np.asarray(high, float)
    extent = float(np.hypot(*(hi[:2] - lo[:2])) + yaw_weight * np.pi + 0.5 * (hi[3] - lo[3]))
    step = RANGE_FRACTION * extent
    a, b = _Tree(np.array([start], float)), _Tree(np.asarray(goals, float))
    from_start = True  # a is the start's tree

    def extend(tree: _Tree, target: np.ndarray) -> tuple[int | None, bool]:
        near = tree.nearest(target, yaw_weight)
        q, reached = _toward(tree.q[near], target, step, yaw_weight)
        if not (is_free(q) and motion_free(tree.q[near], q)):
            return None, False
        return tree.add(np.array(q, float), near), reached

    for _ in range(samples):
        if stop():
            return None
        sample = lo + rng.random(4) * (hi - lo)
        new, _ = extend(a, sample)
        if new is not None:
            target = a.q[new]
            while True:  # connect the other tree greedily to the new node
                other, reached = extend(b, target)
                if other is None:
                    break
                if reached:
                    start_side, goal_side = (a, new), (b, other)
                    if not from_start:
                        start_side, goal_side = goal_side, start_side
                    path = start_side[0].branch(start_side[1])[::-1] + goal_side[0].branch(goal_side[1])[1:]
                    root = goal_side[1]
                    while goal_side[0].parent[root] >= 0:
                        root = goal_side[0].parent[root]
                    return np.array(path), root
        a, b, from_start = b, a, not from_start
    return None
