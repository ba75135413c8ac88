"""YAML config: one frozen dataclass per stage, every problem reported at once.

Sections: ``scene``, ``gripper``, ``fields``, ``start``, ``planner``, ``output``
and the top-level ``units`` (``px`` or ``m``: the unit of every length in the
config -- gripper sizes, the start's x, y and d, focus points, contour boxes,
polygon coordinates; metres are divided by ``scene.resolution_m``).

Every problem is one line naming the dotted key, the bad value and what is
allowed; unknown keys get a "did you mean".  Relative paths resolve against
the config file's folder.

Hostile input is refused before anything is built: a file larger than
:data:`MAX_CONFIG_BYTES` (from its size, before reading), YAML nested deeper
than :data:`MAX_YAML_DEPTH`, aliases that expand to more than
:data:`MAX_ALIAS_NODES` nodes ("billion laughs") or a document of more than
:data:`MAX_YAML_NODES` nodes (:class:`BoundedLoader`, also used for ``--set``
values); every number must be finite and within the range it is used at
(lengths and coordinates at most :data:`MAX_CELLS` cells, ...).
"""

from __future__ import annotations

import difflib
import errno
import math
import os
import re
import reprlib
import stat
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from yaml.composer import Composer
from yaml.constructor import ConstructorError, SafeConstructor
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, ScalarNode
from yaml.resolver import Resolver

from .errors import ConfigError

__all__ = [
    "Config",
    "load_config",
    "parse_config",
    "apply_override",
    "planner_names",
    "pipeline_names",
    "safe_load",
    "BoundedLoader",
]

#: A config file larger than this (bytes) is refused from its size, before it is read.
MAX_CONFIG_BYTES = 10_000_000
#: Collections nested deeper than this are refused while the YAML is composed.
MAX_YAML_DEPTH = 100
#: Aliases may add at most this many nodes in all (the anchored subtrees they repeat).
MAX_ALIAS_NODES = 10_000
#: A document of more nodes than this (aliases expanded) is refused.
MAX_YAML_NODES = 1_000_000
#: Every length and coordinate (after the metres conversion) is at most this many cells.
MAX_CELLS = 1_000_000.0
#: The start's angle is at most this many radians either way.
MAX_ANGLE = 1000.0
#: ``scene.resolution_m`` range (metres per cell): a nanometre to a kilometre.
RESOLUTION_RANGE = (1e-9, 1e3)
#: ``planner.time_limit`` upper bound (seconds; OMPL's clock overflows near 1e10).
MAX_TIME_LIMIT = 1e6
#: ``fields.alpha`` and ``fields.beta`` upper bound (only their ratio matters).
MAX_WEIGHT = 1e6
#: ``planner.seed`` upper bound: OMPL's generator takes 32 bits, the paper's planner 31.
MAX_SEED = 2**31 - 1
#: ``scene.max_pixels`` upper bound: OpenCV's own default limit of an image (2**30 pixels).
MAX_PIXELS_LIMIT = 2**30
#: At most this many problems are listed in one error (the rest are counted).
MAX_PROBLEMS = 20

SEGMENTATION_DEFAULTS = {
    "polarity": "auto",
    "threshold": "otsu",
    "background": "none",
    "kernel": 3,
    "min_area": 20,
    "fill_holes": True,
}


@dataclass(frozen=True)
class SceneConfig:
    image: str | np.ndarray | None = None  # a path, or the image itself (library calls)
    target_mask: str | np.ndarray | None = None
    obstacle_mask: str | np.ndarray | None = None
    polygons: dict | None = None
    target: Any = "center"  # center | largest | {"label": N} | {"point": [x, y]}
    resolution_m: float = 0.001
    focus: Any = "centroid"
    exclude_contour: tuple = ()
    segmentation: dict = field(default_factory=lambda: dict(SEGMENTATION_DEFAULTS))
    max_pixels: int = 64_000_000


@dataclass(frozen=True)
class GripperConfig:
    finger_length: float = 30.0
    finger_thickness: float = 6.0
    palm_thickness: float = 8.0
    min_opening: float = 0.0
    max_opening: float = 60.0
    face_points: int = 5
    finger_polygon: tuple | None = None
    min_overlap: float = 1.0
    friction: float = 0.0


@dataclass(frozen=True)
class FieldsConfig:
    connectivity: int = 4
    alpha: float = 1.0
    beta: float = 1.0


@dataclass(frozen=True)
class PlannerConfig:
    name: str = "potential_bfs"
    time_limit: float = 5.0
    seed: int = 1
    params: dict = field(default_factory=dict)
    #: when the paper's planner stops (:data:`STOPS`)
    stop: str = "converged"
    # classical two-phase pipeline (OMPL planners): grasp enumeration lattice
    orientations: int = 36
    goals: int = 50
    # antipodal two-phase pipeline (antipodal_<planner>): first contacts sampled on the
    # contour (omplgrasp.antipodal.DEFAULT_SAMPLES)
    samples: int = 2000


#: ``planner.stop`` values of the paper's planner: at the ``first`` stable grasp;
#: ``converged``, once its best grasp has not improved for a while (its
#: ``converge`` parameter, :data:`CONVERGE`) or ``max_grasps`` are found; or at
#: the ``time_limit`` (or ``max_grasps``), as an anytime planner.
STOPS = ("converged", "first", "time_limit")
#: The ``converge`` parameter ``planner.stop: converged`` gives the paper's planner.
CONVERGE = 4.0

#: The largest ``planner.samples`` (each first contact is tested against every contour point).
MAX_PAIR_SAMPLES = 1_000_000

#: ``quality.rank`` values: how ``grasps`` are ordered.
RANKS = ("focus", "epsilon", "robust")
#: The largest ``quality.samples`` (perturbed closings per grasp).
MAX_SAMPLES = 10_000
#: The largest friction coefficient (a pad that never slips is mu = inf; 1000 is as good).
MAX_FRICTION = 1000.0


@dataclass(frozen=True)
class QualityConfig:
    """How grasps are measured and ranked (DESIGN, "Grasp physics and quality").

    ``noise_xy`` (cells) and ``noise_theta`` (radians) are the standard
    deviations of the grasp-centre and orientation errors of the perturbed
    closings that measure ``robust``; ``samples`` of them per grasp.
    """

    rank: str = "focus"
    noise_xy: float = 1.0
    noise_theta: float = 0.035
    samples: int = 32


