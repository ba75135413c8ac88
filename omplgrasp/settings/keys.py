"""The parts a config is declared with, and the one parser of every section.

A :class:`Section` lists its keys (:class:`Key`: the reader of its value and its
help, its row of docs/CONFIGURATION.md) and the checks of several keys together (:class:`Rule`)
in the order they are checked; :meth:`Section.read` reads a mapping with them,
reporting every problem, and hands the values read to the section's domain
constructor (``build``), which owns what the values mean.

A reader (:class:`Number`, :class:`Length`, :class:`OneOf`, :class:`Flag`, or a
function) takes ``(problems, dotted key, value, context)`` and returns the
value to keep, or None after adding the problem (the key then keeps its default).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .limits import MAX_CELLS
from .messages import Problems, shown_value
from .units import to_cells

#: ``(problems, dotted key, value, context) -> value or None``.
Reader = Callable[[Problems, str, Any, "Context"], Any]


@dataclass
class Context:
    """What reading a value may depend on besides the value."""

    #: the folder relative paths resolve against (the config file's), or None (the working folder)
    base: Path | None = None
    #: the unit of the config's lengths, ``px`` or ``m``
    units: str = "px"
    #: cells per unit of the config's lengths (``1 / scene.resolution_m`` in metres)
    scale: float = 1.0


def is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def finite_number(v, limit: float = MAX_CELLS) -> bool:
    """``v`` is a number (not a bool), finite and at most ``limit`` in magnitude."""
    return is_number(v) and (math.isfinite(v) if isinstance(v, float) else True) and abs(v) <= limit


def frame_name(p: Problems, key: str, v: Any, ctx: Context) -> Any:
    """A TF frame's name (``camera.frame``, ``robot.ee_link``): a non-empty string."""
    if not isinstance(v, str) or not v.strip() or len(v) > 256:
        p.add(f"{key}: {shown_value(v)} must be a frame name (a non-empty string)")
        return None
    return v


def read_number(
    p: Problems, key: str, v, *, positive=False, nonneg=False, integer=False, lo=None, hi=None, unit=""
):
    """``v`` as a float (an int with ``integer``), or None after adding the problem.

    Refused: bools, non-numbers, NaN and infinities, fractions where a whole
    number is wanted, values <= 0 (``positive``), < 0 (``nonneg``), outside
    ``lo .. hi``.  Integers of any size are compared exactly (no OverflowError).
    """
    kind = "whole number" if integer else "number"
    if not is_number(v):
        p.add(f"{key}: {shown_value(v)} must be a {kind}")
        return None
    if isinstance(v, float) and not math.isfinite(v):
        p.add(f"{key}: {shown_value(v)} must be a finite {kind}")
        return None
    if integer and isinstance(v, float) and not v.is_integer():
        p.add(f"{key}: {shown_value(v)} must be a whole number")
        return None
    if positive and v <= 0:
        p.add(f"{key}: {shown_value(v)} must be > 0")
        return None
    if nonneg and v < 0:
        p.add(f"{key}: {shown_value(v)} must be >= 0")
        return None
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        p.add(f"{key}: {shown_value(v)} must be {range_text(positive, nonneg, lo, hi)}{unit}")
        return None
    if isinstance(v, int) and not integer and abs(v) > 1e300:
        p.add(f"{key}: {shown_value(v)} is too large")
        return None
    return int(v) if integer else float(v)


def range_text(positive: bool, nonneg: bool, lo, hi) -> str:
    """``"in 0 .. 10"``, ``"> 0 and at most 10"``, ``"at least 2"``: the allowed range in words."""
    if lo is None and nonneg:
        lo = 0
    if lo is not None and hi is not None:
        return f"in {shown_value(lo)} .. {shown_value(hi)}"
    if hi is not None:
        return f"> 0 and at most {shown_value(hi)}" if positive else f"at most {shown_value(hi)}"
    return f"at least {shown_value(lo)}"


def read_length(p: Problems, key: str, v, scale: float, *, positive=False, nonneg=False):
    """A gripper length in cells (``v * scale``), checked finite and at most
    :data:`MAX_CELLS` cells; None after adding the problem."""
    unit = " cells" if scale == 1.0 else f" m ({MAX_CELLS:g} cells at scene.resolution_m)"
    x = read_number(p, key, v, positive=positive, nonneg=nonneg, hi=MAX_CELLS / scale, unit=unit)
    return None if x is None else to_cells(x, scale)


@dataclass(frozen=True)
class Number:
    """A finite number (a whole one with ``integer``): > 0 with ``positive``, >= 0
    with ``nonneg``, within ``lo .. hi``; ``unit`` follows the range in messages."""

    positive: bool = False
    nonneg: bool = False
    integer: bool = False
    lo: float | None = None
    hi: float | None = None
    unit: str = ""

    def __call__(self, p: Problems, key: str, value: Any, ctx: Context) -> Any:
        return read_number(
            p,
            key,
            value,
            positive=self.positive,
            nonneg=self.nonneg,
            integer=self.integer,
            lo=self.lo,
            hi=self.hi,
            unit=self.unit,
        )


@dataclass(frozen=True)
class Length:
    """A length in the config's unit, kept in cells (at most :data:`MAX_CELLS`)."""

    positive: bool = False
    nonneg: bool = False

    def __call__(self, p: Problems, key: str, value: Any, ctx: Context) -> Any:
        return read_length(p, key, value, ctx.scale, positive=self.positive, nonneg=self.nonneg)


