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

import numba
import numpy as np

from .gripper import Configuration, Gripper

__all__ = ["Potential"]


@numba.njit(cache=True, nogil=True)
def _potential(cu0, csg, cv, x, y, theta, d, border, focus, alpha, beta, penalty, n_face):
    """``(Vg, near)``: the potential and the smallest ``Vb`` of the face points."""
    h, w = border.shape
    c = math.cos(theta)
    s = math.sin(theta)
    half = 0.5 * d
    total = 0.0
    near = np.inf
    for i in range(cu0.shape[0]):
        u = cu0[i] + csg[i] * half
        v = cv[i]
        col = int(math.floor(x + u * c - v * s + 0.5))
        row = int(math.floor(y + u * s + v * c + 0.5))
        if row < 0 or row >= h or col < 0 or col >= w:
            total += penalty
            continue
        b = border[row, col]
        f = focus[row, col]
        if b < 0 or f < 0:
            total += penalty
        else:
            total += alpha * b + beta * f
            if i < n_face and b < near:
                near = b
    return total, near


@numba.njit(cache=True, nogil=True)
def _potentials(cu0, csg, cv, Q, border, focus, alpha, beta, penalty, n_face):
    n = Q.shape[0]
    vg = np.empty(n)
    near = np.empty(n)
    for i in range(n):
        vg[i], near[i] = _potential(
            cu0, csg, cv, Q[i, 0], Q[i, 1], Q[i, 2], Q[i, 3], border, focus, alpha, beta, penalty, n_face
        )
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
        self._cp = gripper.control_template
        self.n_face = 2 * gripper.face_points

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
        u0, sg, v = self._cp
        return _potential(
            u0,
            sg,
            v,
            x,
            y,
            theta,
            d,
            self.border,
            self.focus,
            self.alpha,
            self.beta,
            self.penalty,
            self.n_face,
        )[0]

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
        u0, sg, v = self._cp
        return _potentials(
            u0, sg, v, qs, self.border, self.focus, self.alpha, self.beta, self.penalty, self.n_face
        )
