"""Compiled inner loop of the best-first search: neighbours, motions, potentials.

One call evaluates every lattice neighbour of a configuration: the motion to
it is checked for a free swept footprint (:func:`omplgrasp.motion.motion_free`,
the test OMPL's motion validator makes too) and the control-point potential
of the end is computed.  The kernels take their data as named tuples:
:class:`SearchParams` (the search's settings), :class:`SearchState` (the tree,
the frontier heap and the counters),
:class:`omplgrasp.grasp.StabilityTest` (the gripper, the grid and the grasp
test) and :class:`omplgrasp.potential.ControlField` (the potential).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
from numba.extending import overload

from .. import contact
from ..angles import wrap
from ..motion import motion_free
from ..potential import nav_goal_at, potential_at
from ..raster import NO, YES


class SearchParams(NamedTuple):
    """The best-first search's settings, as the compiled loop reads them (cells, radians)."""

    #: the fine lattice's steps in (x, y), theta and d
    fine: float
    theta_step: float
    d_step: float
    #: the coarse steps, far from the target
    coarse_step: float
    coarse_theta_step: float
    #: fine steps within ``near_distance`` of the border, coarse beyond ``far_distance``
    near_distance: float
    far_distance: float
    #: the fingers close when the inner faces are this near the border
    close_distance: float
    d_min: float
    d_max: float
    #: expansions without a better frontier before a random walk
    stall_expansions: int
    #: orientations of the fine lattice (``2 pi / theta_step``)
    n_theta: int
    #: coarse moves of a random walk
    walk_length: int
    #: the key offset that keeps epochs of best-first apart in one heap
    epoch_span: float
    #: fine steps everywhere (after the coarse lattice ran out)
    fine_all: bool


class SearchState(NamedTuple):
    """The arrays the compiled loop works in (the caller owns and grows them).

    Arrays only: numba types a tuple of arrays from a cached fingerprint on
    each call, but a tuple holding a typed dict in Python (about 0.3 ms a call);
    the sets of lattice keys go beside it.
    """

    #: the tree: configuration, parent, potential and border distance of each node
    q: np.ndarray
    parent: np.ndarray
    vg: np.ndarray
    near: np.ndarray
    #: the frontier, a binary heap of (key, node)
    heap_keys: np.ndarray
    heap_nodes: np.ndarray
    #: the ``C_*`` counters
    counters: np.ndarray


def lattice_key(q, q0, fine, theta_step, n_theta, d_unit):
    """One int64 for the cell of the fine lattice through ``q0`` holding ``q``
    (21 bits each for x and y, 12 for theta, 10 for d).  Python, and compiled
    into the kernels that call it (the same operations)."""
    key = _lattice_key(q, q0, fine, theta_step, n_theta, d_unit)
    return key - (1 << 64) if key >= 1 << 63 else key  # int64's wrap-around, as compiled


def _lattice_key(q, q0, fine, theta_step, n_theta, d_unit):
    kx = int(math.floor((q[0] - q0[0]) / fine + 0.5)) + (1 << 20)
    ky = int(math.floor((q[1] - q0[1]) / fine + 0.5)) + (1 << 20)
    kt = int(math.floor(wrap(q[2] - q0[2]) / theta_step + 0.5)) % n_theta
    kd = int(math.floor((q[3] - q0[3]) / d_unit + 0.5)) + (1 << 9)
    return (kx << 43) | (ky << 22) | (kt << 10) | kd


def _key(q, q0, par):
    return lattice_key(q, q0, par.fine, par.theta_step, par.n_theta, 0.5 * par.d_step)


@numba.njit(cache=True, nogil=True, inline="always")
def _neighbour(q, k, steps, par, out):
    """Lattice neighbour ``k`` of ``q`` (of :func:`expand`) into ``out``; False when
    it is none (an opening out of range or unchanged)."""
    step_xy, step_theta, step_d, may_close = steps
    for j in range(4):
        out[j] = q[j]
    sign = 1.0 if k % 2 == 0 else -1.0
    axis = k // 2
    if axis == 0:
        out[0] += sign * step_xy
    elif axis == 1:
        out[1] += sign * step_xy
    elif axis == 2:
        out[2] = wrap(q[2] + sign * step_theta)
    else:
        if sign < 0 and not may_close:
            return False
        out[3] += sign * step_d
        if out[3] > par.d_max:
            out[3] = par.d_max
        if out[3] < par.d_min - 1e-9 or out[3] == q[3]:
            return False
    return True


