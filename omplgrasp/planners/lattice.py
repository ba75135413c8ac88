"""Compiled inner loop of the best-first search: neighbours, motions, potentials.

One call evaluates every lattice neighbour of a configuration: the motion to
it is checked for a free swept footprint (:func:`omplgrasp.motion.motion_free`,
the test OMPL's motion validator makes too) and the control-point potential
of the end is computed.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..grasp import _NOV as _GRASP_NO_OVERLAP
from ..grasp import _close as _grasp_close
from ..grasp import _evaluate as _grasp_eval
from ..motion import motion_free, wrap
from ..potential import _potential


@numba.njit(cache=True, nogil=True, inline="always")
def lattice_key(q, q0, fine, theta_step, n_theta, d_unit):
    """One int64 for the cell of the fine lattice through ``q0`` holding ``q``
    (21 bits each for x and y, 12 for theta, 10 for d)."""
    kx = int(math.floor((q[0] - q0[0]) / fine + 0.5)) + (1 << 20)
    ky = int(math.floor((q[1] - q0[1]) / fine + 0.5)) + (1 << 20)
    kt = int(math.floor(wrap(q[2] - q0[2]) / theta_step + 0.5)) % n_theta
    kd = int(math.floor((q[3] - q0[3]) / d_unit + 0.5)) + (1 << 9)
    return (kx << 43) | (ky << 22) | (kt << 10) | kd


@numba.njit(cache=True, nogil=True)
def expand(
    q,
    step_xy,
    step_theta,
    step_d,
    may_close,
    d_min,
    d_max,
    q0,
    fine,
    theta_step,
    n_theta,
    d_unit,
    fu0,
    fsg,
    fv,
    fnv,
    grid,
    cu0,
    csg,
    cv,
    border,
    focus,
    alpha,
    beta,
    penalty,
    n_face,
):
    """The 8 lattice neighbours of ``q`` (plus and minus a step in x, y, theta, d).

    The opening only shrinks when ``may_close``.  Returns ``(nbrs (8, 4), ok
    (8,), vg (8,), near (8,), keys (8,), checks)``: ``ok`` is False for a
    neighbour out of the opening range or whose motion collides.
    """
    nbrs = np.empty((8, 4))
    ok = np.zeros(8, np.bool_)
    vg = np.full(8, np.inf)
    near = np.full(8, np.inf)
    keys = np.zeros(8, np.int64)
    checks = 0
    for k in range(8):
        for j in range(4):
            nbrs[k, j] = q[j]
        sign = 1.0 if k % 2 == 0 else -1.0
        axis = k // 2
        if axis == 0:
            nbrs[k, 0] += sign * step_xy
        elif axis == 1:
            nbrs[k, 1] += sign * step_xy
        elif axis == 2:
            nbrs[k, 2] = wrap(q[2] + sign * step_theta)
        else:
            if sign < 0 and not may_close:
                continue
            nbrs[k, 3] += sign * step_d
            if nbrs[k, 3] > d_max:
                nbrs[k, 3] = d_max
            if nbrs[k, 3] < d_min - 1e-9 or nbrs[k, 3] == q[3]:
                continue
        free, n = motion_free(fu0, fsg, fv, fnv, grid, q, nbrs[k])
        checks += n
        if not free:
            continue
        ok[k] = True
        keys[k] = lattice_key(nbrs[k], q0, fine, theta_step, n_theta, d_unit)
        vg[k], near[k] = _potential(
            cu0,
            csg,
            cv,
            nbrs[k, 0],
            nbrs[k, 1],
            nbrs[k, 2],
            nbrs[k, 3],
            border,
            focus,
            alpha,
            beta,
            penalty,
            n_face,
        )
    return nbrs, ok, vg, near, keys, checks


@numba.njit(cache=True, nogil=True)
def wrap_all(a):
    """:func:`wrap` of every angle of an array."""
    out = np.empty_like(a)
    for i in range(a.size):
        out[i] = wrap(a[i])
    return out


# -- the best-first loop -------------------------------------------------------------
# Events that hand control back to Python.
EV_BUDGET, EV_EMPTY, EV_GRASP, EV_FULL = range(4)
# Indices of the float parameters vector of best_first().
(
    P_FINE,
    P_THETA,
    P_D,
    P_COARSE,
    P_COARSE_THETA,
    P_NEAR,
    P_FAR,
    P_CLOSE,
    P_DMIN,
    P_DMAX,
    P_ALPHA,
    P_BETA,
    P_PENALTY,
    P_STALL,
    P_NTHETA,
    P_WALK,
    P_EPOCH_SPAN,
    P_FINE_ALL,
) = range(18)
N_PARAMS = 18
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
    counters[C_HEAP] = _heap_push(hk, hn, counters[C_HEAP], key, node)
    return key


@numba.njit(cache=True, nogil=True, inline="always")
def _steps(near, par):
    fine = par[P_FINE]
    if near <= par[P_NEAR] or par[P_FINE_ALL] > 0:
        return fine, par[P_THETA], par[P_D], True
    kmax = par[P_COARSE] / fine
    if near > par[P_FAR]:
        return par[P_COARSE], par[P_COARSE_THETA], kmax * par[P_D], False
    k = max(1.0, min(kmax, math.floor(near / (2.0 * fine))))
    return k * fine, k * par[P_THETA], k * par[P_D], False


@numba.njit(cache=True, nogil=True)
def _heap_push(hk, hn, size, key, node):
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


@numba.njit(cache=True, nogil=True)
def _heap_pop(hk, hn, size):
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


@numba.njit(cache=True, nogil=True)
def _expand_counted(
    q, sxy, sth, sd, may_close, par, q0, n_theta, foot, grid, control, fields, n_face, counters
):
    """:func:`expand` with the steps given and the search's settings; counts the work."""
    fu0, fsg, fv, fnv = foot
    cu0, csg, cv = control
    border, focus = fields
    nbrs, ok, vg, near, keys, checks = expand(
        q,
        sxy,
        sth,
        sd,
        may_close,
        par[P_DMIN],
        par[P_DMAX],
        q0,
        par[P_FINE],
        par[P_THETA],
        n_theta,
        0.5 * par[P_D],
        fu0,
        fsg,
        fv,
        fnv,
        grid,
        cu0,
        csg,
        cv,
        border,
        focus,
        par[P_ALPHA],
        par[P_BETA],
        par[P_PENALTY],
        n_face,
    )
    counters[C_EXP] += 1
    counters[C_EVAL] += 8
    counters[C_CHECKS] += checks
    return nbrs, ok, vg, near, keys


