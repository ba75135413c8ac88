"""Output files: checked before the run, written as one transaction, safe from signals.

A run's outputs (the result JSON, the picture) are checked before any work
by :func:`check_outputs`: each must be a regular file or a new name in a
folder that can be written, none may be an input of the run, and no file
may be named twice.  :func:`write_outputs` then writes them all or none:
every file goes to a temporary file in its target folder first; only when
all are complete are they renamed into place, with SIGINT and SIGTERM held
back, so a failed or interrupted run replaces no old output and leaves no
temporary file.  A path that is a symbolic link is written through: the
link stays, the file it points to is replaced.

:func:`catch_signals` (installed by the console entry point, :func:`omplgrasp.cli.entry`,
first thing; importing the package installs no handler)
makes SIGINT and SIGTERM raise :class:`Interrupted` and remembers them, so
that a signal whose exception some library swallowed or turned into another
one (numba's cache loading gives a ``SystemError``, a C++ callback of OMPL
another error) still stops the run: see :func:`signalled`.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import secrets
import signal
import stat
import sys
import threading
from collections.abc import Iterator, Mapping
from pathlib import Path

import cv2
import numpy as np

from .errors import OutputError

__all__ = [
    "Interrupted",
    "OutputError",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_png",
    "catch_signals",
    "check_outputs",
    "encode_png",
    "finish_signals",
    "held_signals",
    "raise_if_signalled",
    "signalled",
    "write_outputs",
]

#: The signals that stop a run; exit code 128 + the signal's number.
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):
    """SIGINT or SIGTERM stopped the run (raised by the handlers of :func:`catch_signals`)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


# -- signals ----------------------------------------------------------------------------------
class _SignalState:
    """What the handlers of :func:`catch_signals` have seen (one run at a time)."""

    caught: int | None = None  # the first SIGINT or SIGTERM of this run
    held: int = 0  # depth of held_signals() blocks
    final: bool = False  # the run's outcome is decided: signals no longer change it


_state = _SignalState()


def catch_signals() -> None:
    """Install handlers that make SIGINT and SIGTERM raise :class:`Interrupted` (main thread only).

    Python's own SIGINT handler raises ``KeyboardInterrupt``, which library code
    may swallow or turn into another exception, and SIGTERM has no Python
    handler at all (the process dies without cleaning up).  These handlers also
    record the signal, so :func:`signalled` tells the truth whatever became of
    the exception; inside :func:`held_signals` they record without raising.
    A signal ignored when the process started (``cmd &`` in a script ignores
    SIGINT) stays ignored, as Python itself does.  Once a signal is caught,
    the exceptions Python can only print ("Exception ignored in ...") are not
    printed.
    """
    reset_signals()
    for signum in SIGNALS:
        if signal.getsignal(signum) is not signal.SIG_IGN:  # ignored from the start: a background job
            signal.signal(signum, _on_signal)
    if not getattr(sys.unraisablehook, "_omplgrasp", False):
        sys.unraisablehook = _quiet_after_signal(sys.unraisablehook)


def _quiet_after_signal(hook):
    """``sys.unraisablehook`` that prints nothing once a signal stopped the run: the errors
    Python can only print (in a ``__del__`` of an object the signal left half made) are its
    echoes, not news, and the run's last word is one line."""

    def quiet(unraisable) -> None:
        if _state.caught is None:
            hook(unraisable)

    quiet._omplgrasp = True
    return quiet


def reset_signals() -> None:
    """Forget the signals of an earlier run in this process (handlers stay installed)."""
    _state.caught = None
    _state.final = False


def _on_signal(signum: int, frame) -> None:
    if _state.caught is None:
        _state.caught = signum
    if not _state.held and not _state.final:
        raise Interrupted(signum)


def signalled() -> int | None:
    """The SIGINT or SIGTERM caught during this run and not yet overtaken by its end, or ``None``."""
    return None if _state.final else _state.caught


def raise_if_signalled() -> None:
    """Raise :class:`Interrupted` if a signal was caught (its exception may have been swallowed)."""
    signum = signalled()
    if signum is not None:
        raise Interrupted(signum)


