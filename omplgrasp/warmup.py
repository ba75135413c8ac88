"""Compile (or load from numba's cache) every compiled kernel once per process.

The first call of a numba kernel compiles it -- seconds on a new machine, a
second or so to load from the cache after that.  Planning calls this before
its clock starts, so that time limits and timings measure planning only.

A signal while the kernels load may not come out as the exception its
handler raised: loading a cached kernel calls back into Python from C (a
``KeyboardInterrupt`` raised there comes out as a ``SystemError``), Python
only prints an exception raised in a ``__del__`` or a callback that cannot
pass it on, and the search here runs inside OMPL's C++ ``solve``.  The
command line therefore records the signal in its handler and looks at the
record after this returns (:func:`omplgrasp.io.signalled`).

The first run of a new installation (or after a source changed) compiles
the kernels, which numba does one at a time in a process.  With two CPUs
or more, :func:`warmup` then starts a second process that compiles the
motion kernels (the swept footprint) and the search's key set and heap
(:data:`AHEAD`) into numba's on-disk
cache while this one compiles the fields, the footprint and the grasp
tests; it waits for that process before the search, whose loop calls the
motion kernels, and loads them from the cache.  numba writes each cache file
whole (a temporary file, renamed), so neither process reads half a file; a
kernel both compile is written twice, the same.  The second process ends
when it is done, with this one (its stdin closes), on Ctrl-C (SIGINT's
default action), or killed when this one stops waiting (an exception, a
signal, :data:`AHEAD_TIMEOUT`).  Whatever it did not cache this process
compiles itself, as it does when no CPU is idle for the second process
(:func:`idle_cpu`: one CPU, or a load average of the CPUs or more; it
would then make the first run slower), when the process cannot start, or with
``OMPLGRASP_COMPILE_JOBS=1`` (``2``: a second process whatever the load).
"""

from __future__ import annotations

import functools
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
from ompl import base as ob

from . import kernelcache, motion
from .candidates import enumerate_grasps
from .collision import GridCollider
from .config import Config
from .feasibility import diagnose
from .gripper import Gripper
from .ompl.log import quiet_ompl
from .ompl.validity import verify_path
from .planners import lattice, make_planner
from .planners.bfs_params import TABLE
from .planners.keyset import keyset, keyset_add, keyset_clear
from .problem import GraspProblem
from .scene import Scene

#: The kernels a second process compiles on a first run (:func:`compile_ahead`): the
#: motion tests and the search's key set and heap, which the search's loop calls.
AHEAD = (
    motion.motion_free,
    motion.motions_free,
    keyset,
    keyset_add,
    keyset_clear,
    lattice.seed_rng,
    lattice.push_restart,
)
#: Seconds to wait for the second process before compiling its kernels here.
AHEAD_TIMEOUT = 300.0
#: The environment variable that caps the compiling processes (``1``: this one only).
JOBS = "OMPLGRASP_COMPILE_JOBS"

_START, _STEP = (32.0, 14.0, 0.0, 16.0), (30.0, 14.0, 0.1, 14.0)


def warmup(guided: bool = True) -> float:
    """Run every kernel on a tiny problem; returns the seconds it took (once per process).

    Parameters
    ----------
    guided : bool
        The navigation guide's kernels too (:func:`guided_config`: the config's planner
        builds the guide); without, the paper's potential alone (a tenth of a second less
        to load).  Each is done once per process.
    """
    return _warmup(bool(guided))


@functools.cache
def _warmup(guided: bool) -> float:
    t0 = time.perf_counter()
    ahead = start_ahead()
    try:
        _warm(ahead, guided)
    finally:
        stop(ahead)
    return time.perf_counter() - t0


def guided_config(cfg: Config) -> bool:
    """Whether a config's planner may build the navigation guide.

    Parameters
    ----------
    cfg : Config
        A parsed config.

    Returns
    -------
    bool
        True for ``potential_bfs`` with a ``potential`` other than ``paper`` (its
        default, ``combined``, included).
    """
    if cfg.planner.name != "potential_bfs":
        return False
    return cfg.planner.params.get("potential", TABLE["potential"].default) != "paper"


def _tiny() -> tuple[Scene, Gripper]:
    """The scene and the gripper of the warm-up."""
    target = np.zeros((64, 64), bool)
    target[28:36, 26:38] = True
    obstacles = np.zeros_like(target)
    obstacles[5:10, 5:10] = True
    scene = Scene.from_masks(target, obstacles)
    gripper = Gripper(finger_length=8, finger_thickness=2, palm_thickness=2, min_opening=0, max_opening=16)
    return scene, gripper


def compile_ahead() -> None:
    """Compile (or load) the kernels of :data:`AHEAD`, with the types the search gives them."""
    collider = GridCollider(*_tiny())
    collider.motion_free(_START, _STEP)
    collider.motions_free(np.array([_START]), np.array([_STEP]))
    keys = keyset()
    keyset_add(keys, 1)
    keyset_clear(keys)
    lattice.seed_rng(1)
    heap = np.zeros(4), np.zeros(4, np.int64), np.zeros(16, np.int64)  # keys, nodes, counters
    lattice.push_restart(*heap, 0.0, 0, 1.0)


