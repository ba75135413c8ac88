"""Unit tests of the paper's planner's search strategies, each against a small
hand-made reference (issue 11 item 7): the step rule, the lattice key, the
compiled heap and its epochs (backtracking), retraction, the random walk out of
a local minimum and the local search around a grasp.

The planner objects are built as the package builds them (``build_problem``,
``make_planner``, ``setup``) and the search is the public
:class:`~omplgrasp.planners.search.GraspSearch` on the planner's
:attr:`~omplgrasp.planners.potential_bfs.PotentialBestFirst.context`, as
``PotentialBestFirst.solve`` runs it; nothing here looks at the clock
(counted termination conditions).
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest
from ompl import base as ob
from support import BOX_CONFIG, SMALL_GRIPPER

from omplgrasp.candidates import focus_distance
from omplgrasp.config import parse_config
from omplgrasp.plan import verify_path
from omplgrasp.planners import PotentialBestFirst, lattice, make_planner
from omplgrasp.planners.bfs_params import TABLE, Settings
from omplgrasp.planners.context import GraspSet, NavigationCounters, SearchContext, SearchCounters
from omplgrasp.planners.search import GraspSearch, SearchOutcome
from omplgrasp.problem import build_problem

#: A stable grasp of BOX_CONFIG's box (x, y 50..70): fingers up (+y), on its left
#: and right faces, the centre 12 cells below the focus point (the box's centre).
BOX_GRASP = (60.0, 48.0, 0.0, 21.0)


def _search(cfg_raw: dict | None = None, params: dict | None = None):
    """``(problem, planner, search)``: the planner set up on the problem of the
    config mapping and a search from the problem's start, as ``solve`` makes it."""
    problem = build_problem(parse_config(copy.deepcopy(cfg_raw or BOX_CONFIG)))
    planner = make_planner("potential_bfs", problem.si, dict(params or {}))
    assert isinstance(planner, PotentialBestFirst)
    problem.ss.setPlanner(planner)
    problem.ss.setup()  # PotentialBestFirst.setup(): the resolved parameters, the search's context
    search = GraspSearch(planner.context)
    search.begin(np.array(problem.start, float))
    return problem, planner, search


def _never():
    return ob.PlannerTerminationCondition(lambda: False)


def _counted(n: int):
    calls = iter(range(n))
    return ob.PlannerTerminationCondition(lambda: next(calls, None) is None)


def _motion_ok(problem, q1, q2) -> bool:
    """The problem's own motion check (its OMPL motion validator)."""
    return bool(problem.si.checkMotion(problem.state(q1), problem.state(q2)))


# -- 1. the step rule ----------------------------------------------------------------------------


def test_steps_fine_at_the_contour_coarse_far_and_a_multiple_between():
    # fine 1, coarse 8: the intermediate band (4, 30] has room for multiples 2..8
    _, planner, s = _search(params={"coarse_step": 8.0, "near_distance": 4.0, "far_distance": 30.0})
    p = planner.params()
    th, dd, cth = p["theta_step"], p["d_step"], p["coarse_theta_step"]
    assert (p["fine_step"], p["coarse_step"], p["near_distance"], p["far_distance"]) == (1.0, 8.0, 4.0, 30.0)
    assert dd == 2.0 and cth != 8 * th  # distinct, so that the bands tell apart
    fine = (1.0, th, dd, True)
    coarse = (8.0, cth, 8 * dd, False)

    def mult(k):
        return (float(k), k * th, k * dd, False)

    expected = {
        0.0: fine,
        2.5: fine,
        4.0: fine,  # near <= near_distance: fine, and the fingers may close
        4.5: mult(2),  # floor(4.5 / 2) = 2: the step is at most half the border distance
        5.0: mult(2),
        7.9: mult(3),
        10.0: mult(5),
        15.0: mult(7),
        16.0: mult(8),  # capped at the coarse step ...
        30.0: mult(8),  # ... with the fine rotation's multiple, not the coarse rotation
        30.5: coarse,  # beyond far_distance: coarse
        1e9: coarse,
        math.inf: coarse,  # no face point reached
    }
    for near, want in expected.items():
        got = s.steps(near)
        assert got[3] is want[3], near
        assert got[:3] == pytest.approx(want[:3]), near
    # after the coarse lattice ran out (fine_all) every step is fine
    fine_all = s.params._replace(fine_all=True)
    for near in expected:
        assert tuple(lattice.steps(near, fine_all)) == pytest.approx(fine), near


