"""Typed errors of omplgrasp.

Every error a user can cause is an :class:`OmplgraspError`; its message is one
line that names what is wrong (the config key and the value where there is one)
and how to fix it.  The command line turns these into exit code 2.
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "GripperError",
    "OmplgraspError",
    "OutputError",
    "PlanningError",
    "SceneError",
    "one_line",
]


def one_line(text: str) -> str:
    """``text`` on one line that a terminal shows as it is.

    Its line breaks (any that ``str.splitlines`` knows) are made spaces, and
    every other character that does not print (NUL, a terminal's escape
    codes, bidirectional overrides, ...) is written as its Python escape
    (``\\x1b``).

    Parameters
    ----------
    text : str
        Any text; a value that is not a ``str`` is returned as it is.

    Returns
    -------
    str
    """
    if not isinstance(text, str):
        return text
    text = " ".join(text.splitlines())
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else ascii(c)[1:-1] for c in text)


class OmplgraspError(Exception):
    """Base class of every error caused by bad input.

    Its message is always one line that a terminal shows as it is: a line
    break in it (from a key or a value of the input, or an exception text
    quoted) is made a space, any other character that does not print is escaped.

    Parameters
    ----------
    message : str
        What is wrong and how to fix it (:func:`one_line` of it is kept).
    *args : object
        Further arguments of the exception, kept as they are.
    """

    def __init__(self, message: str = "", *args: object) -> None:
        super().__init__(one_line(message), *args)


class ConfigError(OmplgraspError, ValueError):
    """A config key has a bad value, or the YAML cannot be read.

    Parameters
    ----------
    message : str
        The message; its line breaks are made spaces.
    problems : list of str, optional
        Every problem found, one line each (the message joins them); by
        default the message alone.
    """

    def __init__(self, message: str, problems: list[str] | None = None) -> None:
        super().__init__(message)
        #: every problem found, one line each (the message joins them)
        self.problems = [one_line(line) for line in problems] if problems is not None else [str(self)]


class SceneError(OmplgraspError, ValueError):
    """The scene cannot be built: unreadable image, empty target, ..."""


class GripperError(OmplgraspError, ValueError):
    """The gripper geometry is impossible (negative size, bad opening range)."""


class PlanningError(OmplgraspError, ValueError):
    """The planning problem is malformed.

    For example the start is out of bounds or in collision, or a planner or
    a parameter is unknown.
    """


class OutputError(OmplgraspError, OSError):
    """An output cannot be written where it was asked for.

    The message names the option, the path and the fix; the command line
    turns it into exit code 2.  An ``OSError`` too, as the failures of a plain
    write are.
    """
