"""Readers of the ``scene`` section's values: its image or masks (files or
arrays), polygons, target selection, focus points and excluded boxes, and the
checks of the scene as a whole (:func:`build_scene`)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..settings.keys import Context, finite_number, is_number, read_number
from ..settings.limits import MAX_CELLS
from ..settings.messages import Problems, file_problem, shown_value
from ..settings.types import SceneConfig
from ..settings.units import to_cells

#: The keys a scene comes from; exactly one of them is given.
SOURCES = ("image", "target_mask", "polygons")


def resolve_path(base: Path | None, v: str) -> str:
    path = Path(os.path.expanduser(v))
    if not path.is_absolute() and base is not None:
        path = base / path
    return str(path)


def array_problem(a: np.ndarray) -> str | None:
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


def image_source(p: Problems, key: str, v: Any, ctx: Context) -> Any:
    """``scene.image``, ``scene.target_mask``, ``scene.obstacle_mask``: an array
    (one channel of ``(H, W, 1)`` kept) or the path of a file, resolved (kept
    even when the file is missing, after adding the problem)."""
    if isinstance(v, np.ndarray):
        problem = array_problem(v)
        if problem is not None:
            p.add(f"{key}: {problem}")
            return None
        return v[:, :, 0] if v.ndim == 3 and v.shape[2] == 1 else v
    if not isinstance(v, str):
        p.add(f"{key}: {shown_value(v)} must be a file path or an image array")
        return None
    resolved = resolve_path(ctx.base, v)
    problem = file_problem(resolved)
    if problem is not None:
        p.add(f"{key}: {v!r} {problem}")
    return resolved


def output_path(p: Problems, key: str, v: Any, ctx: Context) -> Any:
    """``output.json``, ``output.png``: a path, resolved."""
    if not isinstance(v, str):
        p.add(f"{key}: {shown_value(v)} must be a file path")
        return None
    return resolve_path(ctx.base, v)


def one_source(p: Problems, s: Mapping, got: dict, ctx: Context) -> None:
    """Exactly one of :data:`SOURCES` is given."""
    sources = [k for k in SOURCES if s.get(k) is not None]
    if not sources:
        p.add("scene: needs one of scene.image, scene.target_mask or scene.polygons")
    elif len(sources) > 1:
        p.add(
            "scene: give only one of scene.image, scene.target_mask, scene.polygons "
            f"(got {', '.join(sources)})"
        )


def cells_per_unit(p: Problems, s: Mapping, got: dict, ctx: Context) -> None:
    """The lengths after ``scene.resolution_m`` are in cells of it (``units: m``)."""
    ctx.scale = 1.0 / got.get("resolution_m", SceneConfig.resolution_m) if ctx.units == "m" else 1.0


def obstacles_beside_target(p: Problems, s: Mapping, got: dict, ctx: Context) -> None:
    """``scene.obstacle_mask`` needs ``scene.target_mask``."""
    if s.get("obstacle_mask") is not None and s.get("target_mask") is None:
        p.add("scene.obstacle_mask: needs scene.target_mask beside it")


def polygons(p: Problems, key: str, poly: Any, ctx: Context) -> Any:
    """``scene.polygons``: ``{target, obstacles, shape}`` and the scale of their
    coordinates (kept after any problem with them but a value that is not a mapping)."""
    if not isinstance(poly, Mapping):
        p.add("scene.polygons: must be a mapping with target, obstacles and shape")
        return None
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
            f"scene.polygons.shape: {shown_value(shape)} must be [H, W], two positive whole numbers of cells"
        )
    if poly.get("target") is None:
        p.add("scene.polygons.target: missing; give [[x, y], ...] or WKT")
    obstacles = poly.get("obstacles", [])
    if not isinstance(obstacles, (list, tuple)):
        p.add("scene.polygons.obstacles: must be a list of polygons")
        obstacles = []
    return {"target": poly.get("target"), "obstacles": list(obstacles), "shape": shape, "scale": ctx.scale}


def target_selection(p: Problems, key: str, target: Any, ctx: Context) -> Any:
    """``scene.target``; a point is given in the config's units (``ctx.scale`` cells per unit)."""
    scale = ctx.scale
    if isinstance(target, str):
        target = {"select": target}
    if not isinstance(target, Mapping) or len(target) != 1:
        p.add(
            f"scene.target: {shown_value(target)} must be {{select: center|largest}}, {{label: N}} "
            "or {point: [x, y]}"
        )
        return "center"
    ((k, v),) = target.items()
    if k == "select":
        if v not in ("center", "largest"):
            p.add(f"scene.target.select: {shown_value(v)} must be center or largest")
            return "center"
        return v
    if k == "label":
        if not isinstance(v, int) or isinstance(v, bool) or not 1 <= v <= 2**31 - 1:
            p.add(f"scene.target.label: {shown_value(v)} must be a component number >= 1")
            return "center"
        return {"label": v}
    if k == "point":
        unit = "pixels" if scale == 1.0 else "metres"
        if not isinstance(v, (list, tuple)) or len(v) != 2 or not all(is_number(a) for a in v):
            p.add(f"scene.target.point: {shown_value(v)} must be [x, y] ({unit})")
            return "center"
        if not all(finite_number(a, MAX_CELLS / scale) for a in v):
            most = MAX_CELLS / scale
            p.add(
                f"scene.target.point: {shown_value(v)} must be two finite numbers of at most {most:g} {unit}"
            )
            return "center"
        return {"point": [to_cells(a, scale) for a in v]}
    p.unknown("scene.target.", str(k), ["select", "label", "point"])
    return "center"