@numba.njit(cache=True, nogil=True)
def expand(q, steps, par, q0, foot, grid, cf):
    """The 8 lattice neighbours of ``q`` (plus and minus a step in x, y, theta, d).

    ``steps = (step_xy, step_theta, step_d, may_close)``; the opening only
    shrinks when ``may_close``.  Returns ``(nbrs (8, 4), ok (8,), vg (8,),
    near (8,), keys (8,), checks)``: ``ok`` is False for a neighbour out of the
    opening range or whose motion collides.
    """
    nbrs = np.empty((8, 4))
    ok = np.zeros(8, np.bool_)
    vg = np.full(8, np.inf)
    near = np.full(8, np.inf)
    keys = np.zeros(8, np.int64)
    checks = 0
    for k in range(8):
        if not _neighbour(q, k, steps, par, nbrs[k]):
            continue
        free, n = motion_free(foot, grid, q, nbrs[k])
        checks += n
        if not free:
            continue
        ok[k] = True
        keys[k] = _key(nbrs[k], q0, par)
        vg[k], near[k] = potential_at(cf, nbrs[k, 0], nbrs[k, 1], nbrs[k, 2], nbrs[k, 3])
    return nbrs, ok, vg, near, keys, checks


# -- the best-first loop -------------------------------------------------------------
# Events that hand control back to Python.
EV_BUDGET, EV_EMPTY, EV_GRASP, EV_FULL, EV_GOAL, EV_MINIMUM = range(6)
# Counters vector.
C_NODES, C_HEAP, C_EXP, C_EVAL, C_CHECKS, C_CONTACTS, C_UNSTABLE, C_SINCE, C_EPOCH, C_MINIMA = range(10)
N_COUNTERS = 10


@numba.njit(cache=True)
def seed_rng(seed):
    """Seed the generator of the compiled random walks."""
    np.random.seed(seed)


@numba.njit(cache=True, nogil=True)
def push_restart(hk, hn, counters, vg, node, span):
    """Start a new epoch of best-first from ``node``: its nodes pop before every
    older frontier node (key = Vg - epoch * span), and when they run out the
    older frontier takes over -- that is the backtracking."""
    counters[C_EPOCH] += 1
    counters[C_SINCE] = 0
    key = vg - counters[C_EPOCH] * span
    counters[C_HEAP] = heap_push(hk, hn, counters[C_HEAP], key, node)
    return key


def steps(near, par):
    """Steps in (x, y), theta and d, and whether the fingers may close, at
    border distance ``near``: fine at the contour, coarse far away.  Python,
    and compiled into the kernels that call it (the same operations)."""
    fine = par.fine
    if near <= par.near_distance or par.fine_all:
        return fine, par.theta_step, par.d_step, True
    kmax = par.coarse_step / fine
    if near > par.far_distance:
        return par.coarse_step, par.coarse_theta_step, kmax * par.d_step, False
    k = max(1.0, min(kmax, float(math.floor(near / (2.0 * fine)))))
    return k * fine, k * par.theta_step, k * par.d_step, False


# The three functions above in compiled code: numba overloads, compiled into each
# caller (no compiled entry point of their own to compile and load for Python).
@overload(lattice_key, inline="always")
def _lattice_key_overload(q, q0, fine, theta_step, n_theta, d_unit):
    return _lattice_key


@overload(_key, inline="always")
def _key_overload(q, q0, par):
    return _key


@overload(steps, inline="always")
def _steps_overload(near, par):
    return steps


@numba.njit(cache=True, nogil=True, inline="always")
def heap_push(hk, hn, size, key, node):
    """Push ``(key, node)`` onto the binary heap of the first ``size`` entries of
    ``hk`` (keys) and ``hn`` (nodes); returns the new size.  Ties pop by node."""
    i = size
    hk[i] = key
    hn[i] = node
    while i > 0:
        parent = (i - 1) >> 1
        if hk[parent] < hk[i] or (hk[parent] == hk[i] and hn[parent] <= hn[i]):
            break
        hk[parent], hk[i] = hk[i], hk[parent]
        hn[parent], hn[i] = hn[i], hn[parent]
        i = parent
    return size + 1


