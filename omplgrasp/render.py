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
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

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

#: Default upscaling aims at a longer side of at least this many pixels ...
MIN_LONG_SIDE_PX = 600
#: ... but never more than this many.
MAX_LONG_SIDE_PX = 4096
#: Narrowest field panel (pixels); narrower heat maps get white margins.
MIN_PANEL_PX = 360

_SHIFT = 4
_ONE = 1 << _SHIFT
_FONT = cv2.FONT_HERSHEY_SIMPLEX

# Colours (BGR).
WHITE = (255, 255, 255)
BLACK = (0, 0, 0)
INK = (40, 40, 40)
STRIP = (45, 45, 45)
TARGET = (70, 190, 60)
TARGET_EDGE = (20, 110, 10)
OBSTACLE = (105, 80, 60)
OBSTACLE_EDGE = (60, 40, 25)
EXCLUDED = (40, 40, 230)
START = (230, 120, 0)
PATH = (170, 140, 20)
PATH_LINE = (120, 90, 0)
TREE = (40, 40, 40)
OTHER = (0, 150, 255)
BEST = (200, 0, 200)
CONTACT = (0, 235, 255)
OVERLAP = (255, 255, 0)
FRICTION = (0, 0, 255)
UNREACHED = (150, 150, 150)
OBSTACLE_FIELD = (55, 55, 55)