@dataclass(frozen=True)
class TranslationConfig:
    """A straight motion along the approach axis (moveit_msgs/GripperTranslation):
    the pre-grasp approach or the post-grasp retreat, in metres of the robot's frame."""

    desired_distance: float = 0.02
    min_distance: float = 0.01


@dataclass(frozen=True)
class CameraConfig:
    """The frame poses are given in (DESIGN, "Robot frame"); ``transform`` None is
    ``[[r, 0, 0], [0, r, 0]]`` with ``r = scene.resolution_m`` (frame ``image``)."""

    frame: str = "image"
    transform: tuple | None = None
    z: float = 0.0


@dataclass(frozen=True)
class OutputConfig:
    json: str | None = None
    png: str | None = None
    tree: bool = False


@dataclass(frozen=True)
class Config:
    """A checked config.  Lengths are already in cells."""

    scene: SceneConfig
    gripper: GripperConfig
    fields: FieldsConfig
    start: tuple[float, float, float, float] | None
    planner: PlannerConfig
    output: OutputConfig
    units: str = "px"
    path: str | None = None  # the config file, if any
    quality: QualityConfig = field(default_factory=QualityConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    approach: TranslationConfig = field(default_factory=TranslationConfig)
    retreat: TranslationConfig = field(default_factory=TranslationConfig)

    def with_planner(self, name: str, **changes: Any) -> Config:
        """This config with the planner ``name`` and the :class:`PlannerConfig`
        fields in ``changes`` (``params={...}``, ``time_limit=...``) replaced."""
        return replace(self, planner=replace(self.planner, name=name, **changes))

    @classmethod
    def from_dict(cls, raw: Mapping, **keywords: Any) -> Config:
        """The checked config of a mapping of sections, as a YAML file holds them
        (relative paths from the working folder), with the entries of
        ``keywords`` (:func:`config_mapping`) over it.  ``scene.image``,
        ``scene.target_mask`` and ``scene.obstacle_mask`` may be arrays: a camera
        frame needs no file."""
        return parse_config(config_mapping(raw, **keywords))


#: Decimals of a cell kept of a length or a coordinate converted from metres
#: (:func:`to_cells`).
CELL_DECIMALS = 9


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


@contextmanager
def in_user_units(cfg: Config) -> Iterator[None]:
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


SECTIONS = {
    "scene": SceneConfig,
    "gripper": GripperConfig,
    "fields": FieldsConfig,
    "planner": PlannerConfig,
    "output": OutputConfig,
}
TOP_KEYS = [*SECTIONS, "quality", "camera", "approach", "retreat", "start", "units"]


#: :func:`config_mapping` keywords that are entries of the ``scene`` section.
SCENE_KEYWORDS = (
    "image",
    "polygons",
    "resolution_m",
    "focus",
    "exclude_contour",
    "segmentation",
    "max_pixels",
)


def config_mapping(raw: Mapping | None = None, **keywords) -> dict:
    """A config mapping: ``raw`` with the entries ``keywords`` give over it.

    A keyword is a top-level section (``gripper={...}``, ``start=[...]``,
    ``planner="rrtconnect"`` for ``{name: ...}``, ...; a mapping is merged
    into the section, key by key) or an entry of ``scene``: ``image``,
    ``polygons``, ``resolution_m``, ``focus``, ... (:data:`SCENE_KEYWORDS`);
    ``target`` is ``scene.target_mask`` when it is an array and the target
    selection (``"center"``, ``{"point": [x, y]}``, ...) otherwise;
    ``obstacles`` is ``scene.obstacle_mask``.
    """
    out = {k: dict(v) if isinstance(v, Mapping) else v for k, v in (raw or {}).items()}
    scene = dict(out.get("scene") or {})
    for key, value in keywords.items():
        if key == "target":
            scene["target_mask" if isinstance(value, np.ndarray) else "target"] = value
        elif key == "obstacles":
            scene["obstacle_mask"] = value
        elif key in SCENE_KEYWORDS:
            scene[key] = value
        elif key in TOP_KEYS:
            if key == "planner" and isinstance(value, str):
                value = {"name": value}
            if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
                value = {**out[key], **value}
            out[key] = dict(value) if isinstance(value, Mapping) else value
        else:
            allowed = ["target", "obstacles", *SCENE_KEYWORDS, *TOP_KEYS]
            near = difflib.get_close_matches(key, allowed, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else f"; give one of {', '.join(allowed)}"
            raise ConfigError(f"{key}: unknown keyword{hint}")
    if scene:
        out["scene"] = scene
    return out


def planner_names() -> list[str]:
    """The planners of the registry (``potential_bfs`` and OMPL's); ``planner.name``
    also takes ``antipodal_<name>`` for each OMPL planner (:func:`pipeline_names`)."""
    from .planners import PLANNERS

    return sorted(PLANNERS)


def pipeline_names() -> list[str]:
    """Every value of ``planner.name``."""
    from .planners import pipeline_names as names

    return names()


class _Problems:
    def __init__(self):
        self.lines: list[str] = []

    def add(self, line: str):
        self.lines.append(line)

    def unknown(self, key: str, name: str, allowed):
        name = name if len(name) <= 60 else name[:57] + "..."
        near = difflib.get_close_matches(name, list(allowed), n=1)
        hint = f"; did you mean '{near[0]}'?" if near else f"; allowed: {', '.join(allowed)}"
        self.add(f"{key}{name}: unknown key{hint}")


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


def _fmt(v) -> str:
    """A value as shown in a message: short, on one line (a float alone as ``%g``)."""
    if isinstance(v, float):
        return f"{v:g}"
    return _SHORT.repr(v)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _finite(v, limit: float = MAX_CELLS) -> bool:
    """``v`` is a number (not a bool), finite and at most ``limit`` in magnitude."""
    return _is_number(v) and (math.isfinite(v) if isinstance(v, float) else True) and abs(v) <= limit


def _number(
    p: _Problems, key: str, v, *, positive=False, nonneg=False, integer=False, lo=None, hi=None, unit=""
):
    """``v`` as a float (an int with ``integer``), or None after adding the problem.

    Refused: bools, non-numbers, NaN and infinities, fractions where a whole
    number is wanted, values <= 0 (``positive``), < 0 (``nonneg``), outside
    ``lo .. hi``.  Integers of any size are compared exactly (no OverflowError).
    """
    kind = "whole number" if integer else "number"
    if not _is_number(v):
        p.add(f"{key}: {_fmt(v)} must be a {kind}")
        return None
    if isinstance(v, float) and not math.isfinite(v):
        p.add(f"{key}: {_fmt(v)} must be a finite {kind}")
        return None
    if integer and isinstance(v, float) and not v.is_integer():
        p.add(f"{key}: {_fmt(v)} must be a whole number")
        return None
    if positive and v <= 0:
        p.add(f"{key}: {_fmt(v)} must be > 0")
        return None
    if nonneg and v < 0:
        p.add(f"{key}: {_fmt(v)} must be >= 0")
        return None
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        p.add(f"{key}: {_fmt(v)} must be {_range_text(positive, nonneg, lo, hi)}{unit}")
        return None
    if isinstance(v, int) and not integer and abs(v) > 1e300:
        p.add(f"{key}: {_fmt(v)} is too large")
        return None
    return int(v) if integer else float(v)


def _range_text(positive: bool, nonneg: bool, lo, hi) -> str:
    """``"in 0 .. 10"``, ``"> 0 and at most 10"``, ``"at least 2"``: the allowed range in words."""
    if lo is None and nonneg:
        lo = 0
    if lo is not None and hi is not None:
        return f"in {_fmt(lo)} .. {_fmt(hi)}"
    if hi is not None:
        return f"> 0 and at most {_fmt(hi)}" if positive else f"at most {_fmt(hi)}"
    return f"at least {_fmt(lo)}"


def _length(p: _Problems, key: str, v, scale: float, *, positive=False, nonneg=False):
    """A gripper length in cells (``v * scale``), checked finite and at most
    :data:`MAX_CELLS` cells; None after adding the problem."""
    unit = " cells" if scale == 1.0 else f" m ({MAX_CELLS:g} cells at scene.resolution_m)"
    x = _number(p, key, v, positive=positive, nonneg=nonneg, hi=MAX_CELLS / scale, unit=unit)
    return None if x is None else to_cells(x, scale)


def _resolve(base: Path | None, v: str) -> str:
    path = Path(os.path.expanduser(v))
    if not path.is_absolute() and base is not None:
        path = base / path
    return str(path)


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


def _points(p: _Problems, key: str, v, scale: float):
    """A list of ``[x, y]`` points in cells; every coordinate finite and at
    most :data:`MAX_CELLS` cells; None after adding the problem."""
    if not isinstance(v, (list, tuple)) or not all(isinstance(q, (list, tuple)) and len(q) == 2 for q in v):
        p.add(f"{key}: {_fmt(v)} must be a list of [x, y] points")
        return None
    for i, pt in enumerate(v):
        if not all(_finite(a, MAX_CELLS / scale) for a in pt):
            p.add(
                f"{key}[{i}]: {_fmt(pt)} must be two finite numbers of at most {MAX_CELLS / scale:g} "
                f"{'cells' if scale == 1.0 else 'm'}"
            )
            return None
    return tuple((to_cells(a, scale), to_cells(b, scale)) for a, b in v)


def _section(p: _Problems, raw, name: str, cls) -> dict:
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        p.add(f"{name}: must be a mapping of keys, got {_fmt(raw)}")
        return {}
    allowed = [f.name for f in fields(cls)]
    out = {}
    for k, v in raw.items():
        if k not in allowed:
            p.unknown(f"{name}.", str(k), allowed)
        else:
            out[k] = v
    return out


def parse_config(raw: Any, *, path: str | os.PathLike | None = None) -> Config:
    """Check a config mapping (as loaded from YAML) and build a :class:`Config`."""
    p = _Problems()
    base = Path(path).resolve().parent if path is not None else None
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise ConfigError(f"config: the top level must be a mapping of sections, got {type(raw).__name__}")
    for k in raw:
        if k not in TOP_KEYS:
            p.unknown("", str(k), TOP_KEYS)
    units = raw.get("units", "px")
    if units not in ("px", "m"):
        p.add(f"units: {_fmt(units)} must be 'px' or 'm'")
        units = "px"

    # -- scene ---------------------------------------------------------------
    s = _section(p, raw.get("scene"), "scene", SceneConfig)
    res = s.get("resolution_m", SceneConfig.resolution_m)
    lo, hi = RESOLUTION_RANGE
    res = _number(p, "scene.resolution_m", res, positive=True, lo=lo, hi=hi, unit=" metres per cell")
    res = res or SceneConfig.resolution_m
    scale = 1.0 / res if units == "m" else 1.0
    scene_kw: dict = {"resolution_m": res}
    sources = [k for k in ("image", "target_mask", "polygons") if s.get(k) is not None]
    if not sources:
        p.add("scene: needs one of scene.image, scene.target_mask or scene.polygons")
    elif len(sources) > 1:
        p.add(
            "scene: give only one of scene.image, scene.target_mask, scene.polygons "
            f"(got {', '.join(sources)})"
        )
    for k in ("image", "target_mask", "obstacle_mask"):
        if s.get(k) is not None:
            if isinstance(s[k], np.ndarray):
                problem = _array_problem(s[k])
                if problem is not None:
                    p.add(f"scene.{k}: {problem}")
                else:
                    scene_kw[k] = s[k][:, :, 0] if s[k].ndim == 3 and s[k].shape[2] == 1 else s[k]
                continue
            if not isinstance(s[k], str):
                p.add(f"scene.{k}: {_fmt(s[k])} must be a file path or an image array")
                continue
            resolved = _resolve(base, s[k])
            problem = file_problem(resolved)
            if problem is not None:
                p.add(f"scene.{k}: {s[k]!r} {problem}")
            scene_kw[k] = resolved
    if s.get("obstacle_mask") is not None and s.get("target_mask") is None:
        p.add("scene.obstacle_mask: needs scene.target_mask beside it")
    if s.get("polygons") is not None:
        poly = s["polygons"]
        if not isinstance(poly, Mapping):
            p.add("scene.polygons: must be a mapping with target, obstacles and shape")
        else:
            for k in poly:
                if k not in ("target", "obstacles", "shape"):
                    p.unknown("scene.polygons.", str(k), ["target", "obstacles", "shape"])
            shape = poly.get("shape")
            if (
                not isinstance(shape, (list, tuple))
                or len(shape) != 2
                or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in shape)
            ):
                p.add(
                    f"scene.polygons.shape: {_fmt(shape)} must be [H, W], two positive whole numbers of cells"
                )
            if poly.get("target") is None:
                p.add("scene.polygons.target: missing; give [[x, y], ...] or WKT")
            obstacles = poly.get("obstacles", [])
            if not isinstance(obstacles, (list, tuple)):
                p.add("scene.polygons.obstacles: must be a list of polygons")
                obstacles = []
            scene_kw["polygons"] = {
                "target": poly.get("target"),
                "obstacles": list(obstacles),
                "shape": shape,
                "scale": scale,
            }
    target = s.get("target", {"select": "center"})
    scene_kw["target"] = _target_selection(p, target, scale)
    focus = s.get("focus", "centroid")
    if focus != "centroid":
        pts = _points(p, "scene.focus", focus, scale) if isinstance(focus, (list, tuple)) else None
        if pts is None and not isinstance(focus, (list, tuple)):
            p.add(f"scene.focus: {_fmt(focus)} must be 'centroid' or a list of [x, y] points")
        elif pts is not None and not pts:
            p.add("scene.focus: the list of points is empty")
        focus = pts or "centroid"
    scene_kw["focus"] = focus
    boxes = s.get("exclude_contour", [])
    ok_boxes = []
    if not isinstance(boxes, (list, tuple)):
        p.add(f"scene.exclude_contour: {_fmt(boxes)} must be a list of boxes [x0, y0, x1, y1]")
    else:
        for i, b in enumerate(boxes):
            if not isinstance(b, (list, tuple)) or len(b) != 4 or not all(_is_number(v) for v in b):
                p.add(f"scene.exclude_contour[{i}]: {_fmt(b)} must be a box [x0, y0, x1, y1]")
            elif not all(_finite(v, MAX_CELLS / scale) for v in b):
                p.add(
                    f"scene.exclude_contour[{i}]: {_fmt(b)} must be finite, at most "
                    f"{MAX_CELLS / scale:g} {'cells' if scale == 1.0 else 'm'}"
                )
            else:
                ok_boxes.append(tuple(to_cells(v, scale) for v in b))
    scene_kw["exclude_contour"] = tuple(ok_boxes)
    seg = dict(SEGMENTATION_DEFAULTS)
    rseg = s.get("segmentation", {}) or {}
    if not isinstance(rseg, Mapping):
        p.add("scene.segmentation: must be a mapping")
        rseg = {}
    for k, v in rseg.items():
        if k not in SEGMENTATION_DEFAULTS:
            p.unknown("scene.segmentation.", str(k), list(SEGMENTATION_DEFAULTS))
        elif k == "polarity" and v not in ("auto", "dark", "bright"):
            p.add(f"scene.segmentation.polarity: {_fmt(v)} must be auto, dark or bright")
        elif k == "background" and v not in ("none", "flatten"):
            p.add(f"scene.segmentation.background: {_fmt(v)} must be none or flatten")
        elif k == "threshold" and v != "otsu":
            if _number(p, "scene.segmentation.threshold", v, lo=0, hi=255, unit=" or 'otsu'") is not None:
                seg[k] = float(v)
        elif k in ("kernel", "min_area"):
            top = 1000 if k == "kernel" else 2**31 - 1  # a kernel wider than 1000 cells, an area past int32
            if _number(p, f"scene.segmentation.{k}", v, nonneg=True, integer=True, hi=top) is not None:
                seg[k] = int(v)
            continue
        elif k == "fill_holes" and not isinstance(v, bool):
            p.add(f"scene.segmentation.fill_holes: {_fmt(v)} must be true or false")
        else:
            seg[k] = v
    scene_kw["segmentation"] = seg
    if "max_pixels" in s:
        mp = _number(p, "scene.max_pixels", s["max_pixels"], positive=True, integer=True, hi=MAX_PIXELS_LIMIT)
        if mp is not None:
            scene_kw["max_pixels"] = mp
    scene = SceneConfig(**scene_kw)
    for k in ("image", "target_mask", "obstacle_mask"):
        a = getattr(scene, k)
        if isinstance(a, np.ndarray) and a.shape[0] * a.shape[1] > scene.max_pixels:
            p.add(
                f"scene.{k}: the array is {a.shape[1]}x{a.shape[0]} pixels, more than scene.max_pixels "
                f"({scene.max_pixels}); downscale it or raise the limit"
            )
    shape = (scene.polygons or {}).get("shape")
    if isinstance(shape, (list, tuple)) and len(shape) == 2 and all(isinstance(v, int) for v in shape):
        if shape[0] * shape[1] > scene.max_pixels:
            p.add(
                f"scene.polygons.shape: {shape[0]}x{shape[1]} cells is more than scene.max_pixels "
                f"({scene.max_pixels}); use a coarser grid or raise the limit"
            )

    # -- gripper ------------------------------------------------------------------
    g = _section(p, raw.get("gripper"), "gripper", GripperConfig)
    gk: dict = {}
    for k in ("finger_length", "finger_thickness", "palm_thickness"):
        if k in g:
            palm = k == "palm_thickness"  # 0: no palm in the plane (a top-down pick)
            v = _length(p, f"gripper.{k}", g[k], scale, positive=not palm, nonneg=palm)
            if v is not None:
                gk[k] = v
    if "min_opening" in g:
        v = _length(p, "gripper.min_opening", g["min_opening"], scale, nonneg=True)
        if v is not None:
            gk["min_opening"] = v
    if "max_opening" in g:
        v = _length(p, "gripper.max_opening", g["max_opening"], scale)
        if v is not None:
            lo = gk.get("min_opening", GripperConfig.min_opening)
            if v <= lo:
                shown = g.get("min_opening", GripperConfig.min_opening)
                p.add(
                    f"gripper.max_opening: {_fmt(g['max_opening'])} must be > "
                    f"gripper.min_opening ({_fmt(shown)})"
                )
            else:
                gk["max_opening"] = v
    if "face_points" in g:
        v = _number(p, "gripper.face_points", g["face_points"], integer=True, lo=2, hi=1000)
        if v is not None:
            gk["face_points"] = v
    if "min_overlap" in g:
        v = _length(p, "gripper.min_overlap", g["min_overlap"], scale, nonneg=True)
        if v is not None:
            gk["min_overlap"] = v
    if "friction" in g:
        v = _number(p, "gripper.friction", g["friction"], nonneg=True, hi=MAX_FRICTION)
        if v is not None:
            gk["friction"] = v
    if g.get("finger_polygon") is not None:
        gk["finger_polygon"] = _points(p, "gripper.finger_polygon", g["finger_polygon"], scale)
    gripper = GripperConfig(**gk)

    # -- fields ------------------------------------------------------------------------
    f = _section(p, raw.get("fields"), "fields", FieldsConfig)
    conn = f.get("connectivity", 4)
    if conn not in (4, 8) or isinstance(conn, bool):
        p.add(f"fields.connectivity: {_fmt(conn)} must be 4 or 8")
        conn = 4
    alpha = _number(p, "fields.alpha", f.get("alpha", 1.0), nonneg=True, hi=MAX_WEIGHT)
    beta = _number(p, "fields.beta", f.get("beta", 1.0), nonneg=True, hi=MAX_WEIGHT)
    if alpha == 0 and beta == 0:
        p.add("fields: alpha and beta are both 0; at least one field must weigh")
    fields_cfg = FieldsConfig(conn, alpha if alpha is not None else 1.0, beta if beta is not None else 1.0)

    # -- start ---------------------------------------------------------------------------
    start = raw.get("start")
    if start == "auto" or (isinstance(start, Mapping) and set(start) == {"near"}):
        start = _auto_start(p, start, scale)
    elif start is not None:
        limits = (MAX_CELLS / scale, MAX_CELLS / scale, MAX_ANGLE, MAX_CELLS / scale)
        if (
            not isinstance(start, (list, tuple))
            or len(start) != 4
            or not all(_is_number(v) and (not isinstance(v, float) or math.isfinite(v)) for v in start)
        ):
            p.add(
                f"start: {_fmt(start)} must be [x, y, theta, d] (cells or metres, radians), auto, "
                "or {near: [x, y, theta]}"
            )
            start = None
        elif not all(abs(v) <= limit for v, limit in zip(start, limits)):
            unit = "cells" if scale == 1.0 else "m"
            p.add(
                f"start: {_fmt(start)} must have x, y, d at most {limits[0]:g} {unit} and theta "
                f"within -{MAX_ANGLE:g} .. {MAX_ANGLE:g} radians"
            )
            start = None
        else:
            x, y, th, d = (float(v) for v in start)
            start = (to_cells(x, scale), to_cells(y, scale), th, to_cells(d, scale))
            if not gripper.min_opening - 1e-9 <= start[3] <= gripper.max_opening + 1e-9:
                p.add(
                    f"start: d = {_fmt(start[3] / scale)} must lie in gripper.min_opening.."
                    f"gripper.max_opening ({gripper.min_opening / scale:g}..{gripper.max_opening / scale:g})"
                )

    # -- planner -------------------------------------------------------------------------------
    pl = _section(p, raw.get("planner"), "planner", PlannerConfig)
    pk: dict = {}
    name = pl.get("name", "potential_bfs")
    names = pipeline_names()
    name_ok = isinstance(name, str) and name.lower() in names
    if not name_ok:
        near = difflib.get_close_matches(str(name).lower(), names, n=1)
        hint = f"did you mean '{near[0]}'? " if near else ""
        shown = ", ".join(planner_names())
        p.add(
            f"planner.name: {_fmt(name)} is not a planner; {hint}valid: {shown}, "
            "and antipodal_<name> for each of them but potential_bfs"
        )
        name = "potential_bfs"
    pk["name"] = name.lower()
    tl = pl.get("time_limit", 5.0)
    tl = _number(p, "planner.time_limit", tl, positive=True, hi=MAX_TIME_LIMIT, unit=" seconds")
    pk["time_limit"] = tl if tl is not None else 5.0
    seed = _number(p, "planner.seed", pl.get("seed", 1), nonneg=True, integer=True, hi=MAX_SEED)
    pk["seed"] = seed if seed is not None else 1
    params = pl.get("params", {}) or {}
    if not isinstance(params, Mapping):
        p.add(f"planner.params: {_fmt(params)} must be a mapping of parameter: value")
        params = {}
    elif name_ok:  # parameters are checked against the planner they are for
        from .planners import check_params

        for line in check_params(pk["name"], dict(params)):
            p.add(line)
    pk["params"] = dict(params)
    for k in ("orientations", "goals"):
        if k in pl:
            v = _number(p, f"planner.{k}", pl[k], positive=True, integer=True, hi=3600)
            if v is not None:
                pk[k] = v
    if "samples" in pl:
        v = _number(p, "planner.samples", pl["samples"], positive=True, integer=True, hi=MAX_PAIR_SAMPLES)
        if v is not None:
            pk["samples"] = v
    stop = pl.get("stop", PlannerConfig.stop)
    if stop not in STOPS:
        near = difflib.get_close_matches(str(stop), STOPS, n=1)
        hint = f"did you mean '{near[0]}'? " if near else ""
        p.add(f"planner.stop: {_fmt(stop)} is not a stop rule; {hint}give one of {', '.join(STOPS)}")
    else:
        pk["stop"] = stop
    planner = PlannerConfig(**pk)

    # -- output ------------------------------------------------------------------------------------
    o = _section(p, raw.get("output"), "output", OutputConfig)
    ok: dict = {}
    for k in ("json", "png"):
        if o.get(k) is not None:
            if not isinstance(o[k], str):
                p.add(f"output.{k}: {_fmt(o[k])} must be a file path")
            else:
                ok[k] = _resolve(base, o[k])
    if "tree" in o:
        if not isinstance(o["tree"], bool):
            p.add(f"output.tree: {_fmt(o['tree'])} must be true or false")
        else:
            ok["tree"] = o["tree"]
    output = OutputConfig(**ok)

    quality = _quality(p, raw.get("quality"), scale)
    camera = _camera(p, raw.get("camera"))
    approach = _translation(p, raw.get("approach"), "approach")
    retreat = _translation(p, raw.get("retreat"), "retreat")

    if p.lines:
        shown = p.lines[:MAX_PROBLEMS]
        more = len(p.lines) - len(shown)
        raise ConfigError("; ".join(shown) + (f"; and {more} more problems" if more else ""), p.lines)
    return Config(
        scene,
        gripper,
        fields_cfg,
        start,
        planner,
        output,
        units,
        str(path) if path is not None else None,
        quality,
        camera,
        approach,
        retreat,
    )


def _array_problem(a: np.ndarray) -> str | None:
    """Why ``a`` is not an image or bitmap a scene can come from (the end of a
    sentence), or None: ``(H, W)`` or ``(H, W, 1 | 3 | 4)`` (gray, BGR, BGRA as
    OpenCV reads files) of booleans or numbers, finite."""
    shape = " x ".join(str(n) for n in a.shape)
    if not (a.ndim == 2 or (a.ndim == 3 and a.shape[2] in (1, 3, 4))):
        return f"an array of shape ({shape}) must be (H, W) or (H, W, 1 | 3 | 4)"
    if a.shape[0] == 0 or a.shape[1] == 0:
        return f"the array of shape {shape} is empty"
    if not (a.dtype == bool or np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
        return f"an array of {a.dtype} must hold booleans or numbers"
    if np.issubdtype(a.dtype, np.floating) and not np.isfinite(a).all():
        return "the array holds NaN or infinite values"
    return None


def _mapping(p: _Problems, raw, name: str) -> Mapping:
    """A section's mapping: empty (the defaults) when it is absent or, after adding
    the problem, when it is not a mapping."""
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        p.add(f"{name}: must be a mapping of keys, got {_fmt(raw)}")
        return {}
    return raw


def _auto_start(p: _Problems, start, scale: float):
    """``start: auto`` (a free start nearest the image border) or ``{near: [x, y, theta]}``
    (the free start nearest that home pose): ``("auto", None)`` or ``("auto", (x, y, theta))``,
    resolved when the scene is built (:func:`omplgrasp.problem.find_start`)."""
    if start == "auto":
        return ("auto", None)
    home = start["near"]
    if (
        not isinstance(home, (list, tuple))
        or len(home) != 3
        or not all(_finite(v, MAX_CELLS / scale) for v in home)
        or abs(home[2]) > MAX_ANGLE
    ):
        p.add(f"start.near: {_fmt(home)} must be [x, y, theta], finite (cells or metres, radians)")
        return None
    return ("auto", (to_cells(home[0], scale), to_cells(home[1], scale), float(home[2])))


def _translation(p: _Problems, raw, name: str) -> TranslationConfig:
    """An ``approach`` or ``retreat`` section: ``{desired_distance, min_distance}`` (metres)."""
    out: dict = {}
    for k, v in _mapping(p, raw, name).items():
        if k in ("desired_distance", "min_distance"):
            x = _number(p, f"{name}.{k}", v, nonneg=True, hi=1000.0, unit=" m")
            if x is not None:
                out[k] = x
        else:
            p.unknown(f"{name}.", str(k), ["desired_distance", "min_distance"])
    got = TranslationConfig(**out)
    if got.min_distance > got.desired_distance:
        p.add(
            f"{name}.min_distance: {_fmt(got.min_distance)} m must be at most {name}.desired_distance "
            f"({_fmt(got.desired_distance)} m)"
        )
        return TranslationConfig()
    return got


def _camera(p: _Problems, raw) -> CameraConfig:
    """The ``camera`` section: ``{frame, transform: [[a, b, tx], [c, e, ty]] or 3 x 3, z}``."""
    out: dict = {}
    for k, v in _mapping(p, raw, "camera").items():
        if k == "frame":
            if not isinstance(v, str) or not v.strip() or len(v) > 256:
                p.add(f"camera.frame: {_fmt(v)} must be a frame name (a non-empty string)")
            else:
                out["frame"] = v
        elif k == "transform":
            rows = v if isinstance(v, (list, tuple)) else None
            ok = (
                rows is not None
                and len(rows) in (2, 3)
                and all(isinstance(r, (list, tuple)) and len(r) == 3 for r in rows)
                and all(_is_number(x) and _finite(x, 1e12) for r in rows for x in r)
            )
            if not ok:
                p.add(
                    f"camera.transform: {_fmt(v)} must be [[a, b, tx], [c, e, ty]] (pixel x, y to "
                    "metres) or a 3 x 3 homography of the table plane, finite numbers"
                )
                continue
            (a, b, c), (d, e, f), (g, h, i) = [*rows, *([[0, 0, 1]] if len(rows) == 2 else [])]
            if not abs(a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)) > 0:
                what = "a e - b c = 0" if len(rows) == 2 else "its determinant is 0"
                p.add(f"camera.transform: {_fmt(v)} maps the image to a line ({what})")
                continue
            out["transform"] = tuple(tuple(float(x) for x in r) for r in rows)
        elif k == "z":
            z = _number(p, "camera.z", v, lo=-1e6, hi=1e6, unit=" m")
            if z is not None:
                out["z"] = z
        else:
            p.unknown("camera.", str(k), ["frame", "transform", "z"])
    return CameraConfig(**out)


def _quality(p: _Problems, raw, scale: float) -> QualityConfig:
    """The ``quality`` section: ``{rank, noise: {xy, theta}, samples}``."""
    out: dict = {}
    for k, v in _mapping(p, raw, "quality").items():
        if k == "rank":
            if not isinstance(v, str) or v not in RANKS:
                p.add(f"quality.rank: {_fmt(v)} must be one of {', '.join(RANKS)}")
            else:
                out["rank"] = v
        elif k == "samples":
            n = _number(p, "quality.samples", v, integer=True, lo=0, hi=MAX_SAMPLES)
            if n is not None:
                out["samples"] = n
        elif k == "noise":
            if not isinstance(v, Mapping):
                p.add(f"quality.noise: {_fmt(v)} must be a mapping {{xy: ..., theta: ...}}")
                continue
            for nk, nv in v.items():
                if nk == "xy":
                    x = _length(p, "quality.noise.xy", nv, scale, nonneg=True)
                    if x is not None:
                        out["noise_xy"] = x
                elif nk == "theta":
                    x = _number(p, "quality.noise.theta", nv, nonneg=True, hi=math.pi, unit=" radians")
                    if x is not None:
                        out["noise_theta"] = x
                else:
                    p.unknown("quality.noise.", str(nk), ["xy", "theta"])
        else:
            p.unknown("quality.", str(k), ["rank", "noise", "samples"])
    return QualityConfig(**out)


def _target_selection(p: _Problems, target, scale: float = 1.0):
    """``scene.target``; a point is given in the config's units (``scale`` cells per unit)."""
    if isinstance(target, str):
        target = {"select": target}
    if not isinstance(target, Mapping) or len(target) != 1:
        p.add(
            f"scene.target: {_fmt(target)} must be {{select: center|largest}}, {{label: N}} "
            "or {point: [x, y]}"
        )
        return "center"
    ((k, v),) = target.items()
    if k == "select":
        if v not in ("center", "largest"):
            p.add(f"scene.target.select: {_fmt(v)} must be center or largest")
            return "center"
        return v
    if k == "label":
        if not isinstance(v, int) or isinstance(v, bool) or not 1 <= v <= 2**31 - 1:
            p.add(f"scene.target.label: {_fmt(v)} must be a component number >= 1")
            return "center"
        return {"label": v}
    if k == "point":
        unit = "pixels" if scale == 1.0 else "metres"
        if not isinstance(v, (list, tuple)) or len(v) != 2 or not all(_is_number(a) for a in v):
            p.add(f"scene.target.point: {_fmt(v)} must be [x, y] ({unit})")
            return "center"
        if not all(_finite(a, MAX_CELLS / scale) for a in v):
            most = MAX_CELLS / scale
            p.add(f"scene.target.point: {_fmt(v)} must be two finite numbers of at most {most:g} {unit}")
            return "center"
        return {"point": [to_cells(a, scale) for a in v]}
    p.unknown("scene.target.", str(k), ["select", "label", "point"])
    return "center"


def apply_override(raw: dict, assignment: str) -> None:
    """Apply ``KEY=VALUE`` (dotted key, YAML value) to a raw config mapping in place."""
    if "=" not in assignment:
        raise ConfigError(f"--set {assignment!r}: must be KEY=VALUE, e.g. planner.name=rrtstar")
    key, _, text = assignment.partition("=")
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ConfigError(f"--set {assignment!r}: the key must be a dotted path like planner.time_limit")
    if len(text) > MAX_CONFIG_BYTES:
        raise ConfigError(f"--set {key}: the value is {len(text)} characters, more than {MAX_CONFIG_BYTES}")
    try:
        value = safe_load(text) if text.strip() else None
    except YamlRefused as exc:
        raise ConfigError(f"--set {key}: {_fmt(text)} is refused: {exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"--set {key}: {_fmt(text)} is not a YAML value ({_yaml_problem(exc)})") from None
    set_key(raw, key, value)


def set_key(raw: dict, key: str, value) -> None:
    """Set a dotted ``key`` of a raw config mapping, making sections as needed."""
    node = raw
    parts = key.split(".")
    for part in parts[:-1]:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ConfigError(f"--set {key}: {part} is not a section (its value is {_fmt(child)})")
        node = child
    node[parts[-1]] = value


def _plain(value):
    """Numpy scalars and arrays as plain Python values (as YAML would give them)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _yaml_problem(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    return f"{problem} at line {mark.line + 1}, column {mark.column + 1}" if mark else problem


# -- a YAML loader with limits ------------------------------------------------------------------
try:  # libyaml's scanner and parser (fast); the composer below stays in Python, with the limits
    from yaml.cyaml import CParser as _CParser

    _PARSER_BASES: tuple = (_CParser,)
except ImportError:  # PyYAML built without libyaml
    from yaml.parser import Parser
    from yaml.reader import Reader
    from yaml.scanner import Scanner

    _CParser = None
    _PARSER_BASES = (Reader, Scanner, Parser)


class YamlRefused(yaml.YAMLError):
    """The YAML is refused by a limit of :class:`BoundedLoader` (its message
    says which, where, and what to do instead)."""

    def __init__(self, problem: str, mark=None, fix: str = ""):
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        super().__init__(f"{problem}{where}{'; ' + fix if fix else ''}")


_MERGE_TAG = "tag:yaml.org,2002:merge"
#: Key tags compared as the values they construct; other keys by their text.
_PLAIN_TAGS = frozenset(
    f"tag:yaml.org,2002:{t}" for t in ("null", "bool", "int", "float", "str", "timestamp", "binary")
)


class _BoundedComposer(Composer):
    """PyYAML's composer with limits, checked as each node is composed (before
    any Python object is built):

    * collections nest at most :data:`MAX_YAML_DEPTH` deep;
    * an alias adds the size of the subtree it repeats; the aliases of a
      document add at most :data:`MAX_ALIAS_NODES` nodes (a "billion laughs"
      of aliases of aliases is refused at its first large alias, in
      microseconds, and never expanded);
    * a document has at most :data:`MAX_YAML_NODES` nodes, aliases expanded;
    * an alias inside its own anchor (a recursive structure) is refused;
    * a key given twice in one mapping is refused (PyYAML would keep the last
      silently); keys are compared as the values they construct (``1`` and
      ``0x1`` are the same key), merge keys (``<<``) may be overridden.
    """

    def _start_limits(self):
        self._depth = 0
        self._nodes = 0
        self._aliased = 0
        self._sizes: dict[int, int] = {}  # id(anchored node) -> its size, once composed
        self._keys: dict[int, dict] = {}  # id(mapping node) -> {key value: its key node}
        self._path: list[str] = []  # the keys (and indices) of the values being composed

    def _check_key(self, mapping, key_node):
        """Refuse ``key_node`` when ``mapping`` already has that key."""
        if not isinstance(key_node, ScalarNode) or key_node.tag == _MERGE_TAG:
            return
        key = self.construct_object(key_node, deep=True) if key_node.tag in _PLAIN_TAGS else key_node.value
        seen = self._keys.setdefault(id(mapping), {})
        try:
            first = seen.get((key_node.tag in _PLAIN_TAGS, key))
        except TypeError:  # not hashable: the constructor reports it
            return
        if first is not None:
            name = ".".join([*self._path, str(key)]).replace(".[", "[")
            raise YamlRefused(
                f"key {_fmt(name)} is given twice (first at line {first.start_mark.line + 1})",
                key_node.start_mark,
                "keep only one of them",
            )
        seen[(key_node.tag in _PLAIN_TAGS, key)] = key_node

    def compose_node(self, parent, index):
        if isinstance(parent, MappingNode) and index is not None:  # a value, ``index`` its key
            self._check_key(parent, index)
            self._path.append(str(index.value) if isinstance(index, ScalarNode) else "?")
            try:
                return self._compose_node(parent, index)
            finally:
                self._path.pop()
        if isinstance(index, int):  # an item of a sequence
            self._path.append(f"[{index}]")
            try:
                return self._compose_node(parent, index)
            finally:
                self._path.pop()
        return self._compose_node(parent, index)

    def _compose_node(self, parent, index):
        if self.check_event(AliasEvent):
            event = self.peek_event()
            node = self.anchors.get(event.anchor)
            if node is not None:  # an undefined alias is PyYAML's own error
                size = self._sizes.get(id(node))
                if size is None:
                    raise YamlRefused(
                        f"alias *{event.anchor} lies inside its own anchor (a recursive structure)",
                        event.start_mark,
                        "write the value out",
                    )
                self._aliased += size
                self._nodes += size
                if self._aliased > MAX_ALIAS_NODES:
                    raise YamlRefused(
                        f"aliases expand to more than {MAX_ALIAS_NODES} nodes (an alias bomb?)",
                        event.start_mark,
                        "write the values out, or alias smaller parts",
                    )
                self._count_nodes(event)
            return super().compose_node(parent, index)
        event = self.peek_event()
        self._depth += 1
        if self._depth > MAX_YAML_DEPTH:
            raise YamlRefused(
                f"collections nest deeper than {MAX_YAML_DEPTH} levels", event.start_mark, "flatten it"
            )
        self._nodes += 1
        self._count_nodes(event)
        before = self._nodes
        node = super().compose_node(parent, index)
        self._depth -= 1
        if event.anchor is not None:
            self._sizes[id(node)] = self._nodes - before + 1
        return node

    def _count_nodes(self, event):
        if self._nodes > MAX_YAML_NODES:
            raise YamlRefused(
                f"more than {MAX_YAML_NODES} values (aliases expanded)",
                event.start_mark,
                "a config holds a few hundred; give large shapes as WKT or as image files",
            )


class _Resolver(Resolver):
    """PyYAML's YAML 1.1 resolver, and exponents without a dot or a sign are
    floats too, as in YAML 1.2 (``1e10``, ``1.5e-3``; YAML 1.1 reads them as
    strings, and ``time_limit: 1e10`` would be "not a number")."""


_Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


class BoundedLoader(_BoundedComposer, *_PARSER_BASES, SafeConstructor, _Resolver):
    """``yaml.SafeLoader`` with the limits of :class:`_BoundedComposer`, on
    libyaml's parser when PyYAML has it, and YAML 1.2's exponent floats
    (:class:`_Resolver`).  A value the safe constructor cannot build (a
    5000-digit integer, a 13th month) is a ``ConstructorError`` with its
    place, not a ``ValueError``."""

    def __init__(self, stream):
        if _CParser is not None:
            _CParser.__init__(self, stream)
        else:
            Reader.__init__(self, stream)
            Scanner.__init__(self)
            Parser.__init__(self)
        Composer.__init__(self)
        SafeConstructor.__init__(self)
        _Resolver.__init__(self)
        self._start_limits()

    def construct_object(self, node, deep=False):
        try:
            return super().construct_object(node, deep=deep)
        except (ValueError, OverflowError, TypeError) as exc:
            reason = str(exc).split(";")[0].splitlines()[0] if str(exc) else type(exc).__name__
            shown = _fmt(node.value) if isinstance(node, ScalarNode) else node.tag
            problem = f"cannot read the value {shown} ({reason})"
            raise ConstructorError(None, None, problem, node.start_mark) from None


def safe_load(text: str):
    """``yaml.safe_load`` with the limits of :class:`BoundedLoader`; raises
    :class:`YamlRefused` (a ``yaml.YAMLError``) past one of them."""
    loader = BoundedLoader(text)
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()


def read_yaml(path: str | os.PathLike) -> dict:
    """The raw mapping of a YAML config file, within the limits: the file's
    size first (:data:`MAX_CONFIG_BYTES`, from ``stat`` before reading), then
    :func:`safe_load`."""
    path = Path(path)
    problem = file_problem(path)
    if problem is not None:
        raise ConfigError(f"config: {str(path)!r} {problem}")
    too_big = f"more than {MAX_CONFIG_BYTES} bytes, the limit of a config file; give large shapes as files"
    try:
        size = path.stat().st_size
        if size > MAX_CONFIG_BYTES:
            raise ConfigError(f"config: {str(path)!r} is {size} bytes, {too_big}")
        with open(path, "rb") as f:
            data = f.read(MAX_CONFIG_BYTES + 1)  # the file may grow after stat()
        if len(data) > MAX_CONFIG_BYTES:
            raise ConfigError(f"config: {str(path)!r} is {too_big}")
        text = data.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config: cannot read {str(path)!r} ({exc.__class__.__name__})") from None
    try:
        raw = safe_load(text)
    except YamlRefused as exc:
        raise ConfigError(f"config: {str(path)!r} is refused: {exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"config: {str(path)!r} is not valid YAML ({_yaml_problem(exc)})") from None
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError(f"config: {str(path)!r} must hold a mapping of sections, got {type(raw).__name__}")
    return raw


def load_config(path: str | os.PathLike, overrides: Mapping[str, Any] | list[str] | None = None) -> Config:
    """Read, override and check a YAML config.

    ``overrides`` is a mapping ``{"planner.name": "rrtstar"}`` of values or a
    list of ``"KEY=VALUE"`` strings (YAML values), as ``--set`` takes them.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise ConfigError(
            f"config: {type(path).__name__} is not the path of a YAML config; "
            "for a dict of values use omplgrasp.config.parse_config"
        )
    raw = read_yaml(path)
    if isinstance(overrides, Mapping):
        for key, value in overrides.items():
            if not isinstance(key, str):
                raise ConfigError(
                    f"overrides: the key {key!r} is not a dotted config key like 'planner.name'"
                )
            set_key(raw, key, _plain(value))
    elif overrides:
        for item in overrides:
            apply_override(raw, item)
    return parse_config(raw, path=path)