@numba.njit(cache=True, nogil=True, inline="always")
def heap_pop(hk, hn, size):
    """Pop the node of the smallest key (ties: the smallest node); returns ``(node, size)``."""
    node = hn[0]
    size -= 1
    hk[0] = hk[size]
    hn[0] = hn[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        c = left
        right = left + 1
        if right < size and (hk[right] < hk[left] or (hk[right] == hk[left] and hn[right] < hn[left])):
            c = right
        if hk[i] < hk[c] or (hk[i] == hk[c] and hn[i] <= hn[c]):
            break
        hk[i], hk[c] = hk[c], hk[i]
        hn[i], hn[c] = hn[c], hn[i]
        i = c
    return node, size


@numba.njit(cache=True, nogil=True, inline="always")
def _expand_counted(st, q, stp, par, q0, foot, grid, cf):
    """:func:`expand` that counts its work in the state's counters."""
    nbrs, ok, vg, near, keys, checks = expand(q, stp, par, q0, foot, grid, cf)
    st.counters[C_EXP] += 1
    st.counters[C_EVAL] += 8
    st.counters[C_CHECKS] += checks
    return nbrs, ok, vg, near, keys


@numba.njit(cache=True, nogil=True, inline="always")
def _add_node(st, q, parent, vg, near):
    c = st.counters[C_NODES]
    for j in range(4):  # a loop, not a row assignment: no shape check to compile
        st.q[c, j] = q[j]
    st.parent[c] = parent
    st.vg[c] = vg
    st.near[c] = near
    st.counters[C_NODES] += 1
    return c


@numba.njit(cache=True, nogil=True, inline="always")
def try_grasp(st, closed, node, q0, par, test, cf, closedq, info):
    """Close the fingers at ``node``; the new tree node of a stable grasp not
    closed before and reached by a free motion, else -1."""
    q = st.q[node]
    counters = st.counters
    code = contact.close(test, q[0], q[1], q[2], q[3], YES, closedq)
    counters[C_CHECKS] += 1
    if code != contact.STABLE:
        return -1
    code = contact.evaluate(test, closedq[0], closedq[1], closedq[2], closedq[3], info)
    if code != contact.STABLE and code != contact.NO_OVERLAP:
        return -1
    key = _key(closedq, q0, par)
    if key in closed:
        return -1
    closed[key] = True
    counters[C_CONTACTS] += 1
    if code != contact.STABLE:
        counters[C_UNSTABLE] += 1
        return -1
    free, n = motion_free(test.foot, test.grid, q, closedq)
    counters[C_CHECKS] += n
    if not free:
        return -1
    vg, near = potential_at(cf, closedq[0], closedq[1], closedq[2], closedq[3])
    return _add_node(st, closedq, node, vg, near)


@numba.njit(cache=True, nogil=True, inline="always")
def random_walk(st, visited, node, q0, par, foot, grid, cf):
    """Coarse moves in random directions from ``node`` (Barraquand and
    Latombe's RPP, to leave a local minimum); returns the walk's end node."""
    coarse = (par.coarse_step, par.coarse_theta_step, par.coarse_step / par.fine * par.d_step, NO)
    end = node
    for _ in range(par.walk_length):
        nbrs, ok, vg, near, keys = _expand_counted(st, st.q[end], coarse, par, q0, foot, grid, cf)
        n_ok = 0
        for k in range(8):
            if ok[k]:
                n_ok += 1
        if n_ok == 0:
            break
        pick = np.random.randint(n_ok)
        for k in range(8):
            if ok[k]:
                if pick == 0:
                    break
                pick -= 1
        visited[keys[k]] = True
        end = _add_node(st, nbrs[k], end, vg[k], near[k])
    return end


@numba.njit(cache=True, nogil=True)
def best_first(st, visited, closed, q0, par, best, budget, test, cf, info):
    """Best-first expansion until an event; returns ``(event, node, best)``.

    ``visited`` and ``closed`` are the lattice keys (typed dicts) of the
    configurations reached and of the grasps closed.  With a navigation guide
    (``cf.nav_scale > 0``) the first frontier node in a goal cell is returned
    as ``EV_GOAL`` (still on the frontier) for the caller to join that cell's grasps,
    and a local minimum as ``EV_MINIMUM`` (the node expanded last) for the caller to
    descend the guide from (no random walk: :func:`walk_from` makes it).

    Pops the cheapest frontier node; if its inner faces are within the close
    distance of the border, closes the fingers there (recentering): a stable
    grasp not seen before is appended to the tree and returned (``info`` holds
    its contact data); an unstable contact is passed by.  Otherwise the
    node's lattice neighbours are evaluated and the new ones pushed; when the
    frontier has not improved for ``stall_expansions``, a random walk and
    best-first again from its end.  ``budget`` expansions at most; the tree
    and heap arrays must have room for 8 more entries per expansion
    (``EV_FULL`` asks for larger arrays).
    """
    counters, hk, hn = st.counters, st.heap_keys, st.heap_nodes
    # the footprint and grid apart: each call passes (and counts references to) only what it reads
    foot, grid = test.foot, test.grid
    span = par.epoch_span
    closedq = np.empty(4)
    nbr = np.empty(4)
    for _ in range(budget):
        if counters[C_HEAP] == 0:
            return EV_EMPTY, -1, best
        if counters[C_NODES] + 9 >= st.q.shape[0] or counters[C_HEAP] + 9 >= hk.shape[0]:
            return EV_FULL, -1, best
        # a goal cell of the navigation guide, first reached: the caller joins its
        # grasps (the node stays on the frontier); its key in ``closed`` is -(id + 1)
        if cf.nav_scale > 0.0:  # (no row view of the tree without a guide)
            goal = nav_goal_at(cf, st.q[hn[0]])
            if goal >= 0 and -(goal + 1) not in closed:
                closed[-(goal + 1)] = True
                return EV_GOAL, hn[0], best
        node, counters[C_HEAP] = heap_pop(hk, hn, counters[C_HEAP])
        if st.near[node] <= par.close_distance:
            g = try_grasp(st, closed, node, q0, par, test, cf, closedq, info)
            if g >= 0:
                return EV_GRASP, g, best
        # the node's lattice neighbours (those of :func:`expand`, in its order), each
        # not visited before tested and, when its motion is free, pushed
        stp = steps(st.near[node], par)
        q = st.q[node]
        counters[C_EXP] += 1
        counters[C_EVAL] += 8
        for k in range(8):
            if not _neighbour(q, k, stp, par, nbr):
                continue
            key = _key(nbr, q0, par)
            if key in visited:
                continue  # reached before: its motion need not be tested
            free, n = motion_free(foot, grid, q, nbr)
            counters[C_CHECKS] += n
            if not free:
                continue
            visited[key] = True
            vg, near = potential_at(cf, nbr[0], nbr[1], nbr[2], nbr[3])
            c = _add_node(st, nbr, node, vg, near)
            counters[C_HEAP] = heap_push(hk, hn, counters[C_HEAP], vg - counters[C_EPOCH] * span, c)
        if counters[C_HEAP] > 0 and hk[0] < best:
            best = hk[0]
            counters[C_SINCE] = 0
        else:
            counters[C_SINCE] += 1
            walk = par.walk_length
            if counters[C_SINCE] >= par.stall_expansions and counters[C_NODES] + 9 * walk + 9 < st.q.shape[0]:
                # best-first stalls in a local minimum: a random walk, then best-first from its end
                counters[C_MINIMA] += 1
                if cf.nav_scale > 0.0:
                    # guided: the caller descends the navigation function (walk_from if not)
                    counters[C_SINCE] = 0
                    return EV_MINIMUM, node, best
                end = random_walk(st, visited, node, q0, par, foot, grid, cf)
                best = push_restart(hk, hn, counters, st.vg[end], end, span)
    return EV_BUDGET, -1, best


@numba.njit(cache=True, nogil=True)
def walk_from(st, visited, node, q0, par, test, cf):
    """:func:`best_first`'s way out of a local minimum, for the caller of an
    ``EV_MINIMUM``: a random walk from ``node``, then best-first from its end
    (returns the new ``best``).  The arrays must have room for the walk."""
    end = random_walk(st, visited, node, q0, par, test.foot, test.grid, cf)
    return push_restart(st.heap_keys, st.heap_nodes, st.counters, st.vg[end], end, par.epoch_span)