# -- geometry helpers -----------------------------------------------------
def choose_scale(shape: Sequence[int], *, scale: int | None = None) -> int:
    """The integer upscaling factor of a picture of a grid of ``shape = (H, W)`` cells.

    Parameters
    ----------
    shape : (H, W)
        Grid size in cells.
    scale : int, optional
        An explicit factor (>= 1), returned as it is.  By default the factor
        makes the longer side at least ``MIN_LONG_SIDE_PX`` pixels without
        exceeding ``MAX_LONG_SIDE_PX`` (so 1 for big grids).

    Returns
    -------
    int
        Pixels per cell along each axis.
    """
    if scale is not None:
        if isinstance(scale, bool) or not isinstance(scale, (int, np.integer)) or scale < 1:
            raise ValueError(f"render: scale {scale!r} must be an integer >= 1 (pixels per cell)")
        return int(scale)
    longest = max(int(shape[0]), int(shape[1]), 1)
    s = max(1, math.ceil(MIN_LONG_SIDE_PX / longest))
    return max(1, min(s, MAX_LONG_SIDE_PX // longest))


def _fixed(points, s: int) -> np.ndarray:
    """Image points (x, y) in cells -> int32 fixed-point pixel coordinates (``shift=4``)."""
    p = np.asarray(points, np.float64).reshape(-1, 2)
    return np.round((p * s + (s - 1) / 2.0) * _ONE).astype(np.int32)


def _pix(point, s: int) -> tuple[int, int]:
    """One image point (cells) -> the nearest pixel (integer OpenCV coordinates)."""
    x, y = point
    return int(round(x * s + (s - 1) / 2.0)), int(round(y * s + (s - 1) / 2.0))


def _poly(img, pts, s, color, thickness=1, closed=True):
    cv2.polylines(img, [_fixed(pts, s)], closed, color, max(1, int(thickness)), cv2.LINE_AA, _SHIFT)


def _fill(img, pts, s, color):
    cv2.fillPoly(img, [_fixed(pts, s)], color, cv2.LINE_AA, _SHIFT)


def _line(img, a, b, s, color, thickness=1):
    pa, pb = (tuple(int(v) for v in p) for p in _fixed([a, b], s))
    cv2.line(img, pa, pb, color, max(1, int(thickness)), cv2.LINE_AA, _SHIFT)


def _blend(img: np.ndarray, layer: np.ndarray, alpha: float) -> np.ndarray:
    """``alpha * layer + (1 - alpha) * img`` where they differ (elsewhere unchanged)."""
    return cv2.addWeighted(layer, alpha, img, 1.0 - alpha, 0.0)


def _upscale(a: np.ndarray, s: int) -> np.ndarray:
    if s == 1:
        return a
    h, w = a.shape[:2]
    return cv2.resize(a, (w * s, h * s), interpolation=cv2.INTER_NEAREST)


class _Style:
    """Font and line sizes for a picture whose longer side is ``long_px`` pixels."""

    def __init__(self, long_px: int, *, gripper_px: float | None = None):
        self.font = float(np.clip(long_px / 1100.0, 0.42, 1.3))
        unit = max(1, round(long_px / 700.0))
        if gripper_px is not None:
            # Lines must not blot out a gripper that is small in the picture.
            unit = max(1, min(unit, round(gripper_px / 60.0)))
        self.unit = unit
        #: Widths (pixels) of thin outlines and of the bold outline of the best grasp.
        self.thin = unit
        self.bold = 3 * unit
        self.pad = max(4, round(8 * self.font / 0.5))

    def text_size(self, text: str, font: float | None = None) -> tuple[int, int, int]:
        f = self.font if font is None else font
        thick = 1 if f < 0.8 else 2
        (w, h), base = cv2.getTextSize(text, _FONT, f, thick)
        return w, h, base


def _text(img, text, org, style: _Style, color=WHITE, *, outline=None, font=None):
    """Put ``text`` with its baseline-left at ``org``; ``outline`` draws a halo first."""
    f = style.font if font is None else font
    thick = 1 if f < 0.8 else 2
    org = (int(org[0]), int(org[1]))
    if outline is not None:
        cv2.putText(img, text, org, _FONT, f, outline, thick + 2, cv2.LINE_AA)
    cv2.putText(img, text, org, _FONT, f, color, thick, cv2.LINE_AA)


def _fit_font(texts: Sequence[str], width: int, style: _Style) -> float:
    """The style's font scale, shrunk until every text fits in ``width`` pixels (with padding)."""
    font = style.font
    widest = max(texts, key=lambda t: style.text_size(t)[0])
    while font > 0.3 and style.text_size(widest, font)[0] > width - 2 * style.pad:
        font *= 0.9
    return font


def _strip(
    width: int, lines: Sequence[str], style: _Style, *, color=WHITE, bg=STRIP, font: float | None = None
) -> np.ndarray:
    """A dark strip holding one or more lines of text, shrunk to fit ``width``."""
    if font is None:
        font = _fit_font(lines, width, style)
    _, th, base = style.text_size("Ag", font)
    line_h = th + base + style.pad // 2
    strip = np.full((line_h * len(lines) + style.pad, width, 3), bg, np.uint8)
    for i, t in enumerate(lines):
        _text(
            strip, t, (style.pad, style.pad // 2 + th + i * line_h + style.pad // 4), style, color, font=font
        )
    return strip


# -- scene ----------------------------------------------------------------
def _scene_cells(scene: Scene) -> np.ndarray:
    """The scene at one pixel per cell: background, tinted target and obstacles, red excluded cells."""
    h, w = scene.shape
    if scene.image is not None and np.asarray(scene.image).shape[:2] == (h, w):
        gray = np.asarray(scene.image)
        if gray.ndim == 3:
            gray = cv2.cvtColor(gray[:, :, :3].astype(np.uint8), cv2.COLOR_BGR2GRAY)
        gray = gray.astype(np.float32)
        if gray.max() > 255:
            gray *= 255.0 / gray.max()
        # Dimmed: low contrast, mid tones, so that the drawing stands out.
        g = (0.55 * gray + 75.0).astype(np.uint8)
        img = cv2.cvtColor(g, cv2.COLOR_GRAY2BGR)
    else:
        img = np.full((h, w, 3), 255, np.uint8)
    for mask, color, alpha in ((scene.target, TARGET, 0.6), (scene.obstacles, OBSTACLE, 0.8)):
        if mask.any():
            sel = img[mask].astype(np.float32)
            img[mask] = np.round(alpha * np.asarray(color, np.float32) + (1 - alpha) * sel).astype(np.uint8)
    img[scene.excluded] = EXCLUDED
    return img


def _outline(img: np.ndarray, mask_up: np.ndarray, color, thickness: int) -> None:
    if not mask_up.any():
        return
    contours, _ = cv2.findContours(mask_up.astype(np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
    cv2.drawContours(img, contours, -1, color, thickness, cv2.LINE_8)


def _focus_dots(img: np.ndarray, points, s: int, style: _Style, radius: int | None = None) -> None:
    """White dots with a dark outline, as in the paper's figures."""
    r = radius if radius is not None else int(np.clip(max(img.shape[:2]) / 120.0, 3, 12))
    for p in points:
        c = _pix(p, s)
        cv2.circle(img, c, r + max(2, r // 3), INK, -1, cv2.LINE_AA)
        cv2.circle(img, c, r, WHITE, -1, cv2.LINE_AA)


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
    img = _upscale(_scene_cells(scene), s)
    if s >= 10:
        img[::s, :] = (img[::s, :] * 0.9).astype(np.uint8)
        img[:, ::s] = (img[:, ::s] * 0.9).astype(np.uint8)
    style = _Style(max(img.shape[:2]))
    edge = max(1, min(style.unit, s))
    _outline(img, _upscale(scene.obstacles.astype(np.uint8), s), OBSTACLE_EDGE, edge)
    _outline(img, _upscale(scene.target.astype(np.uint8), s), TARGET_EDGE, edge)
    if scene.excluded.any():
        ex = _upscale(scene.excluded.astype(np.uint8), s)
        if s < 3:  # make thin excluded contours visible
            ex = cv2.dilate(ex, np.ones((3, 3), np.uint8))
        img[ex.astype(bool)] = EXCLUDED
    _focus_dots(img, scene.focus_points, s, style)
    return img


# -- fields ---------------------------------------------------------------
def iso_step(vmax: float, *, lines: float = 12.5) -> int:
    """A round integer spacing (cells) of iso-lines so that ``vmax`` spans about ``lines`` of them.

    Parameters
    ----------
    vmax : float
        The field's largest value (cells).
    lines : float
        The number of iso-lines wanted.

    Returns
    -------
    int
        1 when ``vmax <= lines``; else the one of 1, 2, 3, 4, 5, 6, 8, 10,
        12, 15, 20, 25, 30, 40, 50, 60, 80, 100, 120, ... whose number of
        lines ``vmax / step`` is nearest ``lines`` (the smaller on a tie).
    """
    if vmax <= lines:
        return 1
    mantissas = (10, 12, 15, 20, 25, 30, 40, 50, 60, 80)
    cands = sorted({m * 10**e // 10 for e in range(10) for m in mantissas if m * 10**e % 10 == 0})
    return int(min(cands, key=lambda c: (abs(vmax / c - lines), c)))


def _iso_lines(field: np.ndarray, step: int, s: int, width: int = 1) -> np.ndarray:
    """Boolean (H s, W s) mask of the iso-lines ``field = k * step`` on reached cells."""
    valid = field >= 0
    f = field.astype(np.float32)
    if not valid.all():
        # Unreached neighbours take their largest neighbour's value, so that the
        # interpolation does not bend the lines next to obstacles.
        f = np.where(valid, f, cv2.dilate(f, np.ones((3, 3), np.uint8)))
    if s > 1:
        h, w = field.shape
        f = cv2.resize(f, (w * s, h * s), interpolation=cv2.INTER_LINEAR)
    vu = _upscale(valid.astype(np.uint8), s).astype(bool)
    band = np.floor(f / step).astype(np.int32)
    lines = np.zeros(band.shape, bool)
    dx = (band[:, 1:] != band[:, :-1]) & vu[:, 1:] & vu[:, :-1]
    dy = (band[1:, :] != band[:-1, :]) & vu[1:, :] & vu[:-1, :]
    lines[:, 1:] |= dx
    lines[1:, :] |= dy
    t = max(1, s // 8, int(width))
    if t > 1:
        lines = cv2.dilate(lines.astype(np.uint8), np.ones((t, t), np.uint8)).astype(bool) & vu
    return lines


def _hatch(shape, s: int) -> np.ndarray:
    h, w = shape
    period = max(6, 2 * s) if s > 1 else 6
    yy, xx = np.ogrid[:h, :w]
    return ((xx + yy) % period) < max(1, period // 4)


def _heat_panel(scene: Scene, field: np.ndarray, s: int, style: _Style, *, show_focus: bool):
    """One field as a heat map at ``s`` pixels per cell; returns ``(panel, vmax, step)``."""
    valid = field >= 0
    vmax = int(field.max()) if valid.any() else 0
    norm = np.zeros(field.shape, np.uint8)
    if vmax > 0:
        norm = np.round(np.clip(field, 0, None) * (255.0 / vmax)).astype(np.uint8)
    cells = cv2.applyColorMap(norm, cv2.COLORMAP_VIRIDIS)
    cells[~valid] = UNREACHED
    cells[scene.obstacles] = OBSTACLE_FIELD
    img = _upscale(cells, s)
    step = iso_step(vmax)
    if vmax > 0:
        lines = _iso_lines(field, step, s, max(1, style.unit - 1))
        img[lines] = (img[lines] * 0.35).astype(np.uint8)
    obst = _upscale(scene.obstacles.astype(np.uint8), s).astype(bool)
    if obst.any():
        hatch = obst & _hatch(obst.shape, s)
        img[hatch] = (110, 110, 110)
    edge = max(1, min(style.unit, s))
    _outline(img, _upscale(scene.target.astype(np.uint8), s), WHITE, edge)
    if scene.excluded.any():
        ex = _upscale(scene.excluded.astype(np.uint8), s)
        if s < 3:
            ex = cv2.dilate(ex, np.ones((3, 3), np.uint8))
        img[ex.astype(bool)] = EXCLUDED
    if show_focus:
        _focus_dots(img, scene.focus_points, s, style)
    return img, vmax, step


def _nice_ticks(vmax: int, n: int = 5) -> list[int]:
    if vmax <= 0:
        return [0]
    step = iso_step(vmax, lines=n - 1)
    ticks = list(range(0, vmax + 1, step))
    if vmax - ticks[-1] >= 0.6 * step:
        ticks.append(vmax)
    return ticks


def _colour_bar(width: int, vmax: int, step: int, style: _Style) -> np.ndarray:
    """A white strip: a horizontal colour bar 0..vmax with ticks, and the swatches of the special cells."""
    pad = style.pad
    _, th, base = style.text_size("0")
    bar_h = max(10, th + base)
    labels = [
        ("unreached", UNREACHED, False),
        ("obstacle", OBSTACLE_FIELD, True),
    ]
    sw = bar_h
    legend_w = sum(sw + pad // 2 + style.text_size(t)[0] + pad for t, _, _ in labels)
    bar_w = max(60, width - 2 * pad - legend_w - 2 * pad)
    if bar_w + legend_w + 4 * pad > width:  # too narrow: legend on a second row
        bar_w = max(8, width - 2 * pad)
        two_rows = True
    else:
        two_rows = False
    row_h = bar_h + th + base + pad + pad // 2
    strip = np.full((pad + row_h * (2 if two_rows else 1) + pad // 2, width, 3), 255, np.uint8)
    x0, y0 = pad, pad
    ramp = np.linspace(0, 255, bar_w).astype(np.uint8)[None, :]
    bar = cv2.applyColorMap(np.repeat(ramp, bar_h, axis=0), cv2.COLORMAP_VIRIDIS)
    strip[y0 : y0 + bar_h, x0 : x0 + bar_w] = bar
    cv2.rectangle(strip, (x0 - 1, y0 - 1), (x0 + bar_w, y0 + bar_h), INK, 1)
    if vmax > 0:
        # Minor ticks at the iso-lines, labelled major ticks below.
        for v in range(0, vmax + 1, step):
            x = x0 + int(round(v / vmax * (bar_w - 1)))
            cv2.line(strip, (x, y0 + bar_h - max(3, bar_h // 3)), (x, y0 + bar_h - 1), BLACK, 1)
        for v in _nice_ticks(vmax):
            x = x0 + int(round(v / vmax * (bar_w - 1)))
            cv2.line(strip, (x, y0 + bar_h), (x, y0 + bar_h + pad // 2), INK, 1)
            tw = style.text_size(str(v))[0]
            tx = int(np.clip(x - tw // 2, 0, width - tw))
            _text(strip, str(v), (tx, y0 + bar_h + pad // 2 + th + 2), style, INK)
    else:
        _text(strip, "0", (x0, y0 + bar_h + pad // 2 + th + 2), style, INK)
    if two_rows:
        lx, ly = pad, y0 + row_h
    else:
        lx, ly = x0 + bar_w + 2 * pad, y0
    for text, color, hatched in labels:
        cv2.rectangle(strip, (lx, ly), (lx + sw, ly + bar_h), color, -1)
        if hatched:
            hm = _hatch((bar_h, sw), 3)
            sub = strip[ly : ly + bar_h, lx : lx + sw]
            sub[hm] = (110, 110, 110)
        cv2.rectangle(strip, (lx, ly), (lx + sw, ly + bar_h), INK, 1)
        _text(strip, text, (lx + sw + pad // 2, ly + bar_h - base), style, INK)
        lx += sw + pad // 2 + style.text_size(text)[0] + pad
    return strip


def render_fields(
    scene: Scene,
    border: np.ndarray,
    focus: np.ndarray,
    *,
    scale: int | None = None,
) -> np.ndarray:
    """The border field ``Vb`` and the focus field ``Vf`` side by side as heat maps.

    Each panel colours the reached cells by their value (viridis: dark =
    0 cells, yellow = the field's maximum), unreached cells grey and obstacle
    cells dark grey with hatching; the target is outlined white, excluded
    contour cells are red and the focus points white dots.  Iso-lines (dark)
    are drawn every ``k`` cells, ``k`` a round number giving about 10-15
    lines.  Above each panel a title strip names the field and its maximum
    and the iso-line spacing; below it a colour bar (cells) with a tick per
    iso-line and the swatches of the grey cells.

    Parameters
    ----------
    scene : Scene
    border, focus : (H, W) int arrays
        ``Vb`` and ``Vf`` in cells, -1 where unreached (see :mod:`omplgrasp.fields`).
    scale : int, optional
        Pixels per cell of each panel; default :func:`choose_scale`.

    Returns
    -------
    uint8 array (rows, 2 max(W s, MIN_PANEL_PX) + gap, 3)
        BGR picture: the title strips on top, the panels, the colour bars below.
    """
    h, w = scene.shape
    border, focus = np.asarray(border), np.asarray(focus)
    for name, f in (("border", border), ("focus", focus)):
        if f.shape != (h, w):
            raise ValueError(f"render_fields: {name} field has shape {f.shape}, the scene {scene.shape}")
    s = choose_scale((h, w), scale=scale)
    style = _Style(max(h, w) * s)
    heats = [
        (*_heat_panel(scene, border, s, style, show_focus=False), "border field Vb"),
        (*_heat_panel(scene, focus, s, style, show_focus=True), "focus field Vf"),
    ]
    titles = [f"{title}   max {vmax} cells   iso-lines every {step}" for _, vmax, step, title in heats]
    # Panels of tiny pictures are widened (white margins) so that titles and colour bars stay legible.
    pw = max(w * s, MIN_PANEL_PX)
    font = _fit_font(titles, pw, style)
    panels = []
    for (img, vmax, step, _), title in zip(heats, titles):
        if pw > w * s:
            wide = np.full((h * s, pw, 3), 255, np.uint8)
            x0 = (pw - w * s) // 2
            wide[:, x0 : x0 + w * s] = img
            img = wide
        head = _strip(pw, [title], style, font=font)
        panels.append(np.vstack([head, img, _colour_bar(pw, vmax, step, style)]))
    gap = np.full((panels[0].shape[0], max(6, style.pad), 3), 255, np.uint8)
    return np.hstack([panels[0], gap, panels[1]])


# -- result ---------------------------------------------------------------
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
        _line(img, p, q2, s, INK, width + 2)
    for p, q2 in segs:
        _line(img, p, q2, s, OVERLAP, width)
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
        _line(img, p, q2, s, FRICTION, width)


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
            out.append((f"friction cone (mu = {_fmt(has['friction'])})", "cone", FRICTION))
        if has["overlap"]:
            out.append(("projection overlap", "overlap", OVERLAP))
    if has["others"]:
        out.append((f"other stable grasps ({has['others']})", "thin", OTHER))
    return out


def _legend_box(entries, style: _Style) -> np.ndarray:
    """The legend as a small white picture with a frame: a swatch and a label per entry."""
    pad = style.pad
    _, th, base = style.text_size("Ag")
    row = th + base + pad // 2
    sw = max(24, 3 * th)
    tw = max(style.text_size(t)[0] for t, _, _ in entries)
    lw = max(1, style.unit)
    bw, bh = pad + sw + pad // 2 + 2 * lw + tw + pad, pad + row * len(entries) + pad // 2
    img = np.full((bh, bw, 3), 255, np.uint8)
    for i, (text, kind, color) in enumerate(entries):
        yc = pad + i * row + row // 2 - pad // 4
        xa, xb = pad, pad + sw
        top, bot = yc - th // 2, yc + th // 2
        if kind == "fill":
            cv2.rectangle(img, (xa, top), (xb, bot), color, -1)
            cv2.rectangle(img, (xa, top), (xb, bot), INK, 1)
        elif kind == "focus":
            r = max(3, th // 2)
            cv2.circle(img, ((xa + xb) // 2, yc), r + max(1, r // 3), INK, -1, cv2.LINE_AA)
            cv2.circle(img, ((xa + xb) // 2, yc), r, WHITE, -1, cv2.LINE_AA)
        elif kind == "bold":
            cv2.rectangle(img, (xa + 2, top), (xb - 2, bot), color, max(3, style.bold - 1), cv2.LINE_AA)
        elif kind == "thin":
            cv2.rectangle(img, (xa + 2, top), (xb - 2, bot), color, style.thin, cv2.LINE_AA)
        elif kind == "path":
            cv2.rectangle(img, (xa + 2, top), (xb - 2, bot), color, 1, cv2.LINE_AA)
            cv2.line(img, (xa, yc), (xb, yc), PATH_LINE, 2 * lw, cv2.LINE_AA)
        elif kind == "dots":
            r = max(2, lw)
            for k in range(5):
                cv2.circle(
                    img, (xa + 2 + k * (sw - 4) // 4, yc + (th // 4 if k % 2 else -th // 4)), r, color, -1
                )
        elif kind == "contact":
            cv2.line(img, (xa, yc), (xb, yc), INK, 3 * lw + 2, cv2.LINE_AA)
            cv2.line(img, (xa, yc), (xb, yc), color, 3 * lw, cv2.LINE_AA)
        elif kind == "cone":
            for end in ((xb, top), (xb, bot)):
                cv2.line(img, (xa + 1, yc), end, color, lw, cv2.LINE_AA)
        elif kind == "overlap":
            segs = (((xa, yc), (xb, yc)), ((xa + 1, top), (xa + 1, bot)), ((xb - 1, top), (xb - 1, bot)))
            for width, col in ((lw + 3, INK), (lw + 1, color)):
                for p, q in segs:
                    cv2.line(img, p, q, col, width, cv2.LINE_AA)
        _text(img, text, (xb + pad // 2 + 2 * lw, yc + th // 2), style, INK)
    cv2.rectangle(img, (0, 0), (bw - 1, bh - 1), INK, 1)
    return img


def _place_legend(img: np.ndarray, legend: np.ndarray, busy: np.ndarray, pad: int) -> np.ndarray:
    """Put the legend in a white panel beside ``img`` (at the right), so that it hides
    nothing of the scene.  ``busy`` is unused (kept for the callers' symmetry)."""
    H, W = img.shape[:2]
    bh, bw = legend.shape[:2]
    panel = np.full((max(H, bh + 2 * pad), bw + 2 * pad, 3), 255, np.uint8)
    panel[pad : pad + bh, pad : pad + bw] = legend
    if panel.shape[0] > H:  # a legend taller than the picture: extend the picture with white
        img = np.vstack([img, np.full((panel.shape[0] - H, W, 3), 255, np.uint8)])
    cv2.line(panel, (0, 0), (0, panel.shape[0] - 1), INK, 1)
    return np.hstack([img, panel])


def _fmt(v, unit="", digits=3) -> str:
    if v is None:
        return "-"
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    if not math.isfinite(f):
        return "inf" if f > 0 else str(f)
    return f"{f:.{digits}g}{unit}"


def _cells(v) -> str:
    text = _fmt(v)
    return text if text == "-" else text + (" cell" if text == "1" else " cells")


def _wrap(parts: Sequence[str], width: int, style: _Style, sep: str = "   |   ") -> list[str]:
    """``parts`` joined by ``sep`` on one line, or on several when one line would need a
    tiny font; a part too long for a line of its own is broken between words."""
    line = sep.join(parts)
    if _fit_font([line], width, style) >= 0.75 * style.font:
        return [line]
    room = width - 2 * style.pad
    lines: list[str] = []
    for part in parts:
        if lines and style.text_size(lines[-1] + sep + part)[0] <= room:
            lines[-1] += sep + part
            continue
        words = part.split(" ")
        lines.append(words[0])
        for word in words[1:]:
            if style.text_size(lines[-1] + " " + word)[0] <= room:
                lines[-1] += " " + word
            else:
                lines.append(word)
    return lines


def _quality_text(quality) -> str:
    """``", epsilon 0.12, robust 0.94"`` of a grasp's quality record (``robust``
    left out when null); ``""`` without a record."""
    if not isinstance(quality, dict) or "epsilon" not in quality:
        return ""
    text = f", epsilon {_fmt(quality['epsilon'])}"
    if quality.get("robust") is not None:
        text += f", robust {_fmt(quality['robust'])}"
    return text


def _caption(result: dict, grasps: list) -> list[str]:
    stats = result.get("stats") or {}
    best = grasps[0] if grasps else None
    stable = sum(1 for g in grasps if g.get("stable", True))
    parts = [
        f"planner {result.get('planner', '?')}",
        f"status {result.get('status', '?')}",
        f"grasps {len(grasps)}" + (f" ({stable} stable)" if stable != len(grasps) else ""),
        "best focus distance "
        + (_cells(best.get("focus_distance")) + _quality_text(best.get("quality")) if best else "-"),
        "time " + _fmt(stats.get("time_s"), " s"),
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
    base = render_scene(scene, scale=s)
    img = base.copy()
    style = _Style(max(img.shape[:2]), gripper_px=gripper.size * s)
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

    # Explored grasp centres: tiny dots.
    if tree is not None:
        pts = np.asarray(tree, float).reshape(-1, 2)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if len(pts):
            px = np.round(pts * s + (s - 1) / 2.0).astype(np.int64)
            H, W = img.shape[:2]
            ok = (px[:, 0] >= 0) & (px[:, 0] < W) & (px[:, 1] >= 0) & (px[:, 1] < H)
            px = px[ok]
            if len(px):
                dots = np.zeros((H, W), np.uint8)
                dots[px[:, 1], px[:, 0]] = 1
                r = int(np.clip(max(s // 4, style.unit // 2), 0, 3))
                if r:
                    dots = cv2.dilate(dots, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1,) * 2))
                img[dots.astype(bool)] = TREE
                has["tree"] = True

    # The path: ghosts and the line of grasp centres.
    if show_path and path:
        layer = img.copy()
        for i in _ghost_indices(len(path)):
            for poly in gripper.outlines(path[i]):
                _poly(layer, poly, s, PATH, lw)
        img = _blend(img, layer, 0.45 if scene.image is None else 0.7)
        centres = np.asarray([(q[0], q[1]) for q in path])
        if len(centres) > 1:
            _poly(img, centres, s, PATH_LINE, 2 * lw, closed=False)
        for i in _ghost_indices(len(path)):
            cv2.circle(img, _pix(centres[i], s), lw + 1, PATH_LINE, -1, cv2.LINE_AA)

    # Other stable grasps: thin outlines.
    others = [g for g in grasps[1:] if g.get("stable", True)]
    for g in others:
        for poly in _grasp_polygons(gripper, g):
            _poly(img, poly, s, OTHER, style.thin)
    has["others"] = len(others)

    # The start footprint.
    if start is not None:
        polys = gripper.outlines(start)
        layer = img.copy()
        for poly in polys:
            _fill(layer, poly, s, START)
        img = _blend(img, layer, 0.25)
        for poly in polys:
            _poly(img, poly, s, START, 2 * lw)
        cv2.circle(img, _pix(start[:2], s), 2 * lw + 1, START, -1, cv2.LINE_AA)

    # The best grasp: bold, contacts and projection overlap.
    if grasps:
        best = grasps[0]
        polys = _grasp_polygons(gripper, best)
        layer = img.copy()
        for poly in polys:
            _fill(layer, poly, s, BEST)
        img = _blend(img, layer, 0.3)
        for poly in polys:
            _poly(img, poly, s, BEST, style.bold)
        contacts = best.get("contacts")
        q = _q(best.get("q"))
        try:
            contacts = np.asarray(contacts, float).reshape(2, 2, 2) if contacts is not None else None
        except ValueError:
            contacts = None
        if contacts is not None and np.all(np.isfinite(contacts)):
            for a, b in contacts:
                _line(img, a, b, s, INK, 4 * lw + 2)
            for a, b in contacts:
                _line(img, a, b, s, CONTACT, 4 * lw)
            has["contacts"] = True
            mu = _friction_of(result, best)
            if q is not None and mu > 0:
                _friction_cones(img, q, contacts, mu, s, style, lw)
                has["friction"] = mu
            if q is not None:
                has["overlap"] = _overlap_bracket(img, q, contacts, s, style, max(1, lw + 1))
        if q is not None:
            cv2.circle(img, _pix(q[:2], s), 2 * lw + 1, BEST, -1, cv2.LINE_AA)

    # Focus points stay on top.
    _focus_dots(img, scene.focus_points, s, style)

    busy = np.any(img != base, axis=2) | _upscale(
        (scene.target | scene.obstacles).astype(np.uint8), s
    ).astype(bool)
    img = _place_legend(img, _legend_box(_legend_entries(has), style), busy, style.pad)
    caption = _strip(img.shape[1], _wrap(_caption(result, grasps), img.shape[1], style), style)
    return np.vstack([img, caption])


def _badge(img, point, text: str, colour, s: int, style: _Style) -> None:
    """``text`` in white on a disc of ``colour`` with a white rim, centred on ``point`` (cells);
    the disc covers a focus dot of :func:`render_scene` there."""
    tw, th, _ = style.text_size(text)
    dot = int(np.clip(max(img.shape[:2]) / 120.0, 3, 12))
    r = max(tw // 2 + style.pad // 2, th // 2 + style.pad // 2, dot + dot // 3 + 2)
    c = _pix(point, s)
    cv2.circle(img, c, r + max(1, style.unit), WHITE, -1, cv2.LINE_AA)
    cv2.circle(img, c, r, colour, -1, cv2.LINE_AA)
    _text(img, text, (c[0] - tw // 2, c[1] + th // 2), style, WHITE)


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
    base = render_scene(alike, scale=s)
    img = base.copy()
    style = _Style(max(img.shape[:2]), gripper_px=gripper.size * s)
    lw = style.unit
    start = _q(picks.get("start"))
    if start is not None:
        for poly in gripper.outlines(start):
            _poly(img, poly, s, START, 2 * lw)
    for entry, result in zip(entries, results):
        if entry.get("order") is None:
            continue
        centres = [q[:2] for q in (_q(p) for p in (result.get("path") or [])) if q is not None]
        if len(centres) > 1:
            _poly(img, np.asarray(centres), s, PATH_LINE, lw, closed=False)
        grasps = [g for g in (result.get("grasps") or []) if isinstance(g, dict)]
        for poly in _grasp_polygons(gripper, grasps[0]) if grasps else []:
            _poly(img, poly, s, BEST, 2 * lw)
    for point, text, colour in badges:
        _badge(img, point, text, colour, s, style)
    legend = [("object", "fill", TARGET), ("path (grasp centre)", "path", PATH), ("grasp", "bold", BEST)]
    if start is not None:
        legend.insert(1, ("start", "bold", START))
    busy = np.any(img != base, axis=2) | _upscale(occupied.astype(np.uint8), s).astype(bool)
    img = _place_legend(img, _legend_box(legend, style), busy, style.pad)
    planner = next((r["planner"] for r in results if r.get("planner")), "?")
    parts = [
        f"picked {picks.get('picked', '?')} of {len(entries)} objects",
        f"planner {planner}",
        f"plans {(picks.get('stats') or {}).get('plans', '?')}",
        "time " + _fmt((picks.get("stats") or {}).get("time_s"), " s"),
        "numbers: pick order, x: not picked",
    ]
    caption = _strip(img.shape[1], _wrap(parts, img.shape[1], style), style)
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