@dataclass(frozen=True)
class OneOf:
    """One of ``values``, kept as given; else ``"<key>: <value> must be <words>"``.
    With ``strings``, only a string is compared (an array is refused, not compared)."""

    values: tuple
    words: str
    strings: bool = False

    def __call__(self, p: Problems, key: str, value: Any, ctx: Context) -> Any:
        if (self.strings and not isinstance(value, str)) or value not in self.values:
            p.add(f"{key}: {shown_value(value)} must be {self.words}")
            return None
        return value


@dataclass(frozen=True)
class Flag:
    """``true`` or ``false``."""

    def __call__(self, p: Problems, key: str, value: Any, ctx: Context) -> Any:
        if not isinstance(value, bool):
            p.add(f"{key}: {shown_value(value)} must be true or false")
            return None
        return value


@dataclass(frozen=True)
class Key:
    """One key of a section: how its value is read, and its row of docs/CONFIGURATION.md's table.

    ``default`` is the default the reference shows (by default the section's own, shown as
    YAML would write it); ``with_previous`` shares the previous key's row;
    ``field`` is the name the value is kept under (the key's own by default);
    ``merge`` keeps a mapping the reader returns key by key; ``none_absent``
    takes ``None`` as the key not given.
    """

    name: str
    read: Reader
    help: str = ""
    default: str | None = None
    field: str = ""
    none_absent: bool = False
    merge: bool = False
    with_previous: bool = False

    @property
    def into(self) -> str:
        """The name the value is kept under."""
        return self.field or self.name


@dataclass(frozen=True)
class Rule:
    """A check of keys together, at its place among the keys:
    ``check(problems, raw section, values read so far, context)`` (it may drop values)."""

    check: Callable[[Problems, Mapping, dict, Context], None]


@dataclass(frozen=True)
class Section:
    """The keys of one mapping (``scene``, ``scene.segmentation``, ``quality.noise``, ...).

    ``build(problems, values, context)`` makes the section's value of the values
    read; ``help`` is the reference's heading row of the section (None: no
    heading).  ``allowed`` are the keys an unknown key is compared with (the keys
    by default); ``given_order`` reads the keys in the order given, unknown
    ones among them (else the unknown ones first, then the keys in the order
    declared); ``not_mapping`` words a value that is not a mapping; with
    ``empty_if_false`` any false value (``0``, ``[]``) is the empty mapping,
    without it only ``None`` is (unless ``none_is_mapping`` is False).
    ``defaults`` are the defaults of the keys' fields, for the reference.
    """

    name: str
    items: tuple
    build: Callable[[Problems, dict, Context], Any]
    help: str | None = None
    allowed: tuple = ()
    given_order: bool = False
    not_mapping: str = "{name}: must be a mapping of keys, got {value}"
    empty_if_false: bool = False
    none_is_mapping: bool = True
    defaults: Mapping = field(default_factory=dict)

    @property
    def keys(self) -> list[Key]:
        """The keys, in the order they are checked."""
        return [k for k in self.items if isinstance(k, Key)]

    def _mapping(self, p: Problems, raw) -> Mapping | None:
        if (raw is None and self.none_is_mapping) or (self.empty_if_false and not raw):
            return {}
        if not isinstance(raw, Mapping):
            p.add(self.not_mapping.format(name=self.name, value=shown_value(raw)))
            return None
        return raw

    def read(self, p: Problems, raw: Any, ctx: Context) -> Any:
        """The section's value (``build`` of the values read), every problem added to ``p``.

        Parameters
        ----------
        p : Problems
            Where the problems go.
        raw : object
            The section as given (a mapping, or None for the defaults).
        ctx : Context
            The config's folder and unit.

        Returns
        -------
        object
            What ``build`` makes of the values read (of none when ``raw`` is not
            a mapping), or None when ``raw`` is not a mapping and
            ``none_is_mapping`` is False.
        """
        mapping = self._mapping(p, raw)
        if mapping is None:
            if not self.none_is_mapping:
                return None
            mapping = {}  # the problem is added: the checks go on with the defaults
        keys = {k.name: k for k in self.keys}
        allowed = list(self.allowed or keys)
        got: dict = {}
        if self.given_order:
            for name, value in mapping.items():
                key = keys.get(name)
                if key is None:
                    p.unknown(f"{self.name}.", str(name), allowed)
                else:
                    self._read_key(p, key, value, got, ctx)
            for rule in (r for r in self.items if isinstance(r, Rule)):
                rule.check(p, mapping, got, ctx)
            return self.build(p, got, ctx)
        for name in mapping:
            if name not in allowed:
                p.unknown(f"{self.name}.", str(name), allowed)
        for item in self.items:
            if isinstance(item, Rule):
                item.check(p, mapping, got, ctx)
            elif item.name in mapping:
                self._read_key(p, item, mapping[item.name], got, ctx)
        return self.build(p, got, ctx)

    def __call__(self, p: Problems, key: str, value: Any, ctx: Context) -> Any:
        """A section is the reader of a key whose value is a mapping of keys of its own."""
        return self.read(p, value, ctx)

    def _read_key(self, p: Problems, key: Key, value, got: dict, ctx: Context) -> None:
        if value is None and key.none_absent:
            return
        v = key.read(p, f"{self.name}.{key.name}", value, ctx)
        if v is None:
            return
        if key.merge:
            got.update(v)
        else:
            got[key.into] = v