def finish_signals() -> int | None:
    """Decide the run's outcome: from now on a signal is recorded but no longer raises.

    Returns the signal caught before, if any (the outcome is then "interrupted")."""
    signum = signalled()
    _state.final = True
    return signum


@contextlib.contextmanager
def held_signals() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back inside the block; deliver them when it ends.

    The signals are blocked in this thread (``pthread_sigmask``, which holds
    back even a default action that would kill the process), and the handlers
    of :func:`catch_signals` only record them (a signal delivered to another
    thread still runs Python's handler in the main thread).  Leaving the
    outermost block in the main thread raises :class:`Interrupted` if a signal
    was caught, unless the run's outcome is already final.
    """
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS) if hasattr(signal, "pthread_sigmask") else None
    _state.held += 1
    try:
        yield
    finally:
        _state.held -= 1
        if mask is not None:
            # a held signal is delivered here, by pthread_sigmask itself: its handler raises
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        if not _state.held and threading.current_thread() is threading.main_thread():
            raise_if_signalled()


def _pending_signal() -> int | None:
    """The signal waiting to stop the run: caught by the handlers, or blocked and pending."""
    if signalled() is not None:
        return signalled()
    pending = set(signal.sigpending()) & set(SIGNALS) if hasattr(signal, "sigpending") else set()
    return min(pending, default=None)


# -- checking output paths --------------------------------------------------------------------
def check_outputs(
    outputs: Mapping[str, str | os.PathLike | None],
    inputs: Mapping[str, str | os.PathLike | None] | None = None,
) -> None:
    """Refuse, before any work, outputs that cannot be written or would destroy an input.

    ``outputs`` maps a name for messages (the option: ``"--json"``,
    ``"output.png"``) to a path, ``None`` (no such output) or ``"-"``
    (standard output); ``inputs`` maps what each input is (``"the config
    file"``, ``"scene.image"``) to its path.  Raises :class:`OutputError`, one
    line naming the option, the path and the fix, when an output is a
    directory, a device, a FIFO or under a regular file, lies in a folder
    that cannot be written, is one of the inputs (after symbolic links and
    relative paths, and hard links when both exist), or is named twice.
    """
    seen: dict[str, str] = {}
    for label, path in outputs.items():
        if path is None or str(path) == "-":
            continue
        path = os.fspath(path)
        check_output_path(label, path)
        for what, source in (inputs or {}).items():
            if source is not None and _same_file(path, os.fspath(source)):
                raise OutputError(
                    f"{label}: {path!r} is {what}, an input of this run; writing it would destroy the "
                    "input: choose another output file"
                )
        for other, earlier in seen.items():
            if _same_file(path, earlier):
                raise OutputError(
                    f"{label}: {path!r} is also the {other} output; give each output a file of its own"
                )
        seen[label] = path


def check_output_path(label: str, path: str | os.PathLike) -> Path:
    """Check that ``path`` can take an output; returns the file to replace (symbolic links followed).

    Raises :class:`OutputError` (one line) when it cannot: see :func:`check_outputs`.
    """
    path = os.fspath(path)
    if not path:
        raise OutputError(f"{label}: the path is empty; give a file name")
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        raise OutputError(
            f"{label}: {path!r} lies under {_file_on_the_way(path)!r}, which is a file, not a folder; "
            "choose a path in a folder"
        ) from None
    except OSError as exc:
        raise write_error(label, path, exc) from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputError(
            f"{label}: {path!r} is a directory; give a file name in it, e.g. "
            f"{os.path.join(path, 'result' + _suffix(label))!r}"
        )
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputError(
            f"{label}: {path!r} is {_kind(st.st_mode)}, not a regular file; outputs are written to regular "
            "files only: choose a file name" + (" (or '-' for standard output)" if label == "--json" else "")
        )
    target = Path(os.path.realpath(path))
    folder = target.parent
    while not folder.exists() and folder != folder.parent:  # the folders to make, up to one that exists
        folder = folder.parent
    if not folder.is_dir():
        raise OutputError(
            f"{label}: {path!r} lies under {str(folder)!r}, which is a file, not a folder; "
            "choose a path in a folder"
        )
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(
            f"{label}: cannot write in the folder {str(folder)!r} (permission denied); "
            "choose a folder you can write to"
        )
    return target


def _same_file(a: str, b: str) -> bool:
    """Two paths name one file: ``os.path.samefile`` when both exist, else the same real path."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _file_on_the_way(path: str) -> str:
    """The first existing ancestor of ``path`` (for a path under a regular file, that file)."""
    p = Path(os.path.abspath(path)).parent
    while not p.exists() and p != p.parent:
        p = p.parent
    return str(p)


def _kind(mode: int) -> str:
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a special file"


def _suffix(label: str) -> str:
    return ".png" if label.endswith("png") else ".json" if label.endswith("json") else ""


def write_error(label: str, path: str, exc: OSError) -> OutputError:
    """One line for an OSError met while writing ``path``: the cause and the fix."""
    why = exc.strerror or exc.__class__.__name__
    if exc.errno in (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)):
        fix = "free some space or write to another disk"
    elif exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        fix = "choose a folder you can write to"
    elif exc.errno == errno.ENAMETOOLONG:
        fix = "choose a shorter path"
    else:
        fix = "check the path or choose another one"
    return OutputError(f"{label}: cannot write {path!r} ({why}); {fix}")


# -- writing ----------------------------------------------------------------------------------
def write_outputs(
    files: Mapping[str | os.PathLike, bytes],
    *,
    labels: Mapping[str | os.PathLike, str] | None = None,
    final: bool = False,
) -> list[Path | None]:
    """Write every file of ``files`` (path -> content), or none of them.

    Each file is checked again (:func:`check_output_path`; its folder is made
    when missing) and written to a temporary file beside it, flushed to disk;
    a path ``"-"`` is standard output, written once every temporary file is
    complete.  Then, with SIGINT and SIGTERM held back, the temporary files
    are renamed onto their targets -- unless a signal is pending, in which
    case nothing is renamed.  If a rename fails, the targets already replaced
    get their old content back (kept through hard links).  Whatever happens,
    no temporary file is left.

    ``labels`` names the files in error messages (default: the path);
    ``final`` says this is the run's last act: once the files are in place, a
    later signal no longer stops the run (:func:`finish_signals`).

    Returns the files written (``None`` for standard output).  Raises
    :class:`OutputError` (one line) when a file cannot be written, and
    :class:`Interrupted` (or ``KeyboardInterrupt``) when a signal came first.
    """
    labels = labels or {}
    jobs = [(labels.get(key, os.fspath(key)), os.fspath(key), data) for key, data in files.items()]
    temps: list[str] = []  # every temporary file made, removed at the end unless renamed
    moves: list[tuple[str, Path, str]] = []  # (temporary file, target, label)
    made: list[Path] = []  # folders made for the outputs, removed again if the write fails
    written: list[Path | None] = []
    done = False
    try:
        for label, path, data in jobs:
            if path == "-":
                written.append(None)
                continue
            target = check_output_path(label, path)
            try:
                make_folders(target.parent, made)
                moves.append((_write_temp(target, data, temps), target, label))
            except OSError as exc:
                raise write_error(label, path, exc) from None
            written.append(target)
        for label, path, data in jobs:
            if path == "-":
                _write_stdout(label, data)
        with held_signals():
            try:
                signum = _pending_signal()
                if signum is not None:
                    raise Interrupted(signum)
                _replace_all(moves)
                done = True
                if final:
                    finish_signals()
            finally:
                _remove_all(temps)  # inside the hold: before a held signal can end the process
    finally:
        with held_signals():  # a second signal must not cut the clean-up short
            _remove_all(temps)
            if not done:
                remove_empty_folders(made)
    return written


def make_folders(folder: Path, made: list[Path]) -> None:
    """Make ``folder`` and its missing parents; append each one made to ``made``."""
    missing = []
    while not folder.exists():
        missing.append(folder)
        if folder.parent == folder:
            break
        folder = folder.parent
    for f in reversed(missing):
        f.mkdir(exist_ok=True)
        made.append(f)


def remove_empty_folders(made: list[Path]) -> None:
    """Remove the folders of ``made`` that are still empty, deepest first."""
    for f in reversed(made):
        try:
            f.rmdir()
        except OSError:
            pass


def _fresh_name(target: Path, kind: str) -> str:
    """A hidden name beside ``target`` for a temporary file: ``.NAME.RANDOM.KIND``."""
    return str(target.with_name(f".{target.name}.{secrets.token_hex(4)}.{kind}"))


def _write_temp(target: Path, data: bytes, temps: list[str]) -> str:
    """Write ``data`` to a new temporary file beside ``target`` (listed in ``temps`` before it exists)."""
    while True:
        tmp = _fresh_name(target, "tmp")
        temps.append(tmp)
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o600)
            break
        except FileExistsError:
            temps.pop()  # someone else's file: keep it
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view) :]
        os.fsync(fd)
    finally:
        os.close(fd)
    os.chmod(tmp, _mode(target))
    return tmp


