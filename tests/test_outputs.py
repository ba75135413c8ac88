"""Outputs are never an input, are written as one transaction, and survive signals.

Every refused output is exit code 2 with one line on stderr naming the option
and the path, and leaves the folder as it was: the old files with their old
content, no temporary file.  SIGINT and SIGTERM, wherever they land, end a
run with 130 / 143 and one line, and the same folder state -- or, if they
land once the outputs are in place, the run ends normally with the new files.

The refusals are checked before planning, so most tests call
:func:`omplgrasp.cli.main` in this process; the signal tests run
``python -m omplgrasp`` (the real handlers, the real exit code).
"""

from __future__ import annotations

import copy
import errno
import importlib
import json
import os
import select
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from support import SMALL_GRIPPER, run_cli, write_yaml

from omplgrasp import cli
from omplgrasp import io as oio
from omplgrasp.cli import main

BASE = {
    "scene": {"polygons": {"shape": [120, 120], "target": [[50, 50], [70, 50], [70, 70], [50, 70]]}},
    "gripper": SMALL_GRIPPER,
    "start": [60, 20, 0.0, 40],
    "planner": {"name": "potential_bfs", "time_limit": 2.0, "seed": 1, "params": {"max_grasps": 1}},
}
#: A run that plans for the whole 30 s: plenty of time for a signal to land while it searches.
LONG = ["--set", "planner.time_limit=30", "--set", "planner.params.max_grasps=1000"]
OLD = {"r.json": b'{"old": "result"}\n', "r.png": b"an old picture"}


def make_config(tmp_path: Path, **scene) -> Path:
    raw = copy.deepcopy(BASE)
    if scene:
        raw["scene"] = scene
    return write_yaml(tmp_path / "c.yaml", raw)


def image_config(tmp_path: Path) -> Path:
    """A camera image (a dark disc) and masks beside the config; the config names the image."""
    img = np.full((120, 120), 200, np.uint8)
    cv2.circle(img, (60, 60), 12, 40, -1)
    cv2.imwrite(str(tmp_path / "scene.png"), img)
    return make_config(tmp_path, image="scene.png")


def mask_config(tmp_path: Path) -> Path:
    target = np.zeros((120, 120), np.uint8)
    target[50:70, 50:70] = 255
    obstacles = np.zeros_like(target)
    obstacles[110:, :10] = 255
    cv2.imwrite(str(tmp_path / "t.png"), target)
    cv2.imwrite(str(tmp_path / "o.png"), obstacles)
    return make_config(tmp_path, target_mask="t.png", obstacle_mask="o.png")


