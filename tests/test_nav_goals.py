"""The navigation function's goal cells, their candidates and the wave seeded from them
are those of every pair (goal cell, candidate) whose motion is free, however few of the
pairs the build tests up front (:class:`omplgrasp.navwave.GoalCandidates`)."""

from __future__ import annotations

import math

import numpy as np
from test_navigation import _pegs_config

from omplgrasp import motion
from omplgrasp.config import parse_config
from omplgrasp.navwave import GoalCandidates
from omplgrasp.planners.guide import NAV_SLACK
from omplgrasp.planners.potential_bfs import navigation_of
from omplgrasp.problem import build_problem


def _every_pair(nav, fargs):
    """``(cell, candidate)`` of every free cell next to a pre-grasp whose centre reaches it freely."""
    space = nav.space
    kk, (_, hh, ww) = space.orientations, space.free.shape
    pairs = []
    for n, c in enumerate(nav.candidates):
        pre = np.asarray(c.pregrasp, float)
        k0, j0, i0 = space.index(pre)
        base = k0 - k0 % kk
        for dk in (-1, 0, 1):
            for dj in (-1, 0, 1):
                for di in (-1, 0, 1):
                    k, j, i = base + (k0 % kk + dk) % kk, j0 + dj, i0 + di
                    if not (0 <= j < hh and 0 <= i < ww and space.free[k, j, i]):
                        continue
                    ok = motion.motions_free(*fargs, space.centre(k, j, i)[None], pre[None])[0]
                    if ok:
                        pairs.append(((k * hh + j) * ww + i, n))
    return pairs


def test_the_goal_cells_their_candidates_and_the_wave_are_those_of_every_free_pair():
    problem = build_problem(parse_config(_pegs_config()))
    nav = navigation_of(problem, {"potential": "navigation"})
    assert isinstance(nav.goal_candidates, GoalCandidates)  # (the pairs tested when asked for)
    fargs = (problem.collider.foot, problem.collider.grid)
    pairs = _every_pair(nav, fargs)
    order: dict[int, list[int]] = {}  # goal cell -> its candidates, cells by first pair
    for cell, n in pairs:
        order.setdefault(cell, []).append(n)
    assert len(order) > 50 and len(pairs) > len(order)  # cells shared by candidates
    np.testing.assert_array_equal(nav.goal_cells, sorted(order))
    ids = dict(zip(nav.goal_cells.tolist(), nav.goal_ids.tolist()))
    assert [ids[c] for c in order] == list(range(len(order)))  # goal ids by first pair
    assert len(nav.goal_candidates) == len(order)
    for cell, cands in order.items():
        assert nav.goal_candidates[ids[cell]] == sorted(cands)
    # the wave seeded from every pair, each at its candidate's level
    space = nav.space
    focus = np.array([c.focus_distance for c in nav.candidates])
    levels = np.searchsorted(nav.scores, focus[[n for _, n in pairs]])
    k0, j0, i0 = space.index(problem.start)
    _, hh, ww = space.free.shape
    stop = (k0 * hh + j0) * ww + i0 if space.free[k0, j0, i0] else -1
    wave = space.wave(np.array([c for c, _ in pairs]), levels, stop, NAV_SLACK)
    np.testing.assert_array_equal(wave.dist1, nav.wave.dist1)
    np.testing.assert_array_equal(wave.level1, nav.wave.level1)
    assert (wave.span, wave.reached) == (nav.wave.span, nav.wave.reached)
    assert math.isfinite(nav.best_reachable(problem.start))