def points(p: Problems, key: str, v: Any, ctx: Context) -> Any:
    """A list of ``[x, y]`` points in cells; every coordinate finite and at
    most :data:`MAX_CELLS` cells; None after adding the problem."""
    scale = ctx.scale
    if not isinstance(v, (list, tuple)) or not all(isinstance(q, (list, tuple)) and len(q) == 2 for q in v):
        p.add(f"{key}: {shown_value(v)} must be a list of [x, y] points")
        return None
    for i, pt in enumerate(v):
        if not all(finite_number(a, MAX_CELLS / scale) for a in pt):
            p.add(
                f"{key}[{i}]: {shown_value(pt)} must be two finite numbers of at most {MAX_CELLS / scale:g} "
                f"{'cells' if scale == 1.0 else 'm'}"
            )
            return None
    return tuple((to_cells(a, scale), to_cells(b, scale)) for a, b in v)


def focus(p: Problems, key: str, focus: Any, ctx: Context) -> Any:
    """``scene.focus``: ``centroid`` or a list of points on the target."""
    if focus != "centroid":
        pts = points(p, "scene.focus", focus, ctx) if isinstance(focus, (list, tuple)) else None
        if pts is None and not isinstance(focus, (list, tuple)):
            p.add(f"scene.focus: {shown_value(focus)} must be 'centroid' or a list of [x, y] points")
        elif pts is not None and not pts:
            p.add("scene.focus: the list of points is empty")
        focus = pts or "centroid"
    return focus


def boxes(p: Problems, key: str, boxes: Any, ctx: Context) -> Any:
    """``scene.exclude_contour``: boxes ``[x0, y0, x1, y1]`` in cells (the good ones
    kept after a problem with another)."""
    scale = ctx.scale
    ok_boxes = []
    if not isinstance(boxes, (list, tuple)):
        p.add(f"scene.exclude_contour: {shown_value(boxes)} must be a list of boxes [x0, y0, x1, y1]")
    else:
        for i, b in enumerate(boxes):
            if not isinstance(b, (list, tuple)) or len(b) != 4 or not all(is_number(v) for v in b):
                p.add(f"scene.exclude_contour[{i}]: {shown_value(b)} must be a box [x0, y0, x1, y1]")
            elif not all(finite_number(v, MAX_CELLS / scale) for v in b):
                p.add(
                    f"scene.exclude_contour[{i}]: {shown_value(b)} must be finite, at most "
                    f"{MAX_CELLS / scale:g} {'cells' if scale == 1.0 else 'm'}"
                )
            else:
                ok_boxes.append(tuple(to_cells(v, scale) for v in b))
    return tuple(ok_boxes)


def threshold(p: Problems, key: str, v: Any, ctx: Context) -> Any:
    """``scene.segmentation.threshold``: ``otsu`` or a gray level."""
    if v != "otsu":
        if read_number(p, key, v, lo=0, hi=255, unit=" or 'otsu'") is None:
            return None
        return float(v)
    return v


def build_scene(p: Problems, got: dict, ctx: Context) -> SceneConfig:
    """The :class:`SceneConfig` of the values read, its arrays and polygon grid
    checked against ``scene.max_pixels``."""
    scene = SceneConfig(**got)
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
    return scene