def old_outputs(folder: Path) -> dict[str, bytes]:
    """Old r.json and r.png in ``folder``; returns the folder's files and their content."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in OLD.items():
        (folder / name).write_bytes(data)
    return snapshot(folder)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: (p.read_bytes() if p.is_file() else b"<dir>") for p in sorted(folder.iterdir())}


def one_error(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("omplgrasp: error: "), err
    return lines[0].removeprefix("omplgrasp: error: ")


def refused(argv: list[str], capsys, *words: str) -> str:
    """Run ``argv`` in this process: exit 2, one line naming every word."""
    code = main([*argv, "--quiet"])
    msg = one_error(capsys.readouterr().err)
    assert code == 2, msg
    for word in words:
        assert word in msg, msg
    return msg


# -- an input as output -----------------------------------------------------------------------
def _config_itself(tmp_path):
    cfg = make_config(tmp_path)
    return cfg, ["--json", str(cfg)], ["--json", "c.yaml", "the config file"]


def _config_relative(tmp_path):
    cfg = make_config(tmp_path)
    (tmp_path / "sub").mkdir()
    return cfg, ["--png", str(tmp_path / "sub" / ".." / "c.yaml")], ["--png", "the config file"]


def _config_via_symlink(tmp_path):
    cfg = make_config(tmp_path)
    (tmp_path / "link.yaml").symlink_to(cfg)
    return cfg, ["--json", str(tmp_path / "link.yaml")], ["--json", "link.yaml", "the config file"]


def _config_via_hard_link(tmp_path):
    cfg = make_config(tmp_path)
    os.link(cfg, tmp_path / "twin.yaml")
    return cfg, ["--json", str(tmp_path / "twin.yaml")], ["--json", "the config file"]


def _config_own_output(tmp_path):
    raw = copy.deepcopy(BASE)
    raw["output"] = {"json": "c.yaml"}
    return write_yaml(tmp_path / "c.yaml", raw), [], ["output.json", "c.yaml", "the config file"]


def _image(tmp_path):
    cfg = image_config(tmp_path)
    return cfg, ["--png", str(tmp_path / "scene.png")], ["--png", "scene.png", "scene.image"]


def _image_via_symlink(tmp_path):
    cfg = image_config(tmp_path)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "pic.png").symlink_to(tmp_path / "scene.png")
    return cfg, ["--png", str(tmp_path / "out" / "pic.png")], ["--png", "pic.png", "scene.image"]


def _target_mask(tmp_path):
    cfg = mask_config(tmp_path)
    return cfg, ["--json", str(tmp_path / "t.png")], ["--json", "t.png", "scene.target_mask"]


def _obstacle_mask(tmp_path):
    cfg = mask_config(tmp_path)
    return cfg, ["--png", str(tmp_path / "o.png")], ["--png", "o.png", "scene.obstacle_mask"]


INPUTS = {
    "config": _config_itself,
    "config, relative path": _config_relative,
    "config via a symlink": _config_via_symlink,
    "config via a hard link": _config_via_hard_link,
    "config's own output.json": _config_own_output,
    "scene.image": _image,
    "scene.image via a symlink": _image_via_symlink,
    "scene.target_mask": _target_mask,
    "scene.obstacle_mask": _obstacle_mask,
}


@pytest.mark.parametrize("case", list(INPUTS))
def test_an_input_is_never_an_output(tmp_path, capsys, case):
    cfg, extra, words = INPUTS[case](tmp_path)
    before = snapshot(tmp_path)
    msg = refused(["plan", str(cfg), *extra], capsys, *words)
    assert "input" in msg and "choose another" in msg
    assert snapshot(tmp_path) == before


def test_relative_output_naming_the_config_from_another_folder(tmp_path, capsys, monkeypatch):
    cfg = make_config(tmp_path)
    (tmp_path / "work").mkdir()
    monkeypatch.chdir(tmp_path / "work")
    before = snapshot(tmp_path)
    refused(["plan", str(cfg), "--json", "../c.yaml"], capsys, "--json", "the config file")
    assert snapshot(tmp_path) == before


def test_fields_and_render_refuse_their_inputs(tmp_path, capsys):
    cfg = make_config(tmp_path)
    refused(["fields", str(cfg), "--png", str(cfg)], capsys, "--png", "the config file")
    result = tmp_path / "r.json"
    result.write_text(json.dumps({"schema": "omplgrasp.result/1", "config": str(cfg)}))
    before = snapshot(tmp_path)
    refused(["render", str(result), "--png", str(result)], capsys, "--png", "the result JSON")
    refused(["render", str(result), "--png", str(cfg)], capsys, "--png", "the config file")
    assert snapshot(tmp_path) == before


# -- one file twice, not a regular file -------------------------------------------------------
def _same_twice(tmp_path):
    out = tmp_path / "out" / "r.json"
    return ["--json", str(out), "--png", str(out)], ["--png", "r.json", "--json", "own"]


def _same_twice_via_symlink(tmp_path):
    (tmp_path / "out" / "alias.png").symlink_to(tmp_path / "out" / "r.png")
    return ["--json", str(tmp_path / "out" / "alias.png"), "--png", str(tmp_path / "out" / "r.png")], [
        "--png"
    ]


def _directory(tmp_path):
    (tmp_path / "out" / "d").mkdir()
    return ["--json", str(tmp_path / "out" / "d")], ["--json", "is a directory", "file name"]


def _existing_folder_as_png(tmp_path):
    return ["--png", str(tmp_path / "out")], ["--png", "is a directory"]


def device(tmp_path: Path, name: str) -> str:
    """A character device to name as an output: a copy of /dev/null or /dev/full made in
    ``tmp_path`` when the tests run as root (a regression must not replace the real ones:
    root may rename over them), else the real one (it cannot)."""
    real = os.stat(f"/dev/{name}")
    if os.geteuid() != 0:
        return f"/dev/{name}"
    path = tmp_path / name
    os.mknod(path, stat.S_IFCHR | 0o666, real.st_rdev)
    return str(path)


def _dev_null(tmp_path):
    return ["--json", device(tmp_path, "null")], ["--json", "null", "a device", "regular file"]


def _dev_full(tmp_path):
    return ["--png", device(tmp_path, "full")], ["--png", "full", "a device"]


def _fifo(tmp_path):
    os.mkfifo(tmp_path / "out" / "pipe")
    return ["--json", str(tmp_path / "out" / "pipe")], ["--json", "FIFO"]


def _under_a_file(tmp_path):
    (tmp_path / "out" / "file.txt").write_text("a file\n")
    return ["--json", str(tmp_path / "out" / "file.txt" / "r.json")], ["--json", "file.txt", "not a folder"]


def _deep_under_a_file(tmp_path):
    (tmp_path / "out" / "file.txt").write_text("a file\n")
    path = tmp_path / "out" / "file.txt" / "sub" / "r.png"
    return ["--png", str(path)], ["--png", "file.txt", "not a folder"]


def _png_to_stdout(tmp_path):
    return ["--png", "-"], ["--png", "--json"]


KINDS = {
    "the same file twice": _same_twice,
    "the same file twice via a symlink": _same_twice_via_symlink,
    "a directory": _directory,
    "an existing folder as --png": _existing_folder_as_png,
    "/dev/null": _dev_null,
    "/dev/full": _dev_full,
    "a FIFO": _fifo,
    "a path under a regular file": _under_a_file,
    "a path deep under a regular file": _deep_under_a_file,
    "a picture to stdout": _png_to_stdout,
}


@pytest.mark.parametrize("case", list(KINDS))
def test_outputs_are_regular_files_of_their_own(tmp_path, capsys, case):
    cfg = make_config(tmp_path)
    old_outputs(tmp_path / "out")
    extra, words = KINDS[case](tmp_path)
    before = snapshot(tmp_path / "out")
    refused(["plan", str(cfg), *extra], capsys, *words)
    assert snapshot(tmp_path / "out") == before


def test_fields_refuses_a_device(tmp_path, capsys):
    refused(["fields", str(make_config(tmp_path)), "--png", device(tmp_path, "null")], capsys, "a device")


# -- a folder that cannot be written, a full disk ---------------------------------------------
@pytest.mark.skipif(os.geteuid() == 0, reason="root writes in a read-only folder")
def test_read_only_folder_for_real(tmp_path, capsys):
    cfg = make_config(tmp_path)
    before = old_outputs(tmp_path / "out")
    (tmp_path / "out").chmod(0o555)
    try:
        refused(["plan", str(cfg), "--json", str(tmp_path / "out" / "r.json")], capsys, "--json", "writ")
    finally:
        (tmp_path / "out").chmod(0o755)
    assert snapshot(tmp_path / "out") == before


def test_read_only_folder_is_refused_before_planning(tmp_path, capsys, monkeypatch):
    """As root every folder is writable: the folder's permission check is simulated."""
    cfg = make_config(tmp_path)
    before = old_outputs(tmp_path / "out")
    real_access = os.access
    ro = str(tmp_path / "out")
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if str(p) == ro else real_access(p, mode))
    msg = refused(["plan", str(cfg), "--png", str(tmp_path / "out" / "r.png")], capsys, "--png", ro)
    assert "permission denied" in msg and "folder you can write to" in msg
    assert snapshot(tmp_path / "out") == before