def test_steps_with_the_default_parameters():
    _, planner, s = _search()
    p = planner.params()
    # the small gripper: finger 20 -> coarse round(20 / 6) = 3, near 2 * 3, far = finger length
    assert (p["coarse_step"], p["near_distance"], p["far_distance"]) == (3.0, 6.0, 20.0)
    th, dd = p["theta_step"], p["d_step"]
    assert s.steps(6.0)[:3] == pytest.approx((1.0, th, dd)) and s.steps(6.0)[3] is True
    # with near_distance = 2 coarse steps the band between already moves x, y by the coarse step
    for near in (6.5, 10.0, 20.0):
        assert s.steps(near)[:3] == pytest.approx((3.0, 3 * th, 3 * dd)), near
        assert s.steps(near)[3] is False
    assert s.steps(20.5)[:3] == pytest.approx((3.0, p["coarse_theta_step"], 3 * dd))


# -- 2. the lattice key ---------------------------------------------------------------------------


def _lattice(s):
    """``(q0, fine, theta_step, n_theta, d_unit)``: the lattice the search's keys index."""
    p = s.params
    return s.q0, p.fine, p.theta_step, p.n_theta, p.d_step / 2


def _unpack(key: int) -> tuple[int, int, int, int]:
    """The reference layout: 21 bits of x, 21 of y, 12 of theta, 10 of d (high to low)."""
    u = int(key) % (1 << 64)
    return u >> 43, (u >> 22) & ((1 << 21) - 1), (u >> 10) & ((1 << 12) - 1), u & ((1 << 10) - 1)


