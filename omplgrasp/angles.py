"""Angles (radians) as OMPL's ``SO2StateSpace`` holds and interpolates them: one convention.

OMPL keeps a yaw in ``[-pi, pi)`` (``SO2StateSpace::enforceBounds`` and
``satisfiesBounds``) and interpolates from ``a`` to ``b`` (both in that range)
by the signed turn

* ``b - a`` when ``|b - a| <= pi``, so a half turn of ``b - a = +pi`` turns
  by ``+pi`` and one of ``-pi`` by ``-pi``: from ``a`` to ``b`` and back the
  gripper sweeps the same arc;
* else ``b - a - 2 pi`` (``b - a > pi``) or ``b - a + 2 pi`` (``b - a < -pi``).

:func:`wrap` is the map of an angle into ``[-pi, pi)`` (what
:meth:`omplgrasp.ompl.space.GraspSpace.set_state` stores), :func:`turn` that
signed turn.  The motion checks (:func:`omplgrasp.motion.motion_free`), the
path verification, the objective's integration and the search all take a
motion's turn from :func:`turn`, so they sweep the arc that OMPL's own
interpolation (``si.getStateSpace().interpolate``, ``PathGeometric.interpolate``)
sweeps, in both directions.

Both run from Python (plain float arithmetic, or numpy's on arrays) and in
compiled kernels (a numba overload, the same operations: bit for bit the same
results); :func:`wrap` takes a float or a float array.
"""

from __future__ import annotations

import math

import numpy as np
from numba.extending import overload

__all__ = ["TWO_PI", "lattice_angle", "turn", "wrap"]

TWO_PI = 2.0 * math.pi


def wrap(a):
    """Angle(s) wrapped to ``[-pi, pi)`` (radians), as OMPL bounds a yaw.

    Parameters
    ----------
    a : float or float array
        Angles (radians).

    Returns
    -------
    float or float array
        ``(a + pi) mod 2 pi - pi``; ``-pi`` where that rounds to ``pi`` (just
        below ``-pi``), NaN where ``a`` is not finite.
    """
    if isinstance(a, (int, float)):
        return _wrap(float(a))
    with np.errstate(invalid="ignore"):  # NaN where not finite, as for a float
        return _wrap(np.asarray(a, np.float64))


def _wrap(a):
    r = (a + math.pi) % TWO_PI - math.pi
    return r - TWO_PI * (r >= math.pi)  # r itself (bit for bit) but for the rounding to pi


def turn(a, b):
    """The signed turn (radians) of OMPL's interpolation from yaw ``a`` to yaw ``b``.

    Parameters
    ----------
    a, b : float
        The two yaws (radians); exactly OMPL's rule (module docstring) when
        both lie in ``[-pi, pi)`` as OMPL's states hold them, else the same
        up to the rounding of ``b - a`` at a half turn.

    Returns
    -------
    float
        In ``[-pi, pi]``: ``+pi`` for ``b - a = pi``, ``-pi`` for ``b - a = -pi``,
        so that ``turn(b, a) = -turn(a, b)``.
    """
    return _turn(float(a), float(b))


def _turn(a, b):
    d = b - a
    # OMPL: from + (d - 2 pi) t past a half turn one way, from + (d + 2 pi) t the other
    if d > math.pi:
        d -= TWO_PI
    elif d < -math.pi:
        d += TWO_PI
    if d > math.pi or d < -math.pi:  # yaws outside [-pi, pi): more than a turn apart
        d = wrap(d)
    return d


def lattice_angle(k: int, n: int) -> float:
    """The yaw (radians, in ``[-pi, pi]``) of orientation ``k`` of ``n`` evenly spaced ones.

    ``2 pi k / n`` to the nearest multiple of ``2 pi`` (``math.remainder``): the
    half turn of an even ``n`` is ``+pi``, where :func:`wrap` gives ``-pi`` (the
    same yaw; the navigation lattice's slices have always been drawn this way).
    """
    return math.remainder(TWO_PI * k / n, TWO_PI)


# In compiled code the same two functions, compiled into their callers.
@overload(wrap, inline="always")
def _wrap_overload(a):
    return _wrap


@overload(turn, inline="always")
def _turn_overload(a, b):
    return _turn