def _write_stdout(label: str, data: bytes) -> None:
    try:
        sys.stdout.write(data.decode())
        sys.stdout.flush()
    except (OSError, ValueError) as exc:  # a full device, a closed pipe, a closed stream
        why = getattr(exc, "strerror", None) or exc.__class__.__name__
        raise OutputError(
            f"{label}: cannot write the result to standard output ({why}); "
            "write it to a file with --json FILE"
        ) from None


def _replace_all(moves: list[tuple[str, Path, str]]) -> None:
    """Rename each temporary file onto its target; if one rename fails, undo the others.

    The old content of each target is kept through a hard link until every
    rename is done (where the file system has no hard links, a target already
    replaced cannot be put back).  Raises :class:`OutputError`.
    """
    replaced: list[tuple[Path, str | None, bool]] = []  # (target, hard link to its old content, existed)
    olds: list[str] = []
    try:
        for tmp, target, label in moves:
            existed, old = target.exists(), None
            if existed and len(moves) > 1:
                old = _fresh_name(target, "old")
                olds.append(old)
                try:
                    os.link(target, old)
                except OSError:
                    old = None
            try:
                os.replace(tmp, target)
            except OSError as exc:
                raise write_error(label, str(target), exc) from None
            replaced.append((target, old, existed))
    except OutputError:
        for target, old, existed in reversed(replaced):
            with contextlib.suppress(OSError):
                if old is not None:
                    os.replace(old, target)
                elif not existed:
                    os.unlink(target)
        raise
    finally:
        _remove_all(olds)