@numba.njit(cache=True, nogil=True)
def best_first(
    tq,
    tparent,
    tvg,
    tnear,
    hk,
    hn,
    counters,
    visited,
    closed,
    q0,
    par,
    best,
    budget,
    foot,
    control,
    fields,
    grids,
    gap,
    bands,
    face,
    physics,
    info,
):
    """Best-first expansion until an event; returns ``(event, node, best)``.

    Pops the cheapest frontier node; if its inner faces are within the close
    distance of the border, closes the fingers there (recentering): a stable
    grasp not seen before is appended to the tree and returned (``info`` holds
    its contact data); an unstable contact is passed by.  Otherwise the
    node's lattice neighbours are evaluated and the new ones pushed.
    ``budget`` expansions at most; the tree and heap arrays must have room for
    8 more entries per expansion (``EV_FULL`` asks for larger arrays).
    """
    fu0, fsg, fv, fnv = foot
    cu0, csg, cv = control
    border, focus = fields
    grid, target, obstacles = grids
    gu0, gsg, gv, gnv = gap
    bu0, bsg, bv, bnv = bands
    face_lo, face_hi = face
    fine = par[P_FINE]
    theta_step = par[P_THETA]
    n_theta = int(par[P_NTHETA])
    d_unit = 0.5 * par[P_D]
    n_face = cu0.shape[0] - 2  # the inner-face points come first, then the two fingertips
    walk = int(par[P_WALK])
    span = par[P_EPOCH_SPAN]
    closedq = np.empty(4)
    for _ in range(budget):
        if counters[C_HEAP] == 0:
            return EV_EMPTY, -1, best
        if counters[C_NODES] + 9 >= tq.shape[0] or counters[C_HEAP] + 9 >= hk.shape[0]:
            return EV_FULL, -1, best
        node, counters[C_HEAP] = _heap_pop(hk, hn, counters[C_HEAP])
        q = tq[node]
        if tnear[node] <= par[P_CLOSE]:
            code = _grasp_close(
                gu0, gsg, gv, gnv, q[0], q[1], q[2], q[3], par[P_DMIN], True, target, obstacles, closedq
            )
            counters[C_CHECKS] += 1
            if code == 0:
                code = _grasp_eval(
                    fu0,
                    fsg,
                    fv,
                    fnv,
                    bu0,
                    bsg,
                    bv,
                    bnv,
                    face_lo,
                    face_hi,
                    closedq[0],
                    closedq[1],
                    closedq[2],
                    closedq[3],
                    target,
                    grid,
                    physics,
                    info,
                )
                if code == 0 or code == _GRASP_NO_OVERLAP:
                    key = lattice_key(closedq, q0, fine, theta_step, n_theta, d_unit)
                    if key not in closed:
                        closed[key] = True
                        counters[C_CONTACTS] += 1
                        if code != 0:
                            counters[C_UNSTABLE] += 1
                        else:
                            free, n = motion_free(fu0, fsg, fv, fnv, grid, q, closedq)
                            counters[C_CHECKS] += n
                            if free:
                                g = counters[C_NODES]
                                tq[g] = closedq
                                tparent[g] = node
                                tvg[g], tnear[g] = _potential(
                                    cu0,
                                    csg,
                                    cv,
                                    closedq[0],
                                    closedq[1],
                                    closedq[2],
                                    closedq[3],
                                    border,
                                    focus,
                                    par[P_ALPHA],
                                    par[P_BETA],
                                    par[P_PENALTY],
                                    n_face,
                                )
                                counters[C_NODES] += 1
                                return EV_GRASP, g, best
        sxy, sth, sd, may_close = _steps(tnear[node], par)
        nbrs, ok, vg, near, keys = _expand_counted(
            q, sxy, sth, sd, may_close, par, q0, n_theta, foot, grid, control, fields, n_face, counters
        )
        for k in range(8):
            if not ok[k] or keys[k] in visited:
                continue
            visited[keys[k]] = True
            c = counters[C_NODES]
            tq[c] = nbrs[k]
            tparent[c] = node
            tvg[c] = vg[k]
            tnear[c] = near[k]
            counters[C_NODES] += 1
            counters[C_HEAP] = _heap_push(hk, hn, counters[C_HEAP], vg[k] - counters[C_EPOCH] * span, c)
        if counters[C_HEAP] > 0 and hk[0] < best:
            best = hk[0]
            counters[C_SINCE] = 0
        else:
            counters[C_SINCE] += 1
            if counters[C_SINCE] >= par[P_STALL] and counters[C_NODES] + 9 * walk + 9 < tq.shape[0]:
                # best-first stalls in a local minimum: a random walk of coarse
                # moves (Barraquand and Latombe's RPP), then best-first again from its end
                counters[C_MINIMA] += 1
                kx = par[P_COARSE] / fine
                end = node
                for _ in range(walk):
                    nbrs, ok, vg, near, keys = _expand_counted(
                        tq[end],
                        par[P_COARSE],
                        par[P_COARSE_THETA],
                        kx * par[P_D],
                        False,
                        par,
                        q0,
                        n_theta,
                        foot,
                        grid,
                        control,
                        fields,
                        n_face,
                        counters,
                    )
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
                    c = counters[C_NODES]
                    tq[c] = nbrs[k]
                    tparent[c] = end
                    tvg[c] = vg[k]
                    tnear[c] = near[k]
                    visited[keys[k]] = True
                    counters[C_NODES] += 1
                    end = c
                best = push_restart(hk, hn, counters, tvg[end], end, span)
    return EV_BUDGET, -1, best
