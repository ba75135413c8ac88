"""OMPL's log level, lowered while omplgrasp plans (:func:`quiet_ompl`)."""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterator
from contextlib import contextmanager

from ompl import util as ou

__all__ = ["quiet_ompl"]

_log_lock = threading.Lock()
_log_users = 0  # the quiet_ompl() blocks running, in every thread
_log_saved = None  # the level before the first of them entered


@contextmanager
def quiet_ompl() -> Iterator[None]:
    """OMPL's log level at ``LOG_ERROR`` while any :func:`omplgrasp.plan` of the process runs.

    OMPL's info lines and its expected warning that a stable-grasp goal cannot
    be sampled say nothing to a user of :func:`plan`; with the ``omplgrasp``
    logger at ``DEBUG`` (``-vv``) OMPL's level is left as it is.  The level is one for
    the whole process, so the calls share it under a lock: the first to enter
    saves the level and lowers it, the last to leave restores it (concurrent
    calls in threads never restore it while another one runs).  A level set by
    other code while a :func:`plan` runs is replaced by the saved one when the
    last call leaves.
    """
    global _log_users, _log_saved
    if logging.getLogger("omplgrasp").isEnabledFor(logging.DEBUG):
        yield  # asked for: OMPL's own lines too
        return
    with _log_lock:
        if _log_users == 0:
            _log_saved = ou.getLogLevel()
            ou.setLogLevel(ou.LOG_ERROR)
        _log_users += 1
    try:
        yield
    finally:
        with _log_lock:
            _log_users -= 1
            if _log_users == 0:
                ou.setLogLevel(_log_saved)
