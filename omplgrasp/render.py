"""PNG pictures of scenes, fields and planning results (OpenCV drawing, BGR uint8).

Every picture is drawn on the grid upscaled by an integer factor ``s`` so that
small grids stay readable.  Cell ``(x, y)`` (image coordinates of
:mod:`omplgrasp.scene`: ``x`` = column, ``y`` = row, origin at the top-left
cell's centre) covers the ``s x s`` block of pixels whose top-left pixel is
``(x s, y s)``; its centre, a point of the continuous plane, lies at
``(x s + s/2, y s + s/2)``.  OpenCV puts integer coordinates on pixel
*centres*, so points are drawn at ``(x s + (s - 1)/2, y s + (s - 1)/2)`` in
OpenCV's convention, which is the same place.  Polygons and lines are drawn
with sub-pixel precision (``cv2.LINE_AA``, ``shift=4``).

Public functions
----------------
:func:`render_scene`   the scene: target, obstacles, excluded contour, focus points.
:func:`render_fields`  the border and focus fields side by side as heat maps.
:func:`render_result`  a planning result (``omplgrasp.result/1``) over the scene.
:func:`render_picks`   every object's pick (``omplgrasp.pick/1``), numbered in pick order.
:func:`save_png`       write a picture atomically.
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from .draw import (
    BEST,
    CONTACT,
    EXCLUDED,
    FRICTION,
    INK,
    OBSTACLE,
    OBSTACLE_EDGE,
    OTHER,
    OVERLAP,
    PATH,
    PATH_LINE,
    START,
    TARGET,
    TARGET_EDGE,
    TREE,
    WHITE,
    Style,
    blend,
    choose_scale,
    draw_focus_dots,
    draw_line,
    draw_outline,
    draw_polygon,
    fill_polygon,
    format_cells,
    format_number,
    legend_box,
    place_legend,
    put_text,
    quality_text,
    scene_colours,
    text_strip,
    to_pixel,
    upscale,
    wrap_parts,
)
from .fieldmaps import iso_step, render_fields
from .gripper import Gripper
from .io import atomic_write_png
from .scene import Scene

__all__ = [
    "render_scene",
    "render_fields",
    "render_result",
    "render_picks",
    "save_png",
    "choose_scale",
    "iso_step",
]


def render_scene(scene: Scene, *, scale: int | None = None) -> np.ndarray:
    """The scene as a picture a person reads at a glance.

    The background is the scene's gray camera image, dimmed, or white; the
    target's cells are tinted green (outlined dark green), obstacles dark
    slate blue, excluded contour cells red; each focus point is a white dot
    with a dark outline.  Grids of ``s >= 10`` pixels per cell get faint cell
    lines.

    Parameters
    ----------
    scene : Scene
    scale : int, optional
        Pixels per cell (integer upscaling).  Default: :func:`choose_scale`
        (longer side >= 600 px, <= 4096 px; 1 for big scenes).

    Returns
    -------
    (H * s, W * s, 3) uint8 array
        BGR picture.
    """
    h, w = scene.shape
    s = choose_scale((h, w), scale=scale)
    img = upscale(scene_colours(scene), s)
    if s >= 10:
        img[::s, :] = (img[::s, :] * 0.9).astype(np.uint8)
        img[:, ::s] = (img[:, ::s] * 0.9).astype(np.uint8)
    style = Style(max(img.shape[:2]))
    edge = max(1, min(style.unit, s))
    draw_outline(img, upscale(scene.obstacles.astype(np.uint8), s), OBSTACLE_EDGE, edge)
    draw_outline(img, upscale(scene.target.astype(np.uint8), s), TARGET_EDGE, edge)
    if scene.excluded.any():
        ex = upscale(scene.excluded.astype(np.uint8), s)
        if s < 3:  # make thin excluded contours visible
            ex = cv2.dilate(ex, np.ones((3, 3), np.uint8))
        img[ex.astype(bool)] = EXCLUDED
    draw_focus_dots(img, scene.focus_points, s, style)
    return img


# -- fields ---------------------------------------------------------------


def _q(value) -> tuple[float, float, float, float] | None:
    if value is None:
        return None
    q = np.asarray(value, float).ravel()
    if q.size != 4 or not np.all(np.isfinite(q)):
        return None
    return tuple(float(v) for v in q)


def _grasp_polygons(gripper: Gripper, grasp: dict) -> list[np.ndarray]:
    """Finger 1, finger 2 and palm (none for an empty ``palm``) of a result grasp: its own
    polygons, else from its ``q``."""
    fingers, palm = grasp.get("fingers"), grasp.get("palm")
    if fingers and palm is not None and len(fingers) == 2:
        try:
            polys = [np.asarray(p, float).reshape(-1, 2) for p in (*fingers, palm)]
            return [p for p in polys if len(p)]
        except ValueError:
            pass
    q = _q(grasp.get("q"))
    return gripper.outlines(q) if q is not None else []


def _ghost_indices(n: int, *, target: int = 20) -> list[int]:
    """About ``target`` evenly spread indices of ``n`` path states, the first and the last included."""
    if n <= 0:
        return []
    return sorted({int(i) for i in np.round(np.linspace(0, n - 1, min(n, target)))})


def _overlap_bracket(img, q, contacts, s, style, width):
    """The common interval of the two contact segments projected on the fingers' direction.

    Drawn between the fingers, parallel to them (on ``u = 0``), with end ticks
    across the gap; returns ``False`` when the projections do not overlap.
    """
    x, y, theta, d = q
    c, sn = math.cos(theta), math.sin(theta)

    def v_of(p):
        return -(p[0] - x) * sn + (p[1] - y) * c

    def at(u, v):
        return (x + u * c - v * sn, y + u * sn + v * c)

    (a1, b1), (a2, b2) = contacts
    lo1, hi1 = sorted((v_of(a1), v_of(b1)))
    lo2, hi2 = sorted((v_of(a2), v_of(b2)))
    lo, hi = max(lo1, lo2), min(hi1, hi2)
    if hi <= lo:
        return False
    half = 0.5 * d
    # End ticks across part of the gap, a few pixels long whatever the scale.
    tick = float(np.clip(0.3 * half * s, 4.0, 10.0 * style.unit)) / s
    segs = [(at(0, lo), at(0, hi)), (at(-tick, lo), at(tick, lo)), (at(-tick, hi), at(tick, hi))]
    for p, q2 in segs:
        draw_line(img, p, q2, s, INK, width + 2)
    for p, q2 in segs:
        draw_line(img, p, q2, s, OVERLAP, width)
    return True


def _friction_of(result: dict, grasp: dict) -> float:
    """The friction coefficient the cones of ``grasp`` are drawn with: its quality
    record's ``friction`` (else the result gripper's), 0.0 without a quality
    record or for anything but a finite number > 0."""
    quality = grasp.get("quality")
    if not isinstance(quality, dict):
        return 0.0
    mu = quality.get("friction")
    if mu is None:
        gripper = result.get("gripper")
        mu = gripper.get("friction") if isinstance(gripper, dict) else None
    if isinstance(mu, bool) or not isinstance(mu, (int, float)) or not math.isfinite(mu) or mu <= 0:
        return 0.0
    return float(mu)


def _friction_cones(img, q, contacts, mu, s, style, width):
    """The friction cone at each end of the two contact segments: two rays into the target.

    Finger 1 (``contacts[0]``) pushes along ``+u = (cos theta, sin theta)``,
    finger 2 along ``-u``; each ray is that inward normal turned by
    ``+-atan(mu)``, a third of the opening long and at least ``8 style.unit``
    pixels; thin lines ``width`` pixels wide.
    """
    _, _, theta, d = q
    u = np.array([math.cos(theta), math.sin(theta)])
    t = np.array([-u[1], u[0]])
    length = max(d * s / 3.0, 8.0 * style.unit) / s
    rays = []
    for (a, b), sign in zip(contacts, (1.0, -1.0)):
        for e in (1.0, -1.0):
            f = sign * u + e * mu * t
            f = f * (length / float(np.hypot(*f)))
            rays += [(p, p + f) for p in (np.asarray(a, float), np.asarray(b, float))]
    for p, q2 in rays:
        draw_line(img, p, q2, s, FRICTION, width)


def _legend_entries(has):
    out = [("target", "fill", TARGET)]
    if has["obstacles"]:
        out.append(("obstacle", "fill", OBSTACLE))
    if has["excluded"]:
        out.append(("excluded contour", "fill", EXCLUDED))
    out.append(("focus point", "focus", WHITE))
    if has["start"]:
        out.append(("start", "bold", START))
    if has["path"]:
        out.append(("path (grasp centre)", "path", PATH))
    if has["tree"]:
        out.append(("explored centres", "dots", TREE))
    if has["best"]:
        out.append(("best grasp", "bold", BEST))
        if has["contacts"]:
            out.append(("contacts", "contact", CONTACT))
        if has.get("friction"):
            out.append((f"friction cone (mu = {format_number(has['friction'])})", "cone", FRICTION))
        if has["overlap"]:
            out.append(("projection overlap", "overlap", OVERLAP))
    if has["others"]:
        out.append((f"other stable grasps ({has['others']})", "thin", OTHER))
    return out


def _caption(result: dict, grasps: list) -> list[str]:
    stats = result.get("stats") or {}
    best = grasps[0] if grasps else None
    stable = sum(1 for g in grasps if g.get("stable", True))
    parts = [
        f"planner {result.get('planner', '?')}",
        f"status {result.get('status', '?')}",
        f"grasps {len(grasps)}" + (f" ({stable} stable)" if stable != len(grasps) else ""),
        "best focus distance "
        + (format_cells(best.get("focus_distance")) + quality_text(best.get("quality")) if best else "-"),
        "time " + format_number(stats.get("time_s"), " s"),
    ]
    if not grasps and result.get("reason"):  # why there is none, in the words of the result
        code = result.get("reason_code")
        parts.append(f"reason{f' ({code})' if code else ''}: {result['reason']}")
    return parts


def render_result(
    scene: Scene,
    gripper: Gripper,
    result: dict,
    *,
    tree: np.ndarray | None = None,
    show_path: bool = True,
    scale: int | None = None,
) -> np.ndarray:
    """A planning result over its scene.

    On :func:`render_scene`: the explored grasp centres (``tree``) as tiny
    violet dots; the path as ghosted gripper footprints (about 20 evenly
    spread states, thin translucent teal outlines) and the dark teal line of
    grasp centres; the start footprint in blue; every other stable grasp as a
    thin orange outline; the best grasp (``grasps[0]``) bold magenta, its
    contact segments thick yellow on the fingers' inner faces, with friction
    (its quality record's ``friction`` > 0) a thin red friction cone at each
    segment end (two thin rays into the target, a third of the opening long),
    and the projection overlap of the two segments as a cyan bracket between
    the fingers, parallel to them.  A legend box sits in the emptiest corner
    and a caption strip at the bottom gives planner, status, number of
    grasps, best focus distance (cells) with the best grasp's ``epsilon`` and
    ``robust`` when it has a quality record, and planning time (s).

    Parameters
    ----------
    scene : Scene
    gripper : Gripper
        Draws the footprints of path states (``gripper.outlines(q)``) and of
        grasps without their own polygons.
    result : dict
        A result in the ``omplgrasp.result/1`` schema (``start``, ``path``,
        ``grasps``, ``status``, ``planner``, ``stats``); missing keys draw
        nothing.
    tree : (N, 2) array, optional
        Explored grasp-centre positions ``(x, y)`` in cells.
    show_path : bool
        Draw the path's ghosts and its line of grasp centres.
    scale : int, optional
        Pixels per cell; default :func:`choose_scale`.

    Returns
    -------
    (H s + caption, W s, 3) uint8 array
        BGR picture.
    """
    h, w = scene.shape
    s = choose_scale((h, w), scale=scale)
    img = render_scene(scene, scale=s)
    style = Style(max(img.shape[:2]), gripper_px=gripper.size * s)
    lw = style.unit
    if s >= 3:
        style.bold = max(4, 3 * lw)
    grasps = [g for g in (result.get("grasps") or []) if isinstance(g, dict)]
    path = [q for q in (_q(p) for p in (result.get("path") or [])) if q is not None]
    start = _q(result.get("start"))
    has = {
        "obstacles": bool(scene.obstacles.any()),
        "excluded": bool(scene.excluded.any()),
        "start": start is not None,
        "path": bool(show_path and path),
        "tree": False,
        "best": bool(grasps),
        "contacts": False,
        "friction": 0.0,
        "overlap": False,
        "others": 0,
    }

    if tree is not None:
        has["tree"] = _draw_tree(img, tree, s, style)
    if show_path and path:
        img = _draw_path(img, scene, gripper, path, s, lw)
    others = [g for g in grasps[1:] if g.get("stable", True)]
    for g in others:
        for poly in _grasp_polygons(gripper, g):
            draw_polygon(img, poly, s, OTHER, style.thin)
    has["others"] = len(others)
    if start is not None:
        img = _draw_start(img, gripper, start, s, lw)
    if grasps:
        img = _draw_best(img, gripper, result, grasps[0], s, style, has)

    # Focus points stay on top.
    draw_focus_dots(img, scene.focus_points, s, style)

    img = place_legend(img, legend_box(_legend_entries(has), style), style.pad)
    caption = text_strip(img.shape[1], wrap_parts(_caption(result, grasps), img.shape[1], style), style)
    return np.vstack([img, caption])


def _draw_tree(img: np.ndarray, tree: np.ndarray, s: int, style: Style) -> bool:
    """Explored grasp centres as tiny dots; whether any is on the picture."""
    pts = np.asarray(tree, float).reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if not len(pts):
        return False
    px = np.round(pts * s + (s - 1) / 2.0).astype(np.int64)
    H, W = img.shape[:2]
    ok = (px[:, 0] >= 0) & (px[:, 0] < W) & (px[:, 1] >= 0) & (px[:, 1] < H)
    px = px[ok]
    if not len(px):
        return False
    dots = np.zeros((H, W), np.uint8)
    dots[px[:, 1], px[:, 0]] = 1
    r = int(np.clip(max(s // 4, style.unit // 2), 0, 3))
    if r:
        dots = cv2.dilate(dots, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2))
    img[dots.astype(bool)] = TREE
    return True


def _draw_path(img: np.ndarray, scene: Scene, gripper: Gripper, path: list, s: int, lw: int) -> np.ndarray:
    """The path: ghosted footprints and the line of grasp centres."""
    layer = img.copy()
    for i in _ghost_indices(len(path)):
        for poly in gripper.outlines(path[i]):
            draw_polygon(layer, poly, s, PATH, lw)
    img = blend(img, layer, 0.45 if scene.image is None else 0.7)
    centres = np.asarray([(q[0], q[1]) for q in path])
    if len(centres) > 1:
        draw_polygon(img, centres, s, PATH_LINE, 2 * lw, closed=False)
    for i in _ghost_indices(len(path)):
        cv2.circle(img, to_pixel(centres[i], s), lw + 1, PATH_LINE, -1, cv2.LINE_AA)
    return img


def _draw_start(img: np.ndarray, gripper: Gripper, start, s: int, lw: int) -> np.ndarray:
    """The start footprint, filled translucent and outlined."""
    polys = gripper.outlines(start)
    layer = img.copy()
    for poly in polys:
        fill_polygon(layer, poly, s, START)
    img = blend(img, layer, 0.25)
    for poly in polys:
        draw_polygon(img, poly, s, START, 2 * lw)
    cv2.circle(img, to_pixel(start[:2], s), 2 * lw + 1, START, -1, cv2.LINE_AA)
    return img


def _draw_best(
    img: np.ndarray, gripper: Gripper, result: dict, best: dict, s: int, style: Style, has: dict
) -> np.ndarray:
    """The best grasp: bold, its contact segments, friction cones and projection
    overlap; notes what it drew in ``has`` (the legend's entries)."""
    lw = style.unit
    polys = _grasp_polygons(gripper, best)
    layer = img.copy()
    for poly in polys:
        fill_polygon(layer, poly, s, BEST)
    img = blend(img, layer, 0.3)
    for poly in polys:
        draw_polygon(img, poly, s, BEST, style.bold)
    contacts = best.get("contacts")
    q = _q(best.get("q"))
    try:
        contacts = np.asarray(contacts, float).reshape(2, 2, 2) if contacts is not None else None
    except ValueError:
        contacts = None
    if contacts is not None and np.all(np.isfinite(contacts)):
        for a, b in contacts:
            draw_line(img, a, b, s, INK, 4 * lw + 2)
        for a, b in contacts:
            draw_line(img, a, b, s, CONTACT, 4 * lw)
        has["contacts"] = True
        mu = _friction_of(result, best)
        if q is not None and mu > 0:
            _friction_cones(img, q, contacts, mu, s, style, lw)
            has["friction"] = mu
        if q is not None:
            has["overlap"] = _overlap_bracket(img, q, contacts, s, style, max(1, lw + 1))
    if q is not None:
        cv2.circle(img, to_pixel(q[:2], s), 2 * lw + 1, BEST, -1, cv2.LINE_AA)
    return img


def _badge(img, point, text: str, colour, s: int, style: Style) -> None:
    """``text`` in white on a disc of ``colour`` with a white rim, centred on ``point`` (cells);
    the disc covers a focus dot of :func:`render_scene` there."""
    tw, th, _ = style.text_size(text)
    dot = int(np.clip(max(img.shape[:2]) / 120.0, 3, 12))
    r = max(tw // 2 + style.pad // 2, th // 2 + style.pad // 2, dot + dot // 3 + 2)
    c = to_pixel(point, s)
    cv2.circle(img, c, r + max(1, style.unit), WHITE, -1, cv2.LINE_AA)
    cv2.circle(img, c, r, colour, -1, cv2.LINE_AA)
    put_text(img, text, (c[0] - tw // 2, c[1] + th // 2), style, WHITE)


def render_picks(scene: Scene, gripper: Gripper, picks: dict, *, scale: int | None = None) -> np.ndarray:
    """The picks of every object (``omplgrasp.pick/1``) over the scene they began in.

    On :func:`render_scene` with every object tinted alike: the first
    start's footprint in blue; each pick's path as the dark teal line of its
    grasp centres and its grasp outlined in magenta; on each object, at its
    plan's focus point, a badge with its pick order (white on dark), or a red
    one with ``x`` when it was not picked.  A legend box sits in the emptiest
    corner and a caption strip gives the objects picked, the planner, the
    plans made and the time.

    Parameters
    ----------
    scene : Scene
        The scene before the first pick (every object in it).
    gripper : Gripper
    picks : dict
        An ``omplgrasp.pick/1`` document (:meth:`omplgrasp.pick.PickResult.to_dict`);
        missing keys draw nothing.
    scale : int, optional
        Pixels per cell; default :func:`choose_scale`.

    Returns
    -------
    (H s + caption, W s, 3) uint8 array
        BGR picture.
    """
    entries = [e for e in (picks.get("objects") or []) if isinstance(e, dict)]
    results = [e.get("result") if isinstance(e.get("result"), dict) else {} for e in entries]
    badges = []  # (focus point, text, colour) of each object
    for entry, result in zip(entries, results):
        points = (result.get("scene") or {}).get("focus_points")
        picked = entry.get("order") is not None
        if points:
            x, y = points[0]
            badges.append(((x, y), str(entry["order"]) if picked else "x", INK if picked else EXCLUDED))
    occupied = scene.target | scene.obstacles
    points = tuple(point for point, _, _ in badges) or scene.focus_points
    alike = replace(scene, target=occupied, obstacles=np.zeros_like(occupied), focus_points=points)
    s = choose_scale(scene.shape, scale=scale)
    img = render_scene(alike, scale=s)
    style = Style(max(img.shape[:2]), gripper_px=gripper.size * s)
    lw = style.unit
    start = _q(picks.get("start"))
    if start is not None:
        for poly in gripper.outlines(start):
            draw_polygon(img, poly, s, START, 2 * lw)
    for entry, result in zip(entries, results):
        if entry.get("order") is None:
            continue
        centres = [q[:2] for q in (_q(p) for p in (result.get("path") or [])) if q is not None]
        if len(centres) > 1:
            draw_polygon(img, np.asarray(centres), s, PATH_LINE, lw, closed=False)
        grasps = [g for g in (result.get("grasps") or []) if isinstance(g, dict)]
        for poly in _grasp_polygons(gripper, grasps[0]) if grasps else []:
            draw_polygon(img, poly, s, BEST, 2 * lw)
    for point, text, colour in badges:
        _badge(img, point, text, colour, s, style)
    legend = [("object", "fill", TARGET), ("path (grasp centre)", "path", PATH), ("grasp", "bold", BEST)]
    if start is not None:
        legend.insert(1, ("start", "bold", START))
    img = place_legend(img, legend_box(legend, style), style.pad)
    planner = next((r["planner"] for r in results if r.get("planner")), "?")
    parts = [
        f"picked {picks.get('picked', '?')} of {len(entries)} objects",
        f"planner {planner}",
        f"plans {(picks.get('stats') or {}).get('plans', '?')}",
        "time " + format_number((picks.get("stats") or {}).get("time_s"), " s"),
        "numbers: pick order, x: not picked",
    ]
    caption = text_strip(img.shape[1], wrap_parts(parts, img.shape[1], style), style)
    return np.vstack([img, caption])


def save_png(path: str | os.PathLike, image: np.ndarray) -> Path:
    """Write ``image`` (uint8 gray or BGR) as a PNG file atomically.

    Parameters
    ----------
    path : str or path-like
        The file; its folder is created when missing.
    image : (H, W) or (H, W, 3) uint8 array

    Returns
    -------
    Path
        The file written.
    """
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim not in (2, 3):
        raise ValueError(f"save_png: needs a uint8 gray or BGR image, got {image.dtype} {image.shape}")
    return atomic_write_png(path, image)
