"""How a config's problems are worded and gathered: the short value of a message
(:func:`shown_value`), the list of problems (:class:`Problems`) and why a path is not a
readable file (:func:`file_problem`).

Below every other module of the config (and of the planners, which word their
parameters' problems the same way): it imports nothing of the package but its limits.
"""

from __future__ import annotations

import difflib
import errno
import math
import os
import re
import reprlib
import stat
from collections.abc import Iterable

from ..errors import ConfigError
from .limits import MAX_PROBLEMS


class _Short(reprlib.Repr):
    """A bounded repr for messages: long lists, strings and integers are cut
    short (a hostile value is never expanded or printed in full)."""

    def __init__(self):
        super().__init__()
        self.maxlevel, self.maxlist, self.maxtuple, self.maxdict = 3, 6, 6, 6
        self.maxstring, self.maxother = 60, 60

    def repr_int(self, x, level):
        if x.bit_length() > 64:  # str() of a huge int is slow, and refused past 4300 digits
            return f"{'-' if x < 0 else ''}~1e{int(x.bit_length() * math.log10(2))}"
        return str(x)


_SHORT = _Short()


def shown_value(v) -> str:
    """A value as shown in a message: short, on one line (a float alone as ``%g``)."""
    if isinstance(v, float):
        return f"{v:g}"
    return _SHORT.repr(v)


_PLAIN_KEY = re.compile(r"[A-Za-z0-9_.\[\]-]{1,60}", re.ASCII)


def shown_key(name) -> str:
    """A key as shown in a message: as it is when plain (letters, digits, ``_ . - [ ]``,
    at most 60), else quoted as :func:`shown_value` shows a value (no NUL or escape code
    of the input reaches the terminal)."""
    return name if isinstance(name, str) and _PLAIN_KEY.fullmatch(name) else shown_value(name)


class Problems:
    """The problems of a config found so far, one line each, in the order found."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def add(self, line: str) -> None:
        """Add one problem.

        Parameters
        ----------
        line : str
            ``"key: value must be ..."``.
        """
        self.lines.append(line)

    def unknown(self, key: str, name: str, allowed: Iterable[str]) -> None:
        """Add the problem of an unknown key, with a "did you mean" or the allowed keys.

        Parameters
        ----------
        key : str
            The dotted prefix of the key (``"gripper."``, ``""`` at the top level).
        name : str
            The unknown key (quoted unless plain, cut short past 60 characters: :func:`shown_key`).
        allowed : iterable of str
            The keys allowed there.
        """
        allowed = list(allowed)
        near = difflib.get_close_matches(name[:60], allowed, n=1)
        hint = f"; did you mean '{near[0]}'?" if near else f"; allowed: {', '.join(allowed)}"
        self.add(f"{key}{shown_key(name)}: unknown key{hint}")

    def raise_if_any(self) -> None:
        """Raise one :class:`~omplgrasp.errors.ConfigError` of every problem, if there is one.

        The message lists the first :data:`~omplgrasp.settings.limits.MAX_PROBLEMS`
        and counts the rest; the error's ``problems`` holds them all.
        """
        if self.lines:
            shown = self.lines[:MAX_PROBLEMS]
            more = len(self.lines) - len(shown)
            raise ConfigError("; ".join(shown) + (f"; and {more} more problems" if more else ""), self.lines)


def file_problem(path: str | os.PathLike) -> str | None:
    """Why ``path`` is not a regular file that can be read, as the end of a
    sentence ("does not exist (looked for ...)", "is a directory; ..."), or
    None when it is one."""
    path = os.fspath(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        if os.path.islink(path):
            return f"is a broken symbolic link (to {os.readlink(path)!r}); point it at an existing file"
        return f"does not exist (looked for {path}); check the path"
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return f"is a symbolic link loop ({path}); point the link at a file, or give the file's own path"
        if exc.errno == errno.ENOTDIR:
            return f"does not exist (looked for {path}; a part of the path is not a directory)"
        return f"cannot be read ({exc.strerror or exc.__class__.__name__}: {path})"
    if stat.S_ISDIR(st.st_mode):
        return f"is a directory ({path}); give the path of a file in it"
    if not stat.S_ISREG(st.st_mode):
        return f"is not a regular file (a device, pipe or socket: {path}); give the path of a file"
    return None


def read_file(path: str | os.PathLike, max_bytes: int, key: str, *, too_big: str = "") -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them.

    The file is opened without waiting (a FIFO with no writer does not block
    the open), then checked on the open descriptor to be a regular file (a
    path swapped after a check is seen), then read up to ``max_bytes + 1``
    bytes: its size from ``stat`` is not trusted (0 for a device, and a file
    may grow while it is read).

    Parameters
    ----------
    path : str or path-like
    max_bytes : int
        A longer file is refused.
    key : str
        The option or key the path came from, the start of every message.
    too_big : str
        Said after "is more than N bytes" (how to do without a larger file).

    Returns
    -------
    bytes

    Raises
    ------
    ConfigError
        The path is not a regular file (:func:`file_problem`), cannot be read
        or is longer than ``max_bytes``.
    """
    shown = repr(os.fspath(path))
    problem = file_problem(path)
    if problem is not None:
        raise ConfigError(f"{key}: {shown} {problem}")
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ConfigError(f"{key}: cannot read {shown} ({exc.strerror or exc.__class__.__name__})") from None
    more = f"more than {max_bytes} bytes" + (f", {too_big}" if too_big else "")
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ConfigError(f"{key}: {shown} is not a regular file (a device, pipe or socket); give a file")
        if st.st_size > max_bytes:
            raise ConfigError(f"{key}: {shown} is {st.st_size} bytes, {more}")
        try:
            data = f.read(max_bytes + 1)
        except OSError as exc:
            raise ConfigError(
                f"{key}: cannot read {shown} ({exc.strerror or exc.__class__.__name__})"
            ) from None
    if len(data) > max_bytes:  # it grew after fstat
        raise ConfigError(f"{key}: {shown} is {more}")
    return data