def _failing(monkeypatch, name: str, err: int, when) -> None:
    """Make ``os.<name>`` raise OSError(err) when ``when(*args)`` says so."""
    real = getattr(os, name)

    def fake(*args, **kwargs):
        if when(*args):
            raise OSError(err, os.strerror(err))
        return real(*args, **kwargs)

    monkeypatch.setattr(os, name, fake)


def _fd_is(fd, word: str) -> bool:
    return word in os.readlink(f"/proc/self/fd/{fd}")


WRITE_FAILURES = {
    # case: (os function, errno, when it fails, words of the message)
    "full disk at fsync": ("fsync", errno.ENOSPC, lambda fd: True, ["No space left", "free some space"]),
    "full disk writing the picture": (
        "write",
        errno.ENOSPC,
        lambda fd, data: _fd_is(fd, ".r.png."),
        ["--png", "No space left"],
    ),
    "folder made read-only while planning": (
        "open",
        errno.EACCES,
        lambda path, *a: ".r.json." in str(path),
        ["--json", "Permission denied", "folder you can write to"],
    ),
    "read-only file system": (
        "open",
        errno.EROFS,
        lambda path, *a: ".r.png." in str(path),
        ["--png", "Read-only file system"],
    ),
}


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc")
@pytest.mark.parametrize("case", list(WRITE_FAILURES))
def test_a_failed_write_replaces_nothing(tmp_path, capsys, monkeypatch, case):
    name, err, when, words = WRITE_FAILURES[case]
    cfg = make_config(tmp_path)
    out = tmp_path / "out"
    before = old_outputs(out)
    _failing(monkeypatch, name, err, when)
    code = main(["plan", str(cfg), "--json", str(out / "r.json"), "--png", str(out / "r.png"), "--quiet"])
    msg = one_error(capsys.readouterr().err)
    assert code == 2, msg
    for word in words:
        assert word in msg, msg
    assert snapshot(out) == before


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc")
def test_a_failed_write_leaves_no_folder_it_made(tmp_path, capsys, monkeypatch):
    cfg = make_config(tmp_path)
    name, err, when, _ = WRITE_FAILURES["full disk writing the picture"]
    _failing(monkeypatch, name, err, when)
    new = tmp_path / "new" / "deeper"
    code = main(["plan", str(cfg), "--json", str(new / "r.json"), "--png", str(new / "r.png"), "--quiet"])
    one_error(capsys.readouterr().err)
    assert code == 2
    assert not (tmp_path / "new").exists()


