"""Lengths in cells and as the config gives them: :func:`to_cells` converts the
config's unit to cells, the ``shown_*`` functions word cells back in the
config's unit for messages (inside :func:`in_user_units`)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Protocol

from .limits import CELL_DECIMALS
from .types import SceneConfig


def to_cells(v: float, scale: float) -> float:
    """``v`` (in the config's unit) in cells, ``v * scale`` with ``scale`` cells per unit.

    From metres the product is rounded to :data:`CELL_DECIMALS` decimals:
    3.5 mm at 1 mm per cell is then 3.5 cells, not 3.5000000000000004, and
    1.001 m is 1001 cells, not 1000.9999999999999 (which would move a polygon
    edge, a box or a start off the cell centre it lies on).  Values in cells
    (``scale`` 1) are kept as they are.
    """
    return float(v) if scale == 1.0 else round(float(v) * scale, CELL_DECIMALS)


#: Metres per cell while the config being built is in metres (see :func:`shown`).
_METRES_PER_CELL: ContextVar[float | None] = ContextVar("omplgrasp_metres_per_cell", default=None)


class _HasUnits(Protocol):
    """What :func:`in_user_units` reads of a config (a :class:`omplgrasp.config.Config`)."""

    units: str

    @property
    def scene(self) -> SceneConfig: ...


@contextmanager
def in_user_units(cfg: _HasUnits) -> Iterator[None]:
    """Messages inside speak the units of ``cfg`` (:func:`shown`)."""
    token = _METRES_PER_CELL.set(cfg.scene.resolution_m if cfg.units == "m" else None)
    try:
        yield
    finally:
        _METRES_PER_CELL.reset(token)


def shown(*cells: float, unit: bool = True) -> str:
    """Lengths or coordinates (cells) as the config gives them, for messages:
    ``"30, 20"`` (cells), or ``"0.03, 0.02 m"`` inside :func:`in_user_units` of a
    config in metres (without the ``" m"`` when ``unit`` is False)."""
    r = _METRES_PER_CELL.get()
    if r is None:
        return ", ".join(f"{float(c):g}" for c in cells)
    text = ", ".join(f"{float(c) * r:.6g}" for c in cells)
    return f"{text} m" if unit else text


def shown_point(x: float, y: float) -> str:
    """A point (cells) for messages: ``"[30, 20]"`` or, in metres, ``"[0.03, 0.02] m"``."""
    text = f"[{shown(x, y, unit=False)}]"
    return f"{text} m" if _METRES_PER_CELL.get() is not None else text


def shown_q(q) -> str:
    """A configuration ``(x, y, theta, d)`` (cells, radians) for messages:
    ``"[30, 20, 0, 40]"`` or, in metres, ``"[0.03, 0.02, 0, 0.04] (m, rad)"``."""
    x, y, theta, d = (float(v) for v in q)
    text = f"[{shown(x, y, unit=False)}, {theta:g}, {shown(d, unit=False)}]"
    return f"{text} (m, rad)" if _METRES_PER_CELL.get() is not None else text


def shown_length(v: float) -> str:
    """A length (cells) for messages: ``"30 cells"`` or, in metres, ``"0.03 m"``."""
    return shown(v) if _METRES_PER_CELL.get() is not None else f"{float(v):g} cells"


def shown_size(w: float, h: float) -> str:
    """``""`` or, inside :func:`in_user_units` of a config in metres, the grid's
    size in metres (``" (0.1 x 0.08 m)"``), to follow a size in cells."""
    if _METRES_PER_CELL.get() is None:
        return ""
    return f" ({shown(w, unit=False)} x {shown(h)})"
