"""The first run's second compiling process (:mod:`omplgrasp.warmup`).

Each test runs the warm-up in a fresh process with its own empty numba cache
(a new install): the motion kernels compiled by the second process and loaded
here, no process left behind (Ctrl-C, the first process killed), interrupted
runs leaving a cache the next run completes, one process with one CPU.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# the warm-up, and what this process compiled (numba's compile events) and left running
RUN = """import json, os, sys
import numba.core.event as ev
compiled = []

class Compiles(ev.Listener):
    def on_start(self, event):
        compiled.append(event.data["dispatcher"].py_func.__qualname__)

    def on_end(self, event):
        pass

ev.register("numba:compile", Compiles())
from omplgrasp import kernelcache, warmup
print("started", flush=True)
warmup.warmup()
try:
    left = os.waitpid(-1, os.WNOHANG)[0]  # 0: a child still runs
except ChildProcessError:
    left = None  # no child at all
cached = [kernelcache.cached(k) for k in warmup.AHEAD]
print(json.dumps({"compiled": compiled, "left": left, "cached": cached}))
"""

AHEAD = {
    "motion_free",
    "motions_free",
    "swept_code",
    "keyset",
    "keyset_add",
    "keyset_clear",
    "seed_rng",
    "push_restart",
}

pytestmark = pytest.mark.skipif(
    len(os.sched_getaffinity(0)) < 2 if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1) < 2,
    reason="one CPU: the warm-up compiles in one process",
)


def _env(cache: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "OMPLGRASP_COMPILE_JOBS")}
    return {**env, "PYTHONPATH": str(ROOT), "NUMBA_CACHE_DIR": str(cache), **extra}


def _warm(cache: Path, **extra: str) -> dict:
    """The warm-up in a process of its own, a second one forced (a busy machine runs none)."""
    done = subprocess.run(
        [sys.executable, "-c", RUN],
        env=_env(cache, OMPLGRASP_COMPILE_JOBS="2", **extra),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def _cached(cache: Path) -> list[bool]:
    """Whether the cache holds each kernel of ``AHEAD`` (seen from another process)."""
    code = "from omplgrasp import kernelcache, warmup\nprint([kernelcache.cached(k) for k in warmup.AHEAD])"
    done = subprocess.run(
        [sys.executable, "-c", code], env=_env(cache), capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return eval(done.stdout.strip().splitlines()[-1])


def _children(pid: int) -> list[int]:
    try:
        tasks = Path(f"/proc/{pid}/task").iterdir()
        return [int(c) for t in tasks for c in (t / "children").read_text().split()]
    except OSError:
        return []


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rpartition(")")[2].split()[0] != "Z"  # a zombie has ended


def _started(cache: Path) -> tuple[subprocess.Popen, int]:
    """A warm-up from an empty cache in its own session, and the pid of its second process."""
    proc = subprocess.Popen(
        [sys.executable, "-c", RUN],
        env=_env(cache, OMPLGRASP_COMPILE_JOBS="2"),
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "started"
    deadline = time.monotonic() + 120
    while not (kids := _children(proc.pid)):
        assert time.monotonic() < deadline and proc.poll() is None, "no second process started"
        time.sleep(0.02)
    return proc, kids[0]


def _gone(pid: int, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while _alive(pid):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def test_one_compiling_process_with_one_cpu_or_when_asked(tmp_path):
    """An empty cache: a second process with ``OMPLGRASP_COMPILE_JOBS=2``; none with one CPU
    or ``OMPLGRASP_COMPILE_JOBS=1``; with two CPUs, one unless the machine is busy."""
    code = (
        "import os, sys\nfrom omplgrasp import warmup\n"
        "if sys.argv[1] == 'one': os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})\n"
        "before = os.getloadavg()[0]\nahead = warmup.start_ahead()\nwarmup.stop(ahead)\n"
        "print(ahead is not None, before, os.getloadavg()[0], len(os.sched_getaffinity(0)))"
    )
    for case, extra, expected in [
        ("two", {"OMPLGRASP_COMPILE_JOBS": "2"}, "True"),
        ("one", {}, "False"),
        ("two", {"OMPLGRASP_COMPILE_JOBS": "1"}, "False"),
        ("two", {}, "auto"),
    ]:
        if case == "one" and not hasattr(os, "sched_setaffinity"):
            continue
        done = subprocess.run(
            [sys.executable, "-c", code, case],
            env=_env(tmp_path, **extra),
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert done.returncode == 0, done.stderr[-3000:]
        started, before, after, cpus = done.stdout.strip().splitlines()[-1].split()
        if expected == "auto":  # a second process unless the CPUs are busy (the same before and after)
            idle = {float(load) < int(cpus) for load in (before, after)}
            expected = str(idle.pop()) if len(idle) == 1 else started
        assert started == expected, (case, extra, before, after)


def test_a_first_run_compiles_the_motion_kernels_in_a_second_process(tmp_path):
    """Ctrl-C ends both processes; the next run completes the cache, the second process
    compiling its kernels, this one the rest; the run after it compiles nothing."""
    if Path("/proc/self/task").exists():  # /proc finds the second process
        proc, helper = _started(tmp_path)
        os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole process group
        proc.wait(timeout=300)
        assert proc.returncode != 0
        assert _gone(helper, 30)
        assert _cached(tmp_path)[:2] == [False, False]  # ended at once, not after its work

    got = _warm(tmp_path)  # what the interrupted run cached is loaded, the rest compiled
    assert AHEAD.isdisjoint(got["compiled"]), "this process compiled the second one's kernels"
    assert "best_first" in got["compiled"]  # the rest here
    assert got["cached"] == [True] * 7
    assert got["left"] is None  # the second process ended and was reaped

    again = _warm(tmp_path)  # a warm cache: nothing compiled, no second process
    assert again["compiled"] == [] and again["left"] is None


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs /proc to find the second process")
def test_the_second_process_ends_with_the_first(tmp_path):
    proc, helper = _started(tmp_path)
    proc.kill()  # no clean-up in the first: the second sees its stdin close
    proc.wait(timeout=60)
    assert _gone(helper, 30)
    assert _cached(tmp_path)[:2] == [False, False]  # ended at once, not after its work
