"""The compiled kernels' calling convention: functions that run both in Python and
compiled into the kernels give the same results, to the bit."""

import math

import numba
import numpy as np

from omplgrasp.angles import turn, wrap
from omplgrasp.planners import lattice


# module level: a dispatcher made inside a test dies with it and leaves numba's weak
# proxies to it behind (tests/test_memory.py walks every live object)
@numba.njit
def _compiled_key_steps(q, q0, near, par):
    return lattice._key(q, q0, par), lattice.steps(near, par)


@numba.njit
def _compiled_angles(a, b, arr):
    return wrap(a), turn(a, b), wrap(arr)


def test_lattice_keys_and_steps_from_python_are_the_compiled_ones():
    """``lattice_key`` and ``steps`` run in Python and compiled into the search: the same
    keys (int64, wrapping as the compiled arithmetic does) and steps."""
    par = lattice.SearchParams(
        1.0, math.pi / 36, 1.0, 4.0, math.pi / 9, 3.0, 20.0, 1.5, 0.0, 40.0, 50, 72, 10, 1e6, False
    )

    rng = np.random.default_rng(1)
    q0 = np.array([100.3, 50.7, 0.3, 30.0])
    for _ in range(300):
        q = q0 + rng.uniform([-300, -300, -9, -30], [300, 300, 9, 10])
        near = float(rng.uniform(0, 40))
        key, stp = _compiled_key_steps(q, q0, near, par)
        assert lattice._key(q, q0, par) == key
        assert lattice.steps(near, par) == stp


def test_angles_from_python_are_the_compiled_ones():
    rng = np.random.default_rng(2)
    special = [0.0, -0.0, math.pi, -math.pi, np.nextafter(math.pi, 0), np.nextafter(-math.pi, -4), 1e300]
    values = np.concatenate([rng.uniform(-20, 20, 2000), np.arange(-8, 9) * math.pi / 2, special])
    for a, b in zip(values, np.roll(values, 1)):
        w, t, _ = _compiled_angles(float(a), float(b), values[:1])
        assert np.float64(wrap(float(a))).tobytes() == np.float64(w).tobytes()
        assert np.float64(turn(float(a), float(b))).tobytes() == np.float64(t).tobytes()
    assert wrap(values).tobytes() == _compiled_angles(0.0, 0.0, values)[2].tobytes()
    assert math.isnan(wrap(math.inf)) and np.isnan(wrap(np.array([np.nan, np.inf]))).all()
