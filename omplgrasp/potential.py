"""The potential of a gripper configuration (the paper's section 5).

Control point ``c_i`` on cell ``(x, y)``: ``Vc = alpha * Vb + beta * Vf``;
configuration: ``Vg(q) = sum_i Vc(c_i)``.  A control point on a target cell
counts ``Vb = 0`` (it is at the contour: the inner-face points sit half a cell
in front of the faces).  A control point off the grid or on a cell a field
does not reach costs a large finite penalty instead, so that a configuration
behind an obstacle ranks last but still ranks.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numba
import numpy as np

from .gripper import Configuration, Gripper
from .raster import bound

if TYPE_CHECKING:
    from .navigation import Navigation

__all__ = ["ControlField", "Potential"]


class ControlField(NamedTuple):
    """What the compiled potential reads: the control points and the two fields."""

    #: the control points' template: ``u = u0 + sg * d / 2``, ``v``
    u0: np.ndarray
    sg: np.ndarray
    v: np.ndarray
    #: ``Vb`` (target cells 0) and ``Vf`` (cells, -1 unreached)
    border: np.ndarray
    focus: np.ndarray
    alpha: float
    beta: float
    #: cost of one unreached or off-grid control point
    penalty: float
    #: the inner-face points come first, then the two fingertips
    n_face: int
    #: the navigation guide (:mod:`omplgrasp.navigation`), off when ``nav_scale`` is 0:
    #: the distance + 1 and rank level + 1 of each (theta, y, x) cell (0: unreached;
    #: :class:`omplgrasp.navcells.Wave`), the goal cells (flat, sorted) and their goal ids;
    #: a cell's value is ``level * nav_span + dist``, unreached ``nav_unreached``
    nav_dist: np.ndarray
    nav_level: np.ndarray
    nav_goal_cells: np.ndarray
    nav_goal_ids: np.ndarray
    nav_span: float
    nav_unreached: float
    #: cell width (cells) of the guide; ``Vg`` is ``nav_scale * value + ...``
    nav_cell: float
    nav_scale: float
    #: the openings of the guide's layers, widest first (one: not layered): a
    #: configuration reads the layer of the nearest opening (``nav_dist`` holds the
    #: layers' orientations one after the other)
    nav_openings: np.ndarray


@numba.njit(cache=True, nogil=True)
def potential_at(cf, x, y, theta, d):
    """``(Vg, near)``: the potential and the smallest ``Vb`` of the face points."""
    border, focus = cf.border, cf.focus
    h, w = border.shape
    c = math.cos(theta)
    s = math.sin(theta)
    half = 0.5 * d
    total = 0.0
    near = np.inf
    for i in range(cf.u0.shape[0]):
        u = cf.u0[i] + cf.sg[i] * half
        v = cf.v[i]
        col = int(math.floor(x + u * c - v * s + 0.5))
        row = int(math.floor(y + u * s + v * c + 0.5))
        if row < 0 or row >= h or col < 0 or col >= w:
            total += cf.penalty
            continue
        b = border[row, col]
        f = focus[row, col]
        if b < 0 or f < 0:
            total += cf.penalty
        else:
            total += cf.alpha * b + cf.beta * f
            if i < cf.n_face and b < near:
                near = b
    if cf.nav_scale > 0.0:
        cell = _nav_cell(cf, x, y, theta, d)
        lv = cf.nav_level[cell] - 1
        value = lv * cf.nav_span + (cf.nav_dist[cell] - 1) if lv >= 0 else cf.nav_unreached
        total += cf.nav_scale * value
    return total, near


@numba.njit(cache=True, nogil=True, inline="always")
def _nav_cell(cf, x, y, theta, d):
    """``(k, j, i)`` of the guide's cell nearest ``(x, y, theta, d)``, clipped to the grid."""
    kl, hh, ww = cf.nav_dist.shape
    ops = cf.nav_openings
    kk = kl // ops.shape[0]
    layer = 0
    for n in range(1, ops.shape[0]):
        if abs(d - ops[n]) < abs(d - ops[layer]):
            layer = n
    k = int(math.floor(theta * kk / (2.0 * math.pi) + 0.5)) % kk + layer * kk
    j = min(hh - 1, max(0, int(math.floor(y / cf.nav_cell + 0.5))))
    i = min(ww - 1, max(0, int(math.floor(x / cf.nav_cell + 0.5))))
    return k, j, i


@numba.njit(cache=True, nogil=True, inline="always")
def nav_goal_at(cf, q):
    """The goal id of the guide's cell holding ``q`` (-1: none, or no guide)."""
    if cf.nav_scale <= 0.0:
        return -1
    k, j, i = _nav_cell(cf, q[0], q[1], q[2], q[3])
    _, hh, ww = cf.nav_dist.shape
    flat = (k * hh + j) * ww + i
    cells = cf.nav_goal_cells
    n = np.searchsorted(cells, flat)
    return cf.nav_goal_ids[n] if n < cells.shape[0] and cells[n] == flat else -1


