"""Pictures of the two fields as heat maps with iso-lines (:func:`render_fields`), and of
slices of the navigation function (:func:`render_navigation`)."""

from __future__ import annotations

import math

import cv2
import numpy as np

from .angles import lattice_angle
from .draw import (
    BLACK,
    EXCLUDED,
    INK,
    MIN_PANEL_PX,
    OBSTACLE_FIELD,
    UNREACHED,
    WHITE,
    Style,
    choose_scale,
    draw_focus_dots,
    draw_outline,
    fit_font,
    put_text,
    text_strip,
    upscale,
    wrap_parts,
)
from .navwave import flood
from .scene import Scene

__all__ = ["render_fields", "render_navigation", "iso_step"]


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
    vu = upscale(valid.astype(np.uint8), s).astype(bool)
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


def _heat_panel(scene: Scene, field: np.ndarray, s: int, style: Style, *, show_focus: bool):
    """One field as a heat map at ``s`` pixels per cell; returns ``(panel, vmax, step)``."""
    valid = field >= 0
    vmax = int(field.max()) if valid.any() else 0
    norm = np.zeros(field.shape, np.uint8)
    if vmax > 0:
        norm = np.round(np.clip(field, 0, None) * (255.0 / vmax)).astype(np.uint8)
    cells = cv2.applyColorMap(norm, cv2.COLORMAP_VIRIDIS)
    cells[~valid] = UNREACHED
    cells[scene.obstacles] = OBSTACLE_FIELD
    img = upscale(cells, s)
    step = iso_step(vmax)
    if vmax > 0:
        lines = _iso_lines(field, step, s, max(1, style.unit - 1))
        img[lines] = (img[lines] * 0.35).astype(np.uint8)
    obst = upscale(scene.obstacles.astype(np.uint8), s).astype(bool)
    if obst.any():
        hatch = obst & _hatch(obst.shape, s)
        img[hatch] = (110, 110, 110)
    edge = max(1, min(style.unit, s))
    draw_outline(img, upscale(scene.target.astype(np.uint8), s), WHITE, edge)
    if scene.excluded.any():
        ex = upscale(scene.excluded.astype(np.uint8), s)
        if s < 3:
            ex = cv2.dilate(ex, np.ones((3, 3), np.uint8))
        img[ex.astype(bool)] = EXCLUDED
    if show_focus:
        draw_focus_dots(img, scene.focus_points, s, style)
    return img, vmax, step


def _nice_ticks(vmax: int, n: int = 5) -> list[int]:
    if vmax <= 0:
        return [0]
    step = iso_step(vmax, lines=n - 1)
    ticks = list(range(0, vmax + 1, step))
    if vmax - ticks[-1] >= 0.6 * step:
        ticks.append(vmax)
    return ticks