def _remove_all(paths: list[str]) -> None:
    for path in paths:
        _remove(path)


def _remove(path: str) -> None:
    with contextlib.suppress(OSError):  # gone already, or not ours to remove after all
        os.unlink(path)


def _mode(path: Path) -> int:
    """The mode of the file being replaced, else what a plain ``open`` would give."""
    try:
        return path.stat().st_mode & 0o777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def encode_png(image) -> bytes:
    """A uint8 gray or BGR image as the bytes of a PNG file."""
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim not in (2, 3):
        raise ValueError(f"needs a uint8 gray or BGR image, got {image.dtype} {image.shape}")
    ok, buf = cv2.imencode(".png", image)
    if not ok:
        raise ValueError(f"cannot encode an image of shape {image.shape} as PNG")
    return buf.tobytes()


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename
    (:func:`write_outputs` of one file); returns ``path``."""
    write_outputs({path: data})
    return Path(path)


def atomic_write_json(path: str | os.PathLike, obj) -> Path:
    return atomic_write_bytes(path, (json.dumps(obj, indent=2) + "\n").encode())


def atomic_write_png(path: str | os.PathLike, image) -> Path:
    """Encode a uint8 gray/BGR image as PNG and write it atomically."""
    return atomic_write_bytes(path, encode_png(image))
