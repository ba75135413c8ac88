"""Every key of a config, declared once: how its value is read (type, range,
unit), its default (the section's dataclass) and its help (docs/CONFIGURATION.md's table
of keys, :func:`omplgrasp.config.doc.keys_table`), section by section in the
order the keys are checked.

The domain constructors (``build_*``) own what the values mean together: a
max opening above the min opening, a start within the opening, the
parameters of the planner named.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import MISSING, fields
from typing import Any

import numpy as np

from ..planners import PLANNERS, check_params, pipeline_names
from ..settings.keys import (
    Context,
    Flag,
    Key,
    Length,
    Number,
    OneOf,
    Rule,
    Section,
    finite_number,
    frame_name,
    is_number,
)
from ..settings.limits import (
    MAX_ANGLE,
    MAX_CELLS,
    MAX_FRICTION,
    MAX_PAIR_SAMPLES,
    MAX_PIXELS_LIMIT,
    MAX_SAMPLES,
    MAX_SEED,
    MAX_TIME_LIMIT,
    MAX_WEIGHT,
    RANKS,
    RESOLUTION_RANGE,
    SEGMENTATION_DEFAULTS,
    STOPS,
)
from ..settings.messages import Problems, shown_value
from ..settings.types import (
    CameraConfig,
    FieldsConfig,
    GripperConfig,
    OutputConfig,
    PlannerConfig,
    QualityConfig,
    SceneConfig,
    TranslationConfig,
)
from ..settings.units import to_cells
from . import scene as sc
from .robot import ROBOT


def _defaults(cls) -> dict:
    """``{field: default}`` of a dataclass (a default factory called)."""
    return {f.name: f.default if f.default_factory is MISSING else f.default_factory() for f in fields(cls)}


def _names(cls) -> tuple:
    return tuple(f.name for f in fields(cls))


def _built(cls):
    """The domain constructor that makes ``cls`` of the values read as they are."""
    return lambda p, got, ctx: cls(**got)


# -- scene ---------------------------------------------------------------------------------------
SEGMENTATION = Section(
    "scene.segmentation",
    (
        Key(
            "polarity",
            OneOf(("auto", "dark", "bright"), "auto, dark or bright"),
            "`auto` (objects are the minority class), `dark` or `bright` objects",
        ),
        Key("threshold", sc.threshold, "`otsu` or a gray level 0..255"),
        Key(
            "background",
            OneOf(("none", "flatten"), "none or flatten"),
            "`flatten` subtracts uneven lighting (a quadratic surface fitted to the background) first",
        ),
        Key(
            "kernel",
            Number(nonneg=True, integer=True, hi=1000),  # a kernel wider than 1000 cells
            "size (cells) of the opening and closing that remove speckle; 0 = off",
        ),
        Key(
            "min_area",
            Number(nonneg=True, integer=True, hi=2**31 - 1),  # an area past int32
            "components smaller than this (cells) are dropped",
        ),
        Key("fill_holes", Flag(), "fill background enclosed by an object"),
    ),
    lambda p, got, ctx: {**SEGMENTATION_DEFAULTS, **got},
    given_order=True,
    not_mapping="{name}: must be a mapping",
    empty_if_false=True,
    defaults=SEGMENTATION_DEFAULTS,
)

SCENE = Section(
    "scene",
    (
        Key(
            "resolution_m",
            Number(positive=True, lo=RESOLUTION_RANGE[0], hi=RESOLUTION_RANGE[1], unit=" metres per cell"),
            "metres per cell",
        ),
        Rule(sc.cells_per_unit),
        Rule(sc.one_source),
        Key(
            "image",
            sc.image_source,
            "camera image, segmented: PNG, JPEG, TIFF, BMP, PPM/PGM, WebP, JPEG 2000, Sun raster, GIF, "
            "AVIF (formats whose size Pillow reads from the header; Radiance HDR, PFM, PAM, EXR are "
            "refused before decoding); gray or colour; 8 or 16 bit; an RGBA image whose alpha varies is "
            "seen over black (bright objects) or white (dark objects), so transparent pixels are background",
            none_absent=True,
        ),
        Key(
            "target_mask",
            sc.image_source,
            "bitmaps instead of an image: non-zero = occupied; target wins where both are set; of an "
            "RGBA bitmap whose alpha varies, alpha is the mask (transparent = free)",
            none_absent=True,
        ),
        Key("obstacle_mask", sc.image_source, none_absent=True, with_previous=True),
        Rule(sc.obstacles_beside_target),
        Key(
            "polygons",
            sc.polygons,
            "`{shape: [H, W], target: POLY, obstacles: [POLY, ...]}`, POLY = `[[x, y], ...]` or WKT; "
            "a cell is occupied when its centre lies in the polygon",
            none_absent=True,
        ),
        Key(
            "target",
            sc.target_selection,
            "the target component: `{select: center}` (nearest the image centre), `{select: largest}`, "
            "`{label: N}` (1 = largest), `{point: [x, y]}` (containing, else nearest to, that pixel); "
            "every other component is an obstacle",
            default="{select: center}",
        ),
        Key(
            "focus",
            sc.focus,
            "`centroid` (the target's centre of mass; the nearest target cell if it falls off a "
            "non-convex target) or `[[x, y], ...]` points on the target",
        ),
        Key("exclude_contour", sc.boxes, "boxes `[x0, y0, x1, y1]` of contour not to grasp (fragile parts)"),
        Key("segmentation", SEGMENTATION),
        Key(
            "max_pixels",
            Number(positive=True, integer=True, hi=MAX_PIXELS_LIMIT),
            "larger images (and masks) are refused from the size in the file's header, before decoding "
            "(PNG, JPEG, TIFF, BMP, ...)",
        ),
    ),
    sc.build_scene,
    help="exactly one of `image`, `target_mask`, `polygons`",
    allowed=_names(SceneConfig),
    defaults=_defaults(SceneConfig),
)


# -- gripper -------------------------------------------------------------------------------------
def _opening_range(p: Problems, g: Mapping, got: dict, ctx: Context) -> None:
    """``gripper.max_opening`` > ``gripper.min_opening`` (else it keeps its default)."""
    lo = got.get("min_opening", GripperConfig.min_opening)
    if "max_opening" in got and got["max_opening"] <= lo:
        shown = g.get("min_opening", GripperConfig.min_opening)
        p.add(
            f"gripper.max_opening: {shown_value(g['max_opening'])} must be > gripper.min_opening "
            f"({shown_value(shown)})"
        )
        del got["max_opening"]


GRIPPER = Section(
    "gripper",
    (
        Key("finger_length", Length(positive=True), "`L`, along the approach axis"),
        Key("finger_thickness", Length(positive=True), "`t`, along the closing axis"),
        Key(
            "palm_thickness",
            Length(nonneg=True),  # 0: no palm in the plane (a top-down pick)
            "behind the fingers; the palm spans the widest opening; `0`: no palm in the plane (below)",
        ),
        Key("min_opening", Length(nonneg=True), "range of `d`, the distance between the inner faces"),
        Key("max_opening", Length(), with_previous=True),
        Rule(_opening_range),
        Key(
            "face_points",
            Number(integer=True, lo=2, hi=1000),
            "control points per inner face (plus one past each fingertip)",
        ),
        Key(
            "min_overlap",
            Length(nonneg=True),
            "stability: the projected contact segments must overlap by this much",
        ),
        Key(
            "friction",
            Number(nonneg=True, hi=MAX_FRICTION),
            "Coulomb coefficient `mu` of the pads, 0 .. 1000; 0 is the paper's frictionless test (see "
            '"Grasp physics and quality")',
        ),
        Key(
            "finger_polygon",
            sc.points,
            "custom finger 2 as `[[s, v], ...]` with `s = u - d/2 >= 0` and a straight inner face on "
            "`s = 0`; finger 1 is its mirror image",
            none_absent=True,
        ),
    ),
    _built(GripperConfig),
    help="",
    allowed=_names(GripperConfig),
    defaults=_defaults(GripperConfig),
)


# -- fields --------------------------------------------------------------------------------------
def _some_weight(p: Problems, f: Mapping, got: dict, ctx: Context) -> None:
    if got.get("alpha", FieldsConfig.alpha) == 0 and got.get("beta", FieldsConfig.beta) == 0:
        p.add("fields: alpha and beta are both 0; at least one field must weigh")


FIELDS = Section(
    "fields",
    (
        Key("connectivity", OneOf((4, 8), "4 or 8"), "4 (L1, as in the paper) or 8"),
        Key("alpha", Number(nonneg=True, hi=MAX_WEIGHT), "`Vc = alpha * Vb + beta * Vf` per control point"),
        Key("beta", Number(nonneg=True, hi=MAX_WEIGHT), with_previous=True),
        Rule(_some_weight),
    ),
    _built(FieldsConfig),
    help="",
    allowed=_names(FieldsConfig),
    defaults=_defaults(FieldsConfig),
)


# -- start ---------------------------------------------------------------------------------------
def _auto_start(p: Problems, start, scale: float):
    """``start: auto`` (a free start nearest the image border) or ``{near: [x, y, theta]}``
    (the free start nearest that home pose): ``("auto", None)`` or ``("auto", (x, y, theta))``,
    resolved when the scene is built (:func:`omplgrasp.problem.find_start`)."""
    if start == "auto":
        return ("auto", None)
    home = start["near"]
    if (
        not isinstance(home, (list, tuple))
        or len(home) != 3
        or not all(finite_number(v, MAX_CELLS / scale) for v in home)
        or abs(home[2]) > MAX_ANGLE
    ):
        p.add(f"start.near: {shown_value(home)} must be [x, y, theta], finite (cells or metres, radians)")
        return None
    return ("auto", (to_cells(home[0], scale), to_cells(home[1], scale), float(home[2])))


def build_start(p: Problems, start: Any, gripper: GripperConfig, ctx: Context):
    """``start``: ``(x, y, theta, d)`` in cells within the gripper's opening, an
    automatic start (:func:`_auto_start`), or None (not given, or after the problem)."""
    scale = ctx.scale
    if start == "auto" or (isinstance(start, Mapping) and set(start) == {"near"}):
        return _auto_start(p, start, scale)
    if start is None:
        return None
    limits = (MAX_CELLS / scale, MAX_CELLS / scale, MAX_ANGLE, MAX_CELLS / scale)
    if (
        not isinstance(start, (list, tuple))
        or len(start) != 4
        or not all(is_number(v) and (not isinstance(v, float) or math.isfinite(v)) for v in start)
    ):
        p.add(
            f"start: {shown_value(start)} must be [x, y, theta, d] (cells or metres, radians), auto, "
            "or {near: [x, y, theta]}"
        )
        return None
    if not all(abs(v) <= limit for v, limit in zip(start, limits)):
        unit = "cells" if scale == 1.0 else "m"
        p.add(
            f"start: {shown_value(start)} must have x, y, d at most {limits[0]:g} {unit} and theta "
            f"within -{MAX_ANGLE:g} .. {MAX_ANGLE:g} radians"
        )
        return None
    x, y, th, d = (float(v) for v in start)
    start = (to_cells(x, scale), to_cells(y, scale), th, to_cells(d, scale))
    if not gripper.min_opening - 1e-9 <= start[3] <= gripper.max_opening + 1e-9:
        p.add(
            f"start: d = {shown_value(start[3] / scale)} must lie in gripper.min_opening.."
            f"gripper.max_opening ({gripper.min_opening / scale:g}..{gripper.max_opening / scale:g})"
        )
    return start


#: The top-level keys that are not sections; ``start`` is read by :func:`build_start`.
UNITS = Key(
    "units", OneOf(("px", "m"), "'px' or 'm'"), "`px` or `m`: the unit of every length in the config", "px"
)
START = Key(
    "start",
    lambda p, key, value, ctx: value,  # read by build_start: it needs the gripper
    "`[x, y, theta, d]`, collision-free and on the grid; or `auto` (the free start nearest the image "
    "border, fully open) or `{near: [x, y, theta]}` (the free start nearest that home pose), both among "
    "the poses of a lattice whose centre free space connects to the target; the result's `start` says which",
)


# -- planner -------------------------------------------------------------------------------------
def _planner_name(p: Problems, key: str, name: Any, ctx: Context) -> Any:
    names = pipeline_names()
    if isinstance(name, str) and name.lower() in names:
        return name.lower()
    near = difflib.get_close_matches(str(name).lower(), names, n=1)
    hint = f"did you mean '{near[0]}'? " if near else ""
    p.add(
        f"planner.name: {shown_value(name)} is not a planner; {hint}valid: {', '.join(sorted(PLANNERS))}, "
        "and antipodal_<name> for each of them but potential_bfs"
    )
    return None


def _params(p: Problems, key: str, params: Any, ctx: Context) -> Any:
    params = params or {}  # none (null, [], 0) is no parameters
    if not isinstance(params, Mapping):
        p.add(f"planner.params: {shown_value(params)} must be a mapping of parameter: value")
        return {}
    return dict(params)


def _params_of_the_planner(p: Problems, pl: Mapping, got: dict, ctx: Context) -> None:
    """Parameters are checked against the planner they are for (a planner named)."""
    if "name" in pl and "name" not in got:
        return  # not a planner: its problem is added
    for line in check_params(got.get("name", PlannerConfig.name), got.get("params", {})):
        p.add(line)


def _stop(p: Problems, key: str, stop: Any, ctx: Context) -> Any:
    if stop not in STOPS:
        near = difflib.get_close_matches(str(stop), STOPS, n=1)
        hint = f"did you mean '{near[0]}'? " if near else ""
        p.add(f"planner.stop: {shown_value(stop)} is not a stop rule; {hint}give one of {', '.join(STOPS)}")
        return None
    return stop


PLANNER = Section(
    "planner",
    (
        Key("name", _planner_name, "the paper's planner, or an OMPL planner (see below)"),
        Key(
            "time_limit",
            Number(positive=True, hi=MAX_TIME_LIMIT, unit=" seconds"),
            "seconds, for fields, enumeration and search together; > 0 and at most 1e6 (a larger value "
            "is an error)",
        ),
        Key(
            "seed",
            Number(nonneg=True, integer=True, hi=MAX_SEED),
            "random walks; OMPL's samplers (command line); 0 .. 2147483647",
        ),
        Key("params", _params, "planner parameters by name (below)"),
        Rule(_params_of_the_planner),
        Key(
            "orientations",
            Number(positive=True, integer=True, hi=3600),
            "two-phase pipeline: orientations of the grasp enumeration lattice",
        ),
        Key(
            "goals",
            Number(positive=True, integer=True, hi=3600),
            "two-phase pipeline: pre-grasps given to the OMPL planner as goal states",
        ),
        Key(
            "samples",
            Number(positive=True, integer=True, hi=MAX_PAIR_SAMPLES),
            "antipodal pipeline (`antipodal_<planner>`): first contacts drawn on the target's contour, "
            "each giving at most one antipodal pair; the draw is seeded by `planner.seed`",
        ),
        Key(
            "stop",
            _stop,
            "when the paper's planner returns: `converged` once the grasp nearest the focus point has not "
            "improved for 4 times the expansions its first grasp took (at least 2000; its `converge` "
            "parameter), or when `max_grasps` are found; `first` at the first stable grasp with a "
            "verified path (`first_grasp_only`); `time_limit` at the time limit or `max_grasps`, as an "
            "anytime planner (the paper's)",
        ),
    ),
    _built(PlannerConfig),
    help="",
    allowed=_names(PlannerConfig),
    defaults=_defaults(PlannerConfig),
)


# -- output --------------------------------------------------------------------------------------
OUTPUT = Section(
    "output",
    (
        Key(
            "json",
            sc.output_path,
            "default output files (`--json`, `--png` override them)",
            none_absent=True,
        ),
        Key("png", sc.output_path, none_absent=True, with_previous=True),
        Key("tree", Flag(), "draw the explored grasp centres in the picture"),
    ),
    _built(OutputConfig),
    help="",
    allowed=_names(OutputConfig),
    defaults=_defaults(OutputConfig),
)


# -- quality -------------------------------------------------------------------------------------
NOISE = Section(
    "quality.noise",
    (
        Key(
            "xy",
            Length(nonneg=True),
            "standard deviations (cells or metres; radians) of the pose errors of `robust`'s perturbed "
            "closings",
            field="noise_xy",
        ),
        Key(
            "theta",
            Number(nonneg=True, hi=math.pi, unit=" radians"),
            field="noise_theta",
            with_previous=True,
        ),
    ),
    lambda p, got, ctx: got,
    given_order=True,
    not_mapping="{name}: {value} must be a mapping {{xy: ..., theta: ...}}",
    none_is_mapping=False,
    defaults=_defaults(QualityConfig),
)

QUALITY = Section(
    "quality",
    (
        Key(
            "rank",
            OneOf(RANKS, f"one of {', '.join(RANKS)}", strings=True),
            "order of `grasps`: `focus` (by focus distance, the paper's), `epsilon` or `robust` (best "
            "first, ties by focus distance)",
        ),
        Key("noise", NOISE, merge=True),
        Key(
            "samples",
            Number(integer=True, lo=0, hi=MAX_SAMPLES),
            "perturbed closings per grasp for `robust`, 0 .. 10000 (0: `robust` is null)",
        ),
    ),
    _built(QualityConfig),
    help="how grasps are measured and ranked",
    given_order=True,
    defaults=_defaults(QualityConfig),
)


# -- camera --------------------------------------------------------------------------------------
def _transform(p: Problems, key: str, v: Any, ctx: Context) -> Any:
    """``[[a, b, tx], [c, e, ty]]`` or a 3 x 3 homography, invertible."""
    rows = v if isinstance(v, (list, tuple)) else None
    ok = (
        rows is not None
        and len(rows) in (2, 3)
        and all(isinstance(r, (list, tuple)) and len(r) == 3 for r in rows)
        and all(is_number(x) for r in rows for x in r)
    )
    if not ok:
        p.add(
            f"camera.transform: {shown_value(v)} must be [[a, b, tx], [c, e, ty]] (pixel x, y to "
            "metres) or a 3 x 3 homography of the table plane, finite numbers"
        )
        return None
    for i, row in enumerate(rows):
        for j, x in enumerate(row):
            if not finite_number(x, MAX_TRANSFORM):
                what = (
                    "is not finite"
                    if not finite_number(x, math.inf)
                    else f"is out of range (at most {MAX_TRANSFORM:g})"
                )
                p.add(f"camera.transform: row {i + 1}, column {j + 1}: {shown_value(x)} {what}")
                return None
    (a, b, c), (d, e, f), (g, h, i) = [*rows, *([[0, 0, 1]] if len(rows) == 2 else [])]
    if not abs(a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)) > 0:
        m = np.array([(a, b, c), (d, e, f), (g, h, i)], float)
        scale = float(np.abs(m).max())
        if scale > 0 and abs(np.linalg.det(m / scale)) > 1e-9:  # invertible, but not in floating point
            p.add(
                f"camera.transform: {shown_value(v)}: its determinant underflows to 0 "
                "(entries too small); scale it"
            )
            return None
        what = "a e - b c = 0" if len(rows) == 2 else "its determinant is 0"
        p.add(f"camera.transform: {shown_value(v)} maps the image to a line ({what})")
        return None
    return tuple(tuple(float(x) for x in r) for r in rows)


#: The largest magnitude of an entry of ``camera.transform``.
MAX_TRANSFORM = 1e12


CAMERA = Section(
    "camera",
    (
        Key("frame", frame_name, "the frame's name, copied into every pose"),
        Key(
            "transform",
            _transform,
            "pixel `(x, y)` to the frame's `(X, Y)` in metres, `[[a, b, tx], [c, e, ty]]` "
            "(`r = scene.resolution_m`), or a 3 x 3 homography of the table plane (the image is then "
            "rectified onto a metric grid of the table); the determinant must not be 0, a negative one "
            "(a mirror) is fine",
            default="[[r, 0, 0], [0, r, 0]]",
        ),
        Key(
            "z",
            Number(lo=-1e6, hi=1e6, unit=" m"),
            "`Z` (metres) of the TCP (the grasp centre) in that frame",
        ),
    ),
    _built(CameraConfig),
    help='the frame poses are given in (see "Robot frame" below)',
    given_order=True,
    defaults=_defaults(CameraConfig),
)


# -- approach and retreat ------------------------------------------------------------------------
def _translation(name: str, help: str) -> Section:
    """An ``approach`` or ``retreat`` section: ``{desired_distance, min_distance}`` (metres)."""

    def build(p: Problems, got: dict, ctx: Context) -> TranslationConfig:
        t = TranslationConfig(**got)
        if t.min_distance > t.desired_distance:
            p.add(
                f"{name}.min_distance: {shown_value(t.min_distance)} m must be at most "
                f"{name}.desired_distance "
                f"({shown_value(t.desired_distance)} m)"
            )
            return TranslationConfig()
        return t

    metres = Number(nonneg=True, hi=1000.0, unit=" m")
    keys = (Key("desired_distance", metres, help), Key("min_distance", metres, with_previous=True))
    return Section(name, keys, build, given_order=True, defaults=_defaults(TranslationConfig))


APPROACH = _translation(
    "approach",
    "metres (of the camera frame) of the straight approach from the pre-grasp; shorter down to the "
    "minimum where the desired one is not free",
)
RETREAT = _translation("retreat", "the post-grasp retreat record (metres)")


#: The sections, by their top-level key.
SECTIONS: dict[str, Section] = {
    s.name: s for s in (SCENE, GRIPPER, FIELDS, PLANNER, OUTPUT, QUALITY, CAMERA, APPROACH, RETREAT, ROBOT)
}
#: The top-level keys (an unknown one is compared with these).
TOP_KEYS = ["scene", "gripper", "fields", "planner", "output", "quality", "camera", "approach", "retreat"]
TOP_KEYS += ["robot", "start", "units"]