def _colour_bar(width: int, vmax: int, step: int, style: Style) -> np.ndarray:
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
            put_text(strip, str(v), (tx, y0 + bar_h + pad // 2 + th + 2), style, INK)
    else:
        put_text(strip, "0", (x0, y0 + bar_h + pad // 2 + th + 2), style, INK)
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
        put_text(strip, text, (lx + sw + pad // 2, ly + bar_h - base), style, INK)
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
    style = Style(max(h, w) * s)
    heats = [
        (*_heat_panel(scene, border, s, style, show_focus=False), "border field Vb"),
        (*_heat_panel(scene, focus, s, style, show_focus=True), "focus field Vf"),
    ]
    titles = [f"{title}   max {vmax} cells   iso-lines every {step}" for _, vmax, step, title in heats]
    # Panels of tiny pictures are widened (white margins) so that titles and colour bars stay legible.
    pw = max(w * s, MIN_PANEL_PX)
    font = fit_font(titles, pw, style)
    panels = []
    for (img, vmax, step, _), title in zip(heats, titles):
        if pw > w * s:
            wide = np.full((h * s, pw, 3), 255, np.uint8)
            x0 = (pw - w * s) // 2
            wide[:, x0 : x0 + w * s] = img
            img = wide
        head = text_strip(pw, [title], style, font=font)
        panels.append(np.vstack([head, img, _colour_bar(pw, vmax, step, style)]))
    gap = np.full((panels[0].shape[0], max(6, style.pad), 3), 255, np.uint8)
    return np.hstack([panels[0], gap, panels[1]])


# -- result ---------------------------------------------------------------


# -- the navigation function ----------------------------------------------------------


def render_navigation(
    scene: Scene, navigation, start, *, slices: int = 4, scale: int | None = None
) -> np.ndarray:
    """Slices of a navigation function (:mod:`omplgrasp.navigation`) side by side.

    The first slice is the orientation of the best goal joined to the start (or
    the start's, when none is), the others are spread around the turn.  In each
    slice the cells of the start's component are coloured by their distance to
    the goal they lead to (viridis, as :func:`render_fields`; orange where no goal
    is joined); free cells of other components are light grey, blocked cells grey; goal cells are red and the
    start's cell a white dot.  The title strip names the orientation and, when no
    goal is joined to the start, says that the search is exhausted there; a key
    below the panels names the colours.

    Parameters
    ----------
    scene : Scene
    navigation : omplgrasp.navigation.Navigation
    start : sequence of 4 floats
        The start ``(x, y, theta, d)``.
    slices : int
        The number of orientations drawn.
    scale : int, optional
        Pixels per cell of each panel; default :func:`choose_scale`.

    Returns
    -------
    uint8 array
        BGR picture.
    """
    space = navigation.space
    _, hh, ww = space.free.shape
    k0, j0, i0 = space.index(start)
    j0, i0 = min(hh - 1, max(0, j0)), min(ww - 1, max(0, i0))
    # the start's component: a wave from its cell (or the nearest free cell of its slice)
    seeds = [np.ravel_multi_index((k0, j0, i0), space.free.shape)]
    if not space.free[k0, j0, i0]:
        fj, fi = np.nonzero(space.free[k0])
        if len(fj):
            n = int(np.argmin((fj - j0) ** 2 + (fi - i0) ** 2))
            if (fj[n] - j0) ** 2 + (fi[n] - i0) ** 2 <= 8:
                seeds = [np.ravel_multi_index((k0, fj[n], fi[n]), space.free.shape)]
    comp = flood(space.free, np.array(seeds, np.int64), space.orientations)
    level = navigation.start_level(start)
    if level >= 0:
        goals = (navigation.goal >= 0) & (navigation.level == level) & (navigation.dist == 0) & comp
        kg = int(np.nonzero(goals)[0][0]) if goals.any() else k0
    else:
        kg = k0
    nk = space.orientations  # layered: the slices of the goal's layer (its opening)
    ks = [kg - kg % nk + (kg + round(n * nk / slices)) % nk for n in range(slices)]
    h, w = scene.shape
    s = choose_scale((h, w * slices), scale=scale)
    style = Style(max(h, w * slices) * s)
    rows = np.minimum(hh - 1, np.floor(np.arange(h) / space.cell + 0.5).astype(int))
    cols = np.minimum(ww - 1, np.floor(np.arange(w) / space.cell + 0.5).astype(int))
    panels, titles = [], []
    for n, k in enumerate(ks):
        dist = np.where(comp[k], navigation.dist[k], -1)
        field = dist[rows][:, cols]
        img, vmax, _ = _heat_panel(scene, field, s, style, show_focus=False)
        other = (space.free[k] & ~comp[k])[rows][:, cols]
        img[upscale(other.astype(np.uint8), s).astype(bool)] = (225, 225, 225)
        # the start's component where no goal's wave reached it: orange (none joined, or, with
        # a goal joined, beyond where the wave ended: farther from every goal than the start)
        alone = (comp[k] & (navigation.dist[k] < 0))[rows][:, cols]
        img[upscale(alone.astype(np.uint8), s).astype(bool)] = (0, 150, 255)
        goal = (navigation.goal[k] >= 0)[rows][:, cols]
        if goal.any():
            g = cv2.dilate(upscale(goal.astype(np.uint8), s), np.ones((3, 3), np.uint8)).astype(bool)
            img[g] = (40, 40, 230)
        draw_focus_dots(img, [start[:2]], s, style)  # where the start is, at every orientation
        deg = math.degrees(lattice_angle(k % nk, nk))
        what = "best goal's orientation" if n == 0 and level >= 0 else "orientation"
        at = f", opening {space.opening_of(k):.3g}" if space.layers > 1 else ""
        titles.append(f"{what} {deg:.0f} deg{at}   max {vmax} cells")
        panels.append(img)
    head = (
        f"navigation function: {navigation.covered}"
        if level >= 0
        else f"no goal joined to the start: exhausted ({navigation.covered})"
    )
    pw = max(w * s, MIN_PANEL_PX)
    font = fit_font(titles, pw, style)
    out = []
    for img, title in zip(panels, titles):
        if pw > w * s:
            wide = np.full((h * s, pw, 3), 255, np.uint8)
            x0 = (pw - w * s) // 2
            wide[:, x0 : x0 + w * s] = img
            img = wide
        out.append(np.vstack([text_strip(pw, [title], style, font=font), img]))
    gap = np.full((out[0].shape[0], max(6, style.pad), 3), 255, np.uint8)
    body = out[0]
    for p in out[1:]:
        body = np.hstack([body, gap, p])
    top = text_strip(body.shape[1], wrap_parts([head], body.shape[1], style), style)
    key = (
        "colour: cells to the goal the descent leads to (dark near, bright far) | red: goal cells | "
        + (
            "orange: the start's component beyond the wave's end (farther from the goals than the start) | "
            if level >= 0
            else "orange: the start's component, no goal joined | "
        )
        + "light grey: free, not joined to the start | "
        "grey: blocked at this orientation | white dot: the start | white outline: the target"
    )
    bottom = text_strip(body.shape[1], wrap_parts([key], body.shape[1], style), style)
    return np.vstack([top, body, bottom])
