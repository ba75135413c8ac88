"""Sets of lattice keys for the paper's planner: numba typed dicts ``int64 -> bool``,
made and changed from Python through cached kernels.

Called from the interpreter, ``numba.typed.Dict.empty``, ``d[key] = value`` and
``d.clear()`` compile numba's own helpers for the key and value types in every
process, outside numba's cache: about two seconds of each plan's start-up.  The
kernels here do the same in compiled code and come from the cache like the
planner's.  The search kernels (:mod:`omplgrasp.planners.lattice`) take the
dicts as they are.
"""

from __future__ import annotations

import numba

__all__ = ["keyset", "keyset_add", "keyset_clear"]


@numba.njit(cache=True, nogil=True)
def keyset():
    """A new, empty set of keys (``numba.typed.Dict[int64, bool]``)."""
    return numba.typed.Dict.empty(numba.types.int64, numba.types.boolean)


@numba.njit(cache=True, nogil=True)
def keyset_add(keys, key):
    """``keys[key] = True``."""
    keys[key] = True


@numba.njit(cache=True, nogil=True)
def keyset_clear(keys):
    """``keys.clear()``."""
    keys.clear()
