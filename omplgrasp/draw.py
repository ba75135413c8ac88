"""Drawing primitives of the pictures (:mod:`omplgrasp.render`): sizes, colours,
fixed-point polygons and lines on the upscaled grid, text, caption strips,
legends, and the scene's cells.  See :mod:`omplgrasp.render` for the pixel
convention.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from .scene import Scene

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


def to_pixel(point, s: int) -> tuple[int, int]:
    """One image point (cells) -> the nearest pixel (integer OpenCV coordinates)."""
    x, y = point
    return int(round(x * s + (s - 1) / 2.0)), int(round(y * s + (s - 1) / 2.0))


def draw_polygon(img, pts, s, color, thickness=1, closed=True):
    cv2.polylines(img, [_fixed(pts, s)], closed, color, max(1, int(thickness)), cv2.LINE_AA, _SHIFT)


def fill_polygon(img, pts, s, color):
    cv2.fillPoly(img, [_fixed(pts, s)], color, cv2.LINE_AA, _SHIFT)


def draw_line(img, a, b, s, color, thickness=1):
    pa, pb = (tuple(int(v) for v in p) for p in _fixed([a, b], s))
    cv2.line(img, pa, pb, color, max(1, int(thickness)), cv2.LINE_AA, _SHIFT)


def blend(img: np.ndarray, layer: np.ndarray, alpha: float) -> np.ndarray:
    """``alpha * layer + (1 - alpha) * img`` where they differ (elsewhere unchanged)."""
    return cv2.addWeighted(layer, alpha, img, 1.0 - alpha, 0.0)


def upscale(a: np.ndarray, s: int) -> np.ndarray:
    if s == 1:
        return a
    h, w = a.shape[:2]
    return cv2.resize(a, (w * s, h * s), interpolation=cv2.INTER_NEAREST)


class Style:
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


def put_text(img, text, org, style: Style, color=WHITE, *, outline=None, font=None):
    """Put ``text`` with its baseline-left at ``org``; ``outline`` draws a halo first."""
    f = style.font if font is None else font
    thick = 1 if f < 0.8 else 2
    org = (int(org[0]), int(org[1]))
    if outline is not None:
        cv2.putText(img, text, org, _FONT, f, outline, thick + 2, cv2.LINE_AA)
    cv2.putText(img, text, org, _FONT, f, color, thick, cv2.LINE_AA)


def fit_font(texts: Sequence[str], width: int, style: Style) -> float:
    """The style's font scale, shrunk until every text fits in ``width`` pixels (with padding)."""
    font = style.font
    widest = max(texts, key=lambda t: style.text_size(t)[0])
    while font > 0.3 and style.text_size(widest, font)[0] > width - 2 * style.pad:
        font *= 0.9
    return font


def text_strip(
    width: int, lines: Sequence[str], style: Style, *, color=WHITE, bg=STRIP, font: float | None = None
) -> np.ndarray:
    """A dark strip holding one or more lines of text, shrunk to fit ``width``."""
    if font is None:
        font = fit_font(lines, width, style)
    _, th, base = style.text_size("Ag", font)
    line_h = th + base + style.pad // 2
    strip = np.full((line_h * len(lines) + style.pad, width, 3), bg, np.uint8)
    for i, t in enumerate(lines):
        put_text(
            strip, t, (style.pad, style.pad // 2 + th + i * line_h + style.pad // 4), style, color, font=font
        )
    return strip


# -- scene ----------------------------------------------------------------
def scene_colours(scene: Scene) -> np.ndarray:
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


def draw_outline(img: np.ndarray, mask_up: np.ndarray, color, thickness: int) -> None:
    if not mask_up.any():
        return
    contours, _ = cv2.findContours(mask_up.astype(np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
    cv2.drawContours(img, contours, -1, color, thickness, cv2.LINE_8)


def draw_focus_dots(img: np.ndarray, points, s: int, style: Style, radius: int | None = None) -> None:
    """White dots with a dark outline, as in the paper's figures."""
    r = radius if radius is not None else int(np.clip(max(img.shape[:2]) / 120.0, 3, 12))
    for p in points:
        c = to_pixel(p, s)
        cv2.circle(img, c, r + max(2, r // 3), INK, -1, cv2.LINE_AA)
        cv2.circle(img, c, r, WHITE, -1, cv2.LINE_AA)


def legend_box(entries, style: Style) -> np.ndarray:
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
        put_text(img, text, (xb + pad // 2 + 2 * lw, yc + th // 2), style, INK)
    cv2.rectangle(img, (0, 0), (bw - 1, bh - 1), INK, 1)
    return img


def place_legend(img: np.ndarray, legend: np.ndarray, pad: int) -> np.ndarray:
    """Put the legend in a white panel beside ``img`` (at the right), so that it hides
    nothing of the scene."""
    H, W = img.shape[:2]
    bh, bw = legend.shape[:2]
    panel = np.full((max(H, bh + 2 * pad), bw + 2 * pad, 3), 255, np.uint8)
    panel[pad : pad + bh, pad : pad + bw] = legend
    if panel.shape[0] > H:  # a legend taller than the picture: extend the picture with white
        img = np.vstack([img, np.full((panel.shape[0] - H, W, 3), 255, np.uint8)])
    cv2.line(panel, (0, 0), (0, panel.shape[0] - 1), INK, 1)
    return np.hstack([img, panel])


def format_number(v, unit="", digits=3) -> str:
    if v is None:
        return "-"
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    if not math.isfinite(f):
        return "inf" if f > 0 else str(f)
    return f"{f:.{digits}g}{unit}"


def format_cells(v) -> str:
    text = format_number(v)
    return text if text == "-" else text + (" cell" if text == "1" else " cells")


def wrap_parts(parts: Sequence[str], width: int, style: Style, sep: str = "   |   ") -> list[str]:
    """``parts`` joined by ``sep`` on one line, or on several when one line would need a
    tiny font; a part too long for a line of its own is broken between words."""
    line = sep.join(parts)
    if fit_font([line], width, style) >= 0.75 * style.font:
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


def quality_text(quality) -> str:
    """``", epsilon 0.12, robust 0.94"`` of a grasp's quality record (``robust``
    left out when null); ``""`` without a record."""
    if not isinstance(quality, dict) or "epsilon" not in quality:
        return ""
    text = f", epsilon {format_number(quality['epsilon'])}"
    if quality.get("robust") is not None:
        text += f", robust {format_number(quality['robust'])}"
    return text