def test_a_failed_rename_puts_the_old_files_back(tmp_path, monkeypatch):
    """The second rename fails: the first target gets its old content back."""
    before = old_outputs(tmp_path)
    real, calls = os.replace, []

    def replace(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        return real(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    files = {tmp_path / "r.json": b"new json", tmp_path / "r.png": b"new png"}
    with pytest.raises(oio.OutputError, match="Input/output error"):
        oio.write_outputs(files)
    assert snapshot(tmp_path) == before


def test_a_new_file_is_removed_when_a_later_rename_fails(tmp_path, monkeypatch):
    real, calls = os.replace, []

    def replace(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        return real(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(oio.OutputError):
        oio.write_outputs({tmp_path / "a.json": b"a", tmp_path / "b.png": b"b"})
    assert list(tmp_path.iterdir()) == []


def test_outputs_are_written_through_a_symlink(tmp_path):
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "42.json").write_text("old")
    (tmp_path / "latest.json").symlink_to(tmp_path / "runs" / "42.json")
    oio.write_outputs({tmp_path / "latest.json": b"new"})
    assert (tmp_path / "latest.json").is_symlink()
    assert (tmp_path / "runs" / "42.json").read_bytes() == b"new"
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["42.json"]


def test_plan_writes_both_outputs(tmp_path, capsys):
    cfg = make_config(tmp_path)
    out = tmp_path / "out"
    old_outputs(out)
    code = main(["plan", str(cfg), "--json", str(out / "r.json"), "--png", str(out / "r.png"), "--quiet"])
    assert code == 0 and capsys.readouterr().err == ""
    assert json.loads((out / "r.json").read_text())["status"] == "exact_solution"
    assert (out / "r.png").read_bytes().startswith(b"\x89PNG")
    assert sorted(p.name for p in out.iterdir()) == ["r.json", "r.png"]


# -- standard output on a full device or a closed pipe ----------------------------------------
run = run_cli


def test_json_to_a_full_stdout(tmp_path):
    cfg = make_config(tmp_path)
    out = tmp_path / "out"
    before = old_outputs(out)
    with open("/dev/full", "w") as full:
        proc = subprocess.run(
            [sys.executable, "-m", "omplgrasp", "plan", str(cfg), "--json", "-", "--png", str(out / "r.png")],
            cwd=tmp_path,
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
        )
    assert proc.returncode == 2, proc.stderr
    msg = one_error(proc.stderr)
    assert "--json" in msg and "standard output" in msg and "No space left" in msg
    assert snapshot(out) == before  # the picture was not put in place either


def test_json_to_a_closed_pipe(tmp_path):
    cfg = make_config(tmp_path)
    proc = subprocess.Popen(
        [sys.executable, "-m", "omplgrasp", "plan", str(cfg), "--json", "-"],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    proc.stdout.close()  # nobody reads the result
    err = proc.stderr.read()
    assert proc.wait(timeout=120) == 2, err
    assert "standard output" in one_error(err)


# -- signals ----------------------------------------------------------------------------------
def _default_signals() -> None:
    """In the child: SIGINT and SIGTERM as a fresh shell gives them (the test runner may ignore them)."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_DFL)


def _handlers_installed(pid: int) -> bool:
    """The process catches SIGTERM: omplgrasp's handlers are in place (Python installs none)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = next(int(line.split()[1], 16) for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(caught & (1 << (signal.SIGTERM - 1)))


def _wait_for(pid: int, proc: subprocess.Popen, timeout: float = 60) -> None:
    end = time.monotonic() + timeout
    while not _handlers_installed(pid):
        assert proc.poll() is None, "the run ended before its handlers were installed"
        assert time.monotonic() < end, "no signal handlers after a minute"
        time.sleep(0.002)


def _read_until(fd: int, marker: bytes, timeout: float = 60) -> bytes:
    """Read a pty until ``marker`` appears (or it closes)."""
    data, end = b"", time.monotonic() + timeout
    while marker not in data and time.monotonic() < end:
        if select.select([fd], [], [], 0.1)[0]:
            try:
                chunk = os.read(fd, 4096)
            except OSError:  # the other end is closed
                break
            if not chunk:
                break
            data += chunk
    return data


MOMENTS = {
    # moment: seconds after the handlers are installed (None: once the planner runs)
    "right after start": 0.0,
    "while the kernels load": 0.3,
    "while planning": None,
}


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc to see the handlers")
@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("moment", list(MOMENTS))
def test_a_signal_ends_the_run_cleanly(tmp_path, moment, signame):
    """Wherever the signal lands: 130 / 143, one line, the old outputs intact, no temporary
    file -- or, if it lands after the outputs were put in place, a normal end with new files
    (not expected with a 30 s search, but not a failure of the guarantee)."""
    signum = getattr(signal, signame)
    cfg = make_config(tmp_path)
    out = tmp_path / "out"
    before = old_outputs(out)
    argv = [sys.executable, "-m", "omplgrasp", "plan", str(cfg), *LONG]
    argv += ["--json", str(out / "r.json"), "--png", str(out / "r.png")]
    delay = MOMENTS[moment]
    master = None
    if delay is None:  # stderr on a terminal: the progress line says when the search starts
        master, slave = os.openpty()
        proc = subprocess.Popen(argv, cwd=tmp_path, stderr=slave, preexec_fn=_default_signals)
        os.close(slave)
    else:
        proc = subprocess.Popen(argv, cwd=tmp_path, stderr=subprocess.PIPE, preexec_fn=_default_signals)
    try:
        _wait_for(proc.pid, proc)
        seen = b""
        if delay is None:
            seen = _read_until(master, b"planning with")
            assert b"planning with" in seen, seen
        else:
            time.sleep(delay)
        proc.send_signal(signum)
        if master is None:
            err = proc.communicate(timeout=60)[1].decode()
        else:
            # the lines after the one that said the search started (a read may end inside it)
            text = (seen + _read_until(master, b"\x00")).decode().replace("\r\n", "\n")
            err = text.split("planning with", 1)[1].partition("\n")[2]
            proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
        if master is not None:
            os.close(master)
    code = proc.returncode
    if code in (0, 1):  # it landed after the outputs were in place
        assert sorted(p.name for p in out.iterdir()) == ["r.json", "r.png"]
        assert json.loads((out / "r.json").read_text())["schema"] == "omplgrasp.result/1"
        return
    word = "interrupted" if signum == signal.SIGINT else "terminated"
    assert code == 128 + signum, err
    assert err.splitlines() == [f"omplgrasp: {word}"], err
    assert snapshot(out) == before


@pytest.fixture
def handlers():
    """omplgrasp's signal handlers in this process, for the test only."""
    saved = {s: signal.getsignal(s) for s in oio.SIGNALS}
    hook = sys.unraisablehook
    oio.catch_signals()
    yield
    for s, h in saved.items():
        signal.signal(s, h)
    sys.unraisablehook = hook
    oio.reset_signals()


def _kill_self(signum):
    os.kill(os.getpid(), signum)
    time.sleep(0.01)  # the handler runs at the next bytecode; give it one


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_writing_replaces_nothing(tmp_path, capsys, monkeypatch, handlers, signum):
    cfg = make_config(tmp_path)
    out = tmp_path / "out"
    before = old_outputs(out)
    real = os.fsync

    def fsync(fd):
        real(fd)
        if _fd_is(fd, ".r.png."):  # the second file: the first is complete
            _kill_self(signum)

    monkeypatch.setattr(os, "fsync", fsync)
    code = main(["plan", str(cfg), "--json", str(out / "r.json"), "--png", str(out / "r.png"), "--quiet"])
    assert code == 128 + signum
    assert capsys.readouterr().err.splitlines() == [
        "omplgrasp: " + ("interrupted" if signum == signal.SIGINT else "terminated")
    ]
    assert snapshot(out) == before


def test_a_signal_while_renaming_completes_the_transaction(tmp_path, capsys, monkeypatch, handlers):
    """Signals are held back while the files are renamed: both are replaced, the run ends normally."""
    cfg = make_config(tmp_path)
    out = tmp_path / "out"
    old_outputs(out)
    real = os.replace

    def replace(src, dst):
        _kill_self(signal.SIGTERM)
        return real(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    code = main(["plan", str(cfg), "--json", str(out / "r.json"), "--png", str(out / "r.png"), "--quiet"])
    assert code == 0 and capsys.readouterr().err == ""
    assert json.loads((out / "r.json").read_text())["status"] == "exact_solution"
    assert (out / "r.png").read_bytes().startswith(b"\x89PNG")
    assert sorted(p.name for p in out.iterdir()) == ["r.json", "r.png"]


def test_a_held_signal_stops_the_commit(tmp_path, handlers):
    before = old_outputs(tmp_path)
    with pytest.raises(oio.Interrupted):
        with oio.held_signals():
            _kill_self(signal.SIGINT)
            oio.write_outputs({tmp_path / "r.json": b"new", tmp_path / "r.png": b"new"})
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("how", ["swallowed", "turned into a SystemError"])
@pytest.mark.parametrize("where", ["warmup", "plan"])
def test_a_signal_a_library_loses_still_wins(tmp_path, capsys, monkeypatch, handlers, how, where):
    """numba's kernel loading and OMPL's C++ solve may lose the exception of a signal: the record wins."""
    module = importlib.import_module(f"omplgrasp.{where}")  # (omplgrasp.plan is also the function)
    real = getattr(module, where)

    def losing(*args, **kwargs):
        try:
            _kill_self(signal.SIGINT)
        except oio.Interrupted as exc:
            if how != "swallowed":
                raise SystemError("a result with an exception set") from exc
        return real(*args, **kwargs)

    monkeypatch.setattr(module, where, losing)
    monkeypatch.setattr(cli, where, losing)  # the command line's own name for it
    cfg = make_config(tmp_path)
    before = old_outputs(tmp_path / "out")
    code = main(["plan", str(cfg), "--json", str(tmp_path / "out" / "r.json"), "--quiet"])
    assert code == 130
    assert capsys.readouterr().err.splitlines() == ["omplgrasp: interrupted"]
    assert snapshot(tmp_path / "out") == before


def test_a_signal_ignored_at_start_stays_ignored(monkeypatch):
    saved = {s: signal.getsignal(s) for s in oio.SIGNALS}
    hook = sys.unraisablehook
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        oio.catch_signals()
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
    finally:
        for s, h in saved.items():
            signal.signal(s, h)
        sys.unraisablehook = hook
        oio.reset_signals()


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("[" * 100_000 + "]" * 100_000, "RecursionError"),
        ('{"schema": "omplgrasp.result/1", "config": 5}', "is not a path"),
        ('{"schema": "omplgrasp.result/2"}', "not an omplgrasp.result/1"),
    ],
)
def test_render_refuses_a_hostile_result(tmp_path, capsys, text, words):
    result = tmp_path / "r.json"
    result.write_text(text)
    code = main(["render", str(result), "--png", str(tmp_path / "x.png")])
    msg = one_error(capsys.readouterr().err)
    assert code == 2 and words in msg, msg
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"path": "abc"}, "path must be"),
        ({"path": [[1e300, 1e300, 0, 60]]}, "path must be"),
        ({"path": [[1, 2], [3, 4, 5, 6, 7]]}, "path must be"),
        ({"grasps": [{"q": [1, 2]}]}, "grasps[0].q must be"),
        ({"start": [float("nan")] * 4}, "start must be"),
        ({"scene": {"shape": [77, 66]}}, "not the config's"),
    ],
)
def test_render_refuses_a_result_it_cannot_draw(tmp_path, capsys, change, words):
    cfg = make_config(tmp_path)
    good = tmp_path / "good.json"
    assert main(["plan", str(cfg), "--json", str(good), "--quiet"]) in (0, 1)
    capsys.readouterr()
    doc = json.loads(good.read_text()) | change
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    code = main(["render", str(bad), "--png", str(tmp_path / "x.png")])
    msg = one_error(capsys.readouterr().err)
    assert code == 2 and words in msg, msg
    assert not (tmp_path / "x.png").exists()