def test_lattice_key_packs_the_lattice_indices():
    _, planner, s = _search()
    q0, fine, th, n_theta, d_unit = _lattice(s)
    assert d_unit == planner.params()["d_step"] / 2 and n_theta == round(2 * math.pi / th)

    def point(i, j, t, k):
        return np.array([q0[0] + i * fine, q0[1] + j * fine, q0[2] + t * th, q0[3] + k * d_unit])

    idx = [
        (i, j, t, k)
        for i in (-3, -1, 0, 1, 2)
        for j in (-2, 0, 1, 3)
        for t in (-2, -1, 0, 1, 5, n_theta // 2 - 1)
        for k in (-20, -1, 0, 1, 4)
    ]
    keys = {}
    for i, j, t, k in idx:
        key = s.key(point(i, j, t, k))
        assert key == lattice.lattice_key(point(i, j, t, k), q0, fine, th, n_theta, d_unit)
        # round trip through the reference layout
        assert _unpack(key) == (i + (1 << 20), j + (1 << 20), t % n_theta, k + (1 << 9)), (i, j, t, k)
        keys[key] = (i, j, t, k)
    assert len(keys) == len(idx)  # distinct points, distinct keys
    # a field at its extremes does not spill into its neighbours
    big = (1 << 20) - 1
    for i, j, t, k in [
        (big, 0, 0, 0),
        (-big, 0, 0, 0),
        (0, big, 0, 0),
        (0, -big, 0, 0),
        (0, 0, 0, 511),
        (0, 0, 0, -511),
    ]:
        assert _unpack(s.key(point(i, j, t, k))) == (i + (1 << 20), j + (1 << 20), 0, k + (1 << 9))


def test_lattice_key_same_cell_and_wrapped_orientation():
    _, _, s = _search()
    q0, fine, th, n_theta, d_unit = _lattice(s)
    q = q0 + np.array([5 * fine, -7 * fine, 3 * th, -4 * d_unit])
    key = s.key(q)
    # the same lattice point: within less than half a step on every axis ...
    assert s.key(q + np.array([0.49 * fine, -0.49 * fine, 0.49 * th, 0.49 * d_unit])) == key
    # ... and the orientation one turn either way (the key wraps theta)
    for turns in (-2, -1, 1, 3):
        assert s.key(q + np.array([0, 0, turns * 2 * math.pi, 0])) == key, turns
    # the next lattice point on each axis is another key
    for axis, step in enumerate((fine, fine, th, d_unit)):
        e = np.zeros(4)
        e[axis] = step
        assert s.key(q + e) != key and s.key(q - e) != key, axis
    # one step below the start's orientation is the last orientation, not a new one
    assert _unpack(s.key(q0 - np.array([0, 0, th, 0])))[2] == n_theta - 1
    assert s.key(q0 - np.array([0, 0, th, 0])) == s.key(q0 + np.array([0, 0, (n_theta - 1) * th, 0]))


def test_expand_keys_are_the_keys_of_its_neighbours():
    _, _, s = _search()
    root = s.add(s.q0, -1)
    nbrs, ok, vg, near, keys = s.expand(root)
    # x and y both ways; the rotations take the palm off the grid, the opening is at its
    # maximum and far from the target the fingers do not close
    assert ok.tolist() == [True] * 4 + [False] * 4
    for k in np.flatnonzero(ok):
        assert keys[k] == s.key(nbrs[k])
    assert len(set(keys[ok].tolist())) == int(ok.sum())


# -- 3. the heap and its epochs --------------------------------------------------------------------


def _heap(n=64):
    return np.empty(n), np.zeros(n, np.int64)


def test_heap_pops_the_smallest_key_first_ties_by_node():
    hk, hn = _heap()
    pairs = [
        (5.0, 0),
        (3.0, 1),
        (8.0, 2),
        (1.0, 3),
        (9.0, 4),
        (2.0, 5),
        (7.0, 6),
        (3.0, 7),
        (-4.5, 8),
        (3.0, 9),
    ]
    size = 0
    for key, node in pairs:
        size = lattice.heap_push(hk, hn, size, key, node)
    assert size == len(pairs)
    out = []
    while size:
        node, size = lattice.heap_pop(hk, hn, size)
        out.append(int(node))
    assert out == [n for _, n in sorted(pairs)] == [8, 3, 5, 1, 7, 9, 0, 6, 2, 4]


def test_heap_interleaved_pushes_and_pops():
    hk, hn = _heap()
    ref: list[tuple[float, int]] = []
    size = 0
    rng = np.random.default_rng(5)
    popped = []
    for step in range(200):
        if ref and rng.random() < 0.45:
            node, size = lattice.heap_pop(hk, hn, size)
            want = min(ref)
            ref.remove(want)
            popped.append((int(node), want[1]))
        else:
            key, node = float(rng.integers(0, 20)), step
            size = lattice.heap_push(hk, hn, size, key, node)
            ref.append((key, node))
        assert size == len(ref)
    assert len(popped) > 50 and all(a == b for a, b in popped)


def test_push_restart_pops_before_the_older_frontier_then_backtracks():
    """A new epoch's nodes pop first whatever their Vg; when that branch is a
    dead end, the search resumes from the best node of the older frontier."""
    hk, hn = _heap()
    counters = np.zeros(lattice.N_COUNTERS, np.int64)
    counters[lattice.C_SINCE] = 17
    span = 1000.0

    def push(vg, node):  # as best_first pushes a new node
        counters[lattice.C_HEAP] = lattice.heap_push(
            hk, hn, counters[lattice.C_HEAP], vg - counters[lattice.C_EPOCH] * span, node
        )

    def pop():
        node, counters[lattice.C_HEAP] = lattice.heap_pop(hk, hn, counters[lattice.C_HEAP])
        return int(node)

    assert lattice.push_restart(hk, hn, counters, 10.0, 0, span) == 10.0 - span
    assert counters[lattice.C_EPOCH] == 1 and counters[lattice.C_SINCE] == 0
    assert pop() == 0
    push(20.0, 1)
    push(15.0, 2)
    push(30.0, 3)
    assert pop() == 2  # best first
    push(12.0, 4)
    # a restart (after a grasp's retraction, or a random walk) from node 5 with a far higher Vg
    counters[lattice.C_SINCE] = 9
    assert lattice.push_restart(hk, hn, counters, 500.0, 5, span) == 500.0 - 2 * span
    assert counters[lattice.C_EPOCH] == 2 and counters[lattice.C_SINCE] == 0
    assert pop() == 5
    push(400.0, 6)
    push(450.0, 7)
    assert pop() == 6
    # node 6 is a dead end (nothing pushed): its sibling of the same epoch, then the older
    # frontier in the order of its potentials
    assert [pop(), pop(), pop(), pop()] == [7, 4, 1, 3]
    assert counters[lattice.C_HEAP] == 0


def test_best_first_resumes_from_the_best_open_node_after_a_dead_end():
    problem, planner, s = _search()
    tree, counters = s.tree, s.tree.counters
    s.hk, s.hn = _heap(4096)
    counters[lattice.C_HEAP] = 0
    root = s.add(s.q0, -1)
    assert tree.near[root] > planner.params()["close_distance"]  # no grasp test on the way
    best = s.restart_from(root)
    info = np.full(5, np.nan)

    def step(best):
        n0 = tree.n
        state = lattice.SearchState(tree.q, tree.parent, tree.vg, tree.near, s.hk, s.hn, counters)
        event, node, best = lattice.best_first(
            state, s.visited, s.closed, s.q0, s.params, best, 1, problem.checker.kernel, s.pot.kernel, info
        )
        assert event == lattice.EV_BUDGET and node == -1
        return list(range(n0, tree.n)), best

    children, best = step(best)
    assert len(children) == 4 and all(tree.parent[c] == root for c in children)  # x, y both ways
    # the hand reference: the children by potential (ties by node)
    order = sorted(children, key=lambda c: (tree.vg[c], c))
    first, second = order[0], order[1]
    assert tree.vg[first] < tree.vg[root]  # the start is no local minimum
    # make the best child a dead end: its lattice neighbours all seen before
    nbrs, ok, _, _, keys = s.expand(first)
    assert ok.any()
    for k in np.flatnonzero(ok):
        s.visited[int(keys[k])] = True
    new, best = step(best)
    assert new == []  # the dead end was expanded: nothing new
    assert counters[lattice.C_EXP] == 2
    new, best = step(best)
    assert new and all(tree.parent[c] == second for c in new)  # backtracked to the next best
    # a restart from a node of the older frontier (the worst child) goes before every other
    worst = order[-1]
    s.restart_from(worst)
    new, best = step(best)
    assert new and all(tree.parent[c] == worst for c in new)


# -- 4. retraction ----------------------------------------------------------------------------------


def test_retraction_moves_up_the_potential_and_opens():
    problem, planner, s = _search()
    p = planner.params()
    assert problem.checker.check(BOX_GRASP).stable
    g = s.add(np.array(BOX_GRASP), -1)
    end = s.retract(g)
    path = s.tree.path(end)
    nodes = list(range(g, s.tree.n))
    assert end == nodes[-1] and len(path) == len(nodes) and np.array_equal(path, s.tree.q[nodes])
    assert np.array_equal(path[0], BOX_GRASP)
    assert s.counters.retractions == 1
    # every motion free by the problem's motion check, and the whole path by verify_path
    for q1, q2 in zip(path[:-1], path[1:]):
        assert _motion_ok(problem, q1, q2)
    assert verify_path(problem, path) == -1
    # the fingers only open, to the maximum
    assert np.all(np.diff(path[:, 3]) >= 0)
    assert path[-1, 3] == problem.gripper.max_opening
    # the tree's potentials are the potentials
    vg = problem.potential.values(path)[0]
    assert np.allclose(s.tree.vg[nodes], vg)
    assert vg[-1] > vg[0] + 50  # well away from the grasp
    # each move (not an opening) goes to the free neighbour of highest potential:
    # a coarse step in x or y, or k fine rotations (k = coarse / fine), the opening kept
    k = p["coarse_step"] / p["fine_step"]
    c, r = p["coarse_step"], k * p["theta_step"]
    deltas = [(c, 0, 0), (-c, 0, 0), (0, c, 0), (0, -c, 0), (0, 0, r), (0, 0, -r)]
    moves = 0
    for a, b in zip(path[:-1], path[1:]):
        if b[3] != a[3]:
            assert np.array_equal(a[:3], b[:3])
            assert b[3] == min(problem.gripper.max_opening, a[3] + 2 * p["coarse_step"])
            continue
        moves += 1
        cands = []
        for dx, dy, dt in deltas:
            nb = a + np.array([dx, dy, dt, 0.0])
            nb[2] = math.remainder(nb[2], 2 * math.pi)
            if _motion_ok(problem, a, nb):
                cands.append((problem.potential.value(nb), tuple(nb)))
        assert cands
        top = max(v for v, _ in cands)
        assert problem.potential.value(b) == pytest.approx(top)
        assert any(
            np.allclose(b[:2], q[:2]) and abs(math.remainder(b[2] - q[2], 2 * math.pi)) < 1e-9
            for v, q in cands
            if v == top
        )
    assert moves == p["retraction_steps"]


def test_retraction_steps_bound_the_moves():
    problem, planner, s = _search(params={"retraction_steps": 2})
    g = s.add(np.array(BOX_GRASP), -1)
    end = s.retract(g)
    path = s.tree.path(end)
    # two moves, each after an opening of 2 coarse steps (21 -> 27 -> 33)
    assert len(path) == 5
    assert path[:, 3].tolist() == [21.0, 27.0, 27.0, 33.0, 33.0]
    vg = problem.potential.values(path)[0]
    assert vg[-1] > vg[0]
    no_steps = _search(params={"retraction_steps": 0})[2]
    g0 = no_steps.add(np.array(BOX_GRASP), -1)
    assert no_steps.retract(g0) == g0


# -- 5. the random walk out of a local minimum --------------------------------------------------------


def _cup_config():
    """A cup (U) opening towards the start, between it and the box above: a
    one-cell slit in its bottom lets the border field through, not the gripper,
    so best-first runs into the cup and stalls there (a local minimum)."""
    return {
        "scene": {
            "polygons": {
                "shape": [160, 160],
                "target": [[70, 120], [90, 120], [90, 140], [70, 140]],
                "obstacles": [
                    [[40, 90], [79.5, 90], [79.5, 94], [40, 94]],
                    [[80.5, 90], [120, 90], [120, 94], [80.5, 94]],
                    [[40, 50], [44, 50], [44, 90], [40, 90]],
                    [[116, 50], [120, 50], [120, 90], [116, 90]],
                ],
            }
        },
        "gripper": dict(SMALL_GRIPPER),
        "start": [80, 70, 0.0, 40],
    }


def _cup_run(seed: int, walk: int = 30):
    problem = build_problem(parse_config(_cup_config()))
    planner = make_planner(
        "potential_bfs",
        problem.si,
        {"seed": seed, "random_walk_length": walk, "first_grasp_only": True, "best_grasp": False},
    )
    problem.ss.setPlanner(planner)
    status = problem.ss.solve(_counted(200))  # up to 200 batches of 256 expansions
    return problem, planner, status


def test_cup_is_a_local_minimum_of_the_border_field():
    problem = build_problem(parse_config(_cup_config()))
    border = problem.fields.border
    # inside the cup, under the slit, the field is lower than at the start below it ...
    assert border[88, 80] < border[70, 80] < border[20, 80]
    # ... but the gripper cannot pass the slit: the start straight below the box is blocked
    assert not _motion_ok(problem, (80, 70, 0.0, 40), (80, 110, 0.0, 40))


@pytest.fixture(scope="module")
def cup_runs():
    runs = {key: _cup_run(*key) for key in [(1, 30), (2, 30), (1, 0)]}
    runs["again"] = _cup_run(1, 30)
    return runs


def test_random_walk_escapes_the_cup_and_reaches_a_grasp(cup_runs):
    problem, planner, status = cup_runs[(1, 30)]
    assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    stats = planner.stats()
    assert stats["local_minima"] >= 1  # the search stalled and walked
    (grasp,) = planner.grasps()
    assert problem.checker.check(grasp.q).stable
    path = planner.path_to(grasp.node)
    assert verify_path(problem, path) == -1
    assert path[-1][1] > 94  # past the cup's bottom
    # the walk's moves are in the tree: coarse steps from a node whose children they are
    q, parent = planner.search_tree()
    p = planner.params()
    dxy = np.hypot(*(q[1:, :2] - q[parent[1:], :2]).T)
    assert np.any(np.isclose(dxy, p["coarse_step"]))


def test_random_walk_is_the_same_for_a_seed_and_differs_between_seeds(cup_runs):
    _, p1, _ = cup_runs[(1, 30)]
    _, again, _ = cup_runs["again"]
    _, p2, _ = cup_runs[(2, 30)]
    _, still, _ = cup_runs[(1, 0)]
    t1, t1b, t2, t0 = p1.search_tree(), again.search_tree(), p2.search_tree(), still.search_tree()
    # the same seed: the same tree, node by node, and the same grasp
    assert np.array_equal(t1[0], t1b[0]) and np.array_equal(t1[1], t1b[1])
    assert np.array_equal(p1.grasps()[0].q, again.grasps()[0].q)
    assert p1.stats()["local_minima"] == again.stats()["local_minima"]
    # another seed: both walk, and the trees part at the first walk
    assert p2.stats()["local_minima"] >= 1
    n = min(len(t1[0]), len(t2[0]))
    assert not (len(t1[0]) == len(t2[0]) and np.array_equal(t1[0], t2[0]))
    first_diff = int(np.argmax(np.any(t1[0][:n] != t2[0][:n], axis=1)))
    assert first_diff > 0 and np.array_equal(t1[0][:first_diff], t2[0][:first_diff])
    # without walks the tree is another again
    n0 = min(len(t1[0]), len(t0[0]))
    assert np.any(t1[0][:n0] != t0[0][:n0])
    assert np.array_equal(t1[0][:first_diff], t0[0][:first_diff])  # the same up to the first walk


# -- 6. the local search --------------------------------------------------------------------------------


def _start_grasp(s, problem):
    """The tree holds BOX_GRASP (as best_first leaves a grasp: a child of the start), recorded."""
    root = s.add(s.q0, -1)
    g = s.add(np.array(BOX_GRASP), root)
    check = problem.checker.check(BOX_GRASP)
    assert check.stable
    s.record_grasp(g, check)
    return g


def test_local_search_records_stable_grasps_by_free_motions_towards_the_focus():
    problem, planner, s = _search()
    g = _start_grasp(s, problem)
    focus = problem.fields.focus
    vf0 = focus_distance(focus, BOX_GRASP)
    assert vf0 == 12.0
    assert len(s.grasps()) == 1
    s.local_search(g, _never())
    grasps = s.grasps()
    assert len(grasps) > 1
    for fg in grasps:
        assert problem.checker.check(fg.q).stable, fg.q
        assert problem.collider.is_free(fg.q)
        assert np.array_equal(s.tree.q[fg.node], fg.q)
        assert fg.focus_distance == focus_distance(focus, fg.q)
        assert fg.potential == pytest.approx(problem.potential.value(fg.q))
        # reached from the starting grasp by free motions (pre-grasps between)
        path = s.tree.path(fg.node)
        assert np.array_equal(path[1], BOX_GRASP)
        sub = path[1:]
        assert verify_path(problem, sub) == -1
        for q1, q2 in zip(sub[:-1], sub[1:]):
            assert _motion_ok(problem, q1, q2)
    # it moved towards the focus point: the best grasp is nearer than the start
    assert grasps[0].focus_distance < vf0
    assert min(fg.focus_distance for fg in grasps) == grasps[0].focus_distance
    # kept grasps are apart by at least grasp_separation (twins merged)
    sep, radius = planner.params()["grasp_separation"], problem.gripper.radius
    for i, a in enumerate(grasps):
        for b in grasps[i + 1 :]:
            d = np.subtract(a.q, b.q)
            assert math.hypot(d[0], d[1]) + radius * abs(math.remainder(d[2], 2 * math.pi)) >= sep


def test_local_search_descends_further_with_more_descent_steps():
    """One descent step searches around the starting grasp only; more steps
    search around the best grasp found so far, nearer the focus point each time."""
    best = {}
    for steps in (1, 6):
        problem, planner, s = _search(params={"focus_descent_steps": steps})
        g = _start_grasp(s, problem)
        s.local_search(g, _never())
        best[steps] = s.grasps()[0].focus_distance
        if steps == 1:
            # one round: every new grasp within the round's reach of the start (slide <= 10 cells
            # along the fingers, 2 fine steps across, a closing)
            for fg in s.grasps():
                assert abs(fg.q[1] - BOX_GRASP[1]) <= 10 + 1e-9
    assert best[6] < best[1] < 12.0


def test_local_search_stops_at_the_termination_condition():
    problem, planner, s = _search()
    g = _start_grasp(s, problem)
    n = s.tree.n
    s.local_search(g, ob.PlannerTerminationCondition(lambda: True))
    assert s.tree.n == n and len(s.grasps()) == 1
    # focus_descent_steps = 0: nothing either
    problem, planner, s = _search(params={"focus_descent_steps": 0})
    g = _start_grasp(s, problem)
    n = s.tree.n
    s.local_search(g, _never())
    assert s.tree.n == n and len(s.grasps()) == 1


def test_local_search_keeps_to_max_grasps():
    problem, planner, s = _search(params={"max_grasps": 2})
    g = _start_grasp(s, problem)
    s.local_search(g, _never())
    kept = s.grasps()
    assert len(kept) == 2  # one round finds more: the best two are kept
    assert kept[0].focus_distance <= kept[1].focus_distance


# -- 7. the search object: its context, settings, counters, grasps and outcome -------------------------

#: The keys of ``PotentialBestFirst.stats()`` that the result JSON and the benchmark read, in order.
STATS_KEYS = [
    "expansions",
    "evaluations",
    "validity_checks",
    "local_minima",
    "retractions",
    "stable_contacts",
    "refinements",
    "best_candidates",
    "best_tried",
    "best_joined",
    "connects",
    "contacts",
    "unstable_contacts",
    "grasps_found",
    "unverified_grasps",
    "converged",
    "local_closings",
    "best_cost",
    "first_grasp_s",
    "solve_s",
]


def test_settings_are_the_parameter_table_resolved_and_typed():
    _, planner, s = _search(params={"coarse_step": 4, "max_grasps": 3})
    settings = planner.context.settings
    assert [f.name for f in dataclasses.fields(Settings)] == list(TABLE)
    for name, p in TABLE.items():
        assert type(getattr(settings, name)) is p.type, name
    assert settings.coarse_step == 4.0 and settings.max_grasps == 3
    assert planner.params() == settings.as_dict()
    assert s.ctx is planner.context and s.params == planner.context.lattice
    assert s.params.fine == settings.fine_step
    assert s.params.n_theta == round(2 * math.pi / settings.theta_step)


def test_the_context_is_frozen_and_made_again_after_a_parameter_changes():
    _, planner, _ = _search()
    ctx = planner.context
    assert isinstance(ctx, SearchContext)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ctx.settings = None
    with pytest.raises(dataclasses.FrozenInstanceError):
        ctx.settings.fine_step = 2.0
    planner.set_param("max_grasps", 2)
    assert planner.context is None  # not set up for the new value
    planner.setup()
    assert planner.context is not ctx and planner.context.settings.max_grasps == 2


def test_counters_give_the_stats_keys_and_the_guides_only_once_built():
    counters = SearchCounters()
    assert list(counters.as_dict()) == STATS_KEYS
    assert counters.as_dict()["best_cost"] == math.inf and counters.as_dict()["first_grasp_s"] is None
    counters.navigation = NavigationCounters(0.5, "72 orientations", None)
    extra = [k for k in counters.as_dict() if k not in STATS_KEYS]
    assert extra == ["navigation_s", "navigation", "nav_best"]  # nav_reached, nav_joined: once they happen
    counters.navigation.nav_reached, counters.navigation.nav_joined = True, 2
    got = counters.as_dict()
    assert got["nav_reached"] is True and got["nav_joined"] == 2 and got["nav_best"] is None


def test_a_grasp_set_merges_twins_and_keeps_the_best_max_grasps():
    problem, planner, _ = _search(params={"max_grasps": 2})
    settings = planner.context.settings
    kept = GraspSet(settings, problem.gripper.radius)
    checks = []

    def offer(q, vf, t):
        check = problem.checker.check(q)
        kept.offer(np.array(q), len(checks), 1.0, vf, t, lambda: checks.append(q) or check)

    offer(BOX_GRASP, 12.0, 0.1)
    twin = (BOX_GRASP[0] + 0.5 * settings.grasp_separation, *BOX_GRASP[1:])
    offer(twin, 13.0, 0.2)  # a twin farther from the focus point: passed by, never tested
    assert len(kept.kept) == 1 and len(checks) == 1
    offer(twin, 11.0, 0.3)  # a nearer twin replaces it, with the first one's time
    (g,) = kept.kept
    assert g.q == twin and g.focus_distance == 11.0 and g.time_s == 0.1
    far = (BOX_GRASP[0], BOX_GRASP[1] + 10, *BOX_GRASP[2:])
    offer(far, 20.0, 0.4)
    nearer = (BOX_GRASP[0], BOX_GRASP[1] - 10, *BOX_GRASP[2:])
    offer(nearer, 5.0, 0.5)  # full (max_grasps 2): replaces the worst
    assert [r.focus_distance for r in kept.ranked()] == [5.0, 11.0]
    assert [p[1:3] for p in kept.progress] == [(1, 12.0), (1, 11.0), (2, 11.0), (2, 5.0)]


def test_a_run_returns_what_the_planners_solve_reports():
    """GraspSearch.run on the planner's context is the planner's solve: the same
    grasps, tree, counters and progress (the planner adds only the OMPL wiring)."""
    params = {"max_grasps": 3, "potential": "paper"}
    problem, planner, _ = _search(params=params)
    status = problem.ss.solve(_counted(40))
    assert status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION
    other, planner2, _ = _search(params=params)
    search = GraspSearch(planner2.context)
    out = search.run(_counted(40), np.array(other.start, float))
    assert isinstance(out, SearchOutcome) and not out.exhausted and out.reason is None
    assert [g.q for g in out.grasps] == [g.q for g in planner.grasps()] and len(out.grasps) == 3
    assert [g.q for g in out.grasps] == [g.q for g in search.grasps()]
    states, parents = planner.search_tree()
    assert np.array_equal(search.tree.q[: search.tree.n], states)
    assert np.array_equal(search.tree.parent[: search.tree.n], parents)
    timed = {"solve_s", "first_grasp_s"}
    mine = {k: v for k, v in search.counters.as_dict().items() if k not in timed}
    assert mine == {k: v for k, v in planner.stats().items() if k not in timed}
    assert mine["expansions"] > 0 and mine["grasps_found"] == 3
    assert [p[1:] for p in out.progress] == [p[1:] for p in planner.progress()]


def test_stats_are_up_to_date_during_a_solve_and_still_after_the_stop():
    problem, planner, _ = _search(params={"best_grasp": False})
    seen = []
    calls = iter(range(12))

    def stop() -> bool:
        seen.append((planner.stats()["expansions"], len(planner.search_tree()[1])))
        return next(calls, None) is None

    problem.ss.solve(ob.PlannerTerminationCondition(stop))
    assert seen[1][0] > 0 and seen == sorted(seen)  # counted between batches, never less
    assert seen[-1] == (planner.stats()["expansions"], len(planner.search_tree()[1]))  # nothing after


def test_clear_drops_the_search_and_a_solve_without_clear_goes_on_in_it():
    problem, planner, _ = _search(params={"max_grasps": 1})
    problem.ss.solve(_counted(40))
    first = planner.stats()["expansions"]
    (g,) = planner.grasps()
    assert first > 0
    problem.ss.solve(_counted(40))  # the same tree and grasps: max_grasps ends it at once
    assert planner.grasps() == [g] and planner.stats()["expansions"] == first
    planner.clear()
    assert planner.grasps() == [] and planner.stats() == SearchCounters().as_dict()
    assert planner.search_tree()[0].shape == (0, 4) and planner.reason() is None