def _warm(ahead: subprocess.Popen | None, guided: bool) -> None:
    """The kernels on a tiny problem, those of :data:`AHEAD` once ``ahead`` has ended, and
    with ``guided`` the navigation guide's."""
    scene, gripper = _tiny()
    problem = GraspProblem(scene, gripper, start=_START)
    diagnose(problem)
    enumerate_grasps(problem.checker, problem.fields.focus, orientations=2)
    join(ahead)
    planner = _solve_tiny(problem, "paper")
    if guided:  # the guide's kernels, and the search's led by the guided potential
        _solve_tiny(problem, "navigation")
    q = planner.grasps()[0].q if planner.grasps() else (32.0, 24.0, 0.0, 12.0)
    problem.checker.check(q)
    problem.potential.value(q)
    problem.objective.motionCost(problem.state(_START), problem.state(_STEP))
    if planner.grasps():
        verify_path(problem, planner.path_to(planner.grasps()[0].node))
    keyset_clear(keyset())  # the search's refinement (a fine lattice from the start) clears a key set


def _solve_tiny(problem: GraspProblem, potential: str):
    """The paper's planner with ``potential`` solved on the tiny problem; the planner."""
    # more grasps than the first local search finds: a retraction and a restart run too
    # (no more: each grasp recorded is Python work, not a kernel to load); no best-grasp
    # phase: its 72 orientations call the kernels enumerate_grasps has loaded above
    params = {"max_grasps": 8, "best_grasp": False, "potential": potential}
    planner = make_planner("potential_bfs", problem.si, params)
    problem.ss.setPlanner(planner)
    calls = iter(range(200))
    with quiet_ompl():  # the solve's info lines say nothing about a warm-up
        problem.ss.solve(ob.PlannerTerminationCondition(lambda: next(calls, None) is None))
    return planner


def start_ahead() -> subprocess.Popen | None:
    """Start the second compiling process if the cache lacks a kernel of :data:`AHEAD`.

    Returns
    -------
    subprocess.Popen or None
        The process (:func:`ahead_main`); None with a warm cache, no idle
        CPU for it (:func:`idle_cpu`),
        ``OMPLGRASP_COMPILE_JOBS=1`` or a process that cannot start: this one
        compiles everything then.  ``OMPLGRASP_COMPILE_JOBS=2`` starts it
        whatever the CPUs and the load.
    """
    jobs = os.environ.get(JOBS, "").strip()
    if jobs == "1" or not sys.executable or all(kernelcache.cached(k) for k in AHEAD):
        return None
    if jobs != "2" and not idle_cpu():
        return None  # a second process would only add its start to the work
    root = str(Path(__file__).resolve().parents[1])  # this package, wherever it was imported from
    code = f"import sys; sys.path.insert(0, {root!r}); from omplgrasp.warmup import ahead_main; ahead_main()"
    try:
        return subprocess.Popen(
            [sys.executable, "-c", code],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    except OSError:
        return None


def ahead_main() -> None:
    """Run the second compiling process: :func:`compile_ahead`, ending with its parent.

    Ctrl-C ends it at once, and so does its stdin closing (the parent closed
    it, or ended).
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # Ctrl-C ends it at once, wherever numba is
    threading.Thread(target=_exit_at_eof, daemon=True).start()
    compile_ahead()


def _exit_at_eof() -> None:
    """End the process when stdin closes: its parent closed it, or ended."""
    try:
        sys.stdin.buffer.read()
    finally:
        os._exit(0)


def join(ahead: subprocess.Popen | None) -> None:
    """Wait for the second process (:data:`AHEAD_TIMEOUT` at most): its kernels are cached then.

    Parameters
    ----------
    ahead : subprocess.Popen or None
        The process (:func:`start_ahead`); killed after the time-out, and
        this process compiles what it did not cache.
    """
    if ahead is not None:
        try:
            ahead.wait(AHEAD_TIMEOUT)
        except subprocess.TimeoutExpired:
            stop(ahead)  # and compile its kernels here


def stop(ahead: subprocess.Popen | None) -> None:
    """End the second process if it still runs, and reap it.

    Parameters
    ----------
    ahead : subprocess.Popen or None
        The process (:func:`start_ahead`); None does nothing.
    """
    if ahead is None:
        return
    if ahead.poll() is None:
        ahead.kill()
    ahead.wait()
    if ahead.stdin is not None:
        ahead.stdin.close()


def idle_cpu() -> bool:
    """Whether a second compiling process would have a CPU of its own.

    Two CPUs or more, and a load average of the last minute below the CPUs
    (where there is one; it counts this process's own work, and an install's
    just before it).  Measured on two CPUs, against one compiling process: at
    a load average of 1.2 to 1.6, a first run 30% faster (13 s, not 18 s); at
    2.9 to 3.3, 5-10% slower (the two share one CPU).

    Returns
    -------
    bool
        Whether a CPU is idle for it.
    """
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):  # no load average here
        load = 0.0
    return _cpus() >= 2 and load < _cpus()


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1