@numba.njit(cache=True, nogil=True)
def _potentials(cf, Q):
    n = Q.shape[0]
    vg = np.empty(n)
    near = np.empty(n)
    for i in range(n):
        vg[i], near[i] = potential_at(cf, Q[i, 0], Q[i, 1], Q[i, 2], Q[i, 3])
    return vg, near


class Potential:
    """``Vg`` of one gripper on two fields.

    Parameters
    ----------
    gripper : Gripper
        Its control points (:attr:`~omplgrasp.gripper.Gripper.control_template`).
    border, focus : (H, W) int32 arrays
        The fields ``Vb`` and ``Vf`` (cells, -1 unreached).
    alpha, beta : float
        Weights of the border and the focus field.
    target : (H, W) bool array, optional
        The target's cells, where ``Vb`` counts 0.
    """

    def __init__(
        self,
        gripper: Gripper,
        border: np.ndarray,
        focus: np.ndarray,
        *,
        alpha: float = 1.0,
        beta: float = 1.0,
        target: np.ndarray | None = None,
    ) -> None:
        self.gripper = gripper
        self.border = np.array(border, np.int32)
        if target is not None:
            self.border[np.asarray(target, bool)] = 0
        self.focus = np.ascontiguousarray(focus, np.int32)
        self.alpha = float(alpha)
        self.beta = float(beta)
        h, w = self.border.shape
        #: cost of one unreached or off-grid control point
        self.penalty = 2.0 * (h + w) * (self.alpha + self.beta) + 1.0
        self.n_face = 2 * gripper.face_points
        #: what the compiled potential reads
        self.kernel = ControlField(
            *gripper.control_template,
            self.border,
            self.focus,
            self.alpha,
            self.beta,
            self.penalty,
            self.n_face,
            np.zeros((1, 1, 1), np.int32),
            np.zeros((1, 1, 1), np.int32),
            np.zeros(0, np.int64),
            np.zeros(0, np.int32),
            1.0,
            0.0,
            1.0,
            0.0,
            np.zeros(1),
        )
        #: the navigation guide, if any (:meth:`guided`), and its largest value
        self.navigation = None
        self.nav_top = 0.0
        self._value = None  # :meth:`value`'s entry point, bound on first use

    def guided(self, navigation: Navigation) -> Potential:
        """This potential led by a navigation function: ``Vg = scale * value + Vg``.

        ``scale`` exceeds every ``Vg`` (each control point off the grid), so the
        navigation value orders configurations and ``Vg`` only breaks its ties
        (within one cell of the guide).

        Parameters
        ----------
        navigation : omplgrasp.navigation.Navigation
            Its ``value`` and ``goal`` arrays and cell width are read.

        Returns
        -------
        Potential
            A new potential on the same fields.
        """
        out = Potential(self.gripper, self.border, self.focus, alpha=self.alpha, beta=self.beta)
        out.navigation = navigation
        scale = (len(self.kernel.u0) + 1) * self.penalty
        out.kernel = self.kernel._replace(
            nav_dist=np.ascontiguousarray(navigation.wave.dist1, np.int32),
            nav_level=np.ascontiguousarray(navigation.wave.level1, np.int32),
            nav_goal_cells=np.ascontiguousarray(navigation.goal_cells, np.int64),
            nav_goal_ids=np.ascontiguousarray(navigation.goal_ids, np.int32),
            nav_span=float(navigation.span),
            nav_unreached=(len(navigation.scores) + 1) * float(navigation.span),
            nav_cell=float(navigation.space.cell),
            nav_scale=float(scale),
            nav_openings=np.array(navigation.space.openings or (navigation.space.opening,), float),
        )
        out.nav_top = navigation.top
        return out

    @property
    def key_range(self) -> float:
        """An upper bound of ``Vg`` (the search keeps its restarts apart by more)."""
        top = (len(self.kernel.u0) + 1) * self.penalty
        if self.kernel.nav_scale > 0:
            top += self.kernel.nav_scale * self.nav_top
        return top

    def value(self, q: Configuration) -> float:
        """``Vg(q)``: the sum of ``alpha * Vb + beta * Vf`` over the control points.

        Parameters
        ----------
        q : Configuration
            ``(x, y, theta, d)`` (cells, radians).

        Returns
        -------
        float
            The potential; each control point off the grid or on an unreached
            cell adds :attr:`penalty` instead.
        """
        x, y, theta, d = map(float, q)
        if self._value is None:  # the entry point: numba's dispatch would type the named tuple each call
            self._value = bound(potential_at, self.kernel, x, y, theta, d)
        return self._value(self.kernel, x, y, theta, d)[0]

    def values(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(Vg, near)`` for every row of an (N, 4) array.

        Parameters
        ----------
        qs : (N, 4) array_like
            Configurations ``(x, y, theta, d)``.

        Returns
        -------
        Vg : (N,) float array
            :meth:`value` of each row.
        near : (N,) float array
            The smallest border distance (cells) of an inner-face control
            point (``inf`` if none is reached).
        """
        qs = np.ascontiguousarray(qs, np.float64).reshape(-1, 4)
        return _potentials(self.kernel, qs)
