"""Segmentation of a gray camera image into labelled objects (:func:`segment`)."""

from __future__ import annotations

import cv2
import numpy as np

from .errors import SceneError

__all__ = ["segment"]


def segment(
    gray: np.ndarray,
    *,
    polarity: str = "auto",
    threshold: str | float = "otsu",
    background: str = "none",
    kernel: int = 3,
    min_area: int = 20,
    fill_holes: bool = True,
) -> np.ndarray:
    """Connected components of the objects of a gray uint8 image.

    Parameters
    ----------
    gray : (H, W) uint8 array
        The image (:func:`to_gray8`).
    polarity : {"auto", "dark", "bright"}
        Whether objects are darker or brighter than the background; ``auto``
        takes the minority class of the threshold as the objects.
    threshold : "otsu" or float
        Global threshold on the 0..255 image; Otsu's by default.
    background : {"none", "flatten"}
        ``flatten`` first subtracts uneven lighting (a quadratic surface
        fitted to the background), for shaded camera images.
    kernel : int
        Size (cells) of the elliptic opening/closing that removes speckle;
        0 turns it off.
    min_area : int
        Components smaller than this (cells) are dropped.
    fill_holes : bool
        Fill background regions enclosed by an object.

    Returns
    -------
    (H, W) int32 array
        0 = background, 1..N = objects, numbered by decreasing area.
    """
    if polarity not in ("auto", "dark", "bright"):
        raise SceneError(f"scene.segmentation.polarity: {polarity!r} must be auto, dark or bright")
    if background not in ("none", "flatten"):
        raise SceneError(f"scene.segmentation.background: {background!r} must be none or flatten")
    g = gray
    if background == "flatten":
        g = _flatten(gray, polarity)
    if threshold == "otsu":
        _, fg = cv2.threshold(g, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    elif isinstance(threshold, (int, float)) and 0 <= threshold <= 255:
        _, fg = cv2.threshold(g, float(threshold), 255, cv2.THRESH_BINARY)
    else:
        raise SceneError(f"scene.segmentation.threshold: {threshold!r} must be 'otsu' or a number in 0..255")
    bright = fg > 0
    if polarity == "dark" or (polarity == "auto" and bright.mean() > 0.5):
        bright = ~bright
    mask = bright.astype(np.uint8)
    if kernel and kernel > 1:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (int(kernel), int(kernel)))
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, k)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, k)
    if fill_holes:
        mask = _fill_holes(mask)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = [i + 1 for i in np.argsort(-areas, kind="stable") if areas[i] >= min_area]
    remap = np.zeros(n, np.int32)
    remap[keep] = np.arange(1, len(keep) + 1, dtype=np.int32)
    return remap[lab]


def _flatten(gray: np.ndarray, polarity: str) -> np.ndarray:
    """Subtract a smooth (quadratic) lighting surface fitted to the background."""
    h, w = gray.shape
    step = max(1, max(h, w) // 160)
    ys, xs = np.mgrid[0:h:step, 0:w:step]
    sample = gray[::step, ::step].astype(np.float64).ravel()
    xn, yn = xs.ravel() / w - 0.5, ys.ravel() / h - 0.5

    def basis(x, y):
        return np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], axis=1)

    a = basis(xn, yn)
    use = np.ones(sample.size, bool)
    for _ in range(3):
        coef, *_ = np.linalg.lstsq(a[use], sample[use], rcond=None)
        resid = sample - a @ coef
        r8 = cv2.normalize(resid, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
        t, _ = cv2.threshold(r8, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
        bright = r8.ravel() > t
        objects = ~bright if polarity == "dark" or (polarity == "auto" and bright.mean() > 0.5) else bright
        use = ~objects
    yy, xx = np.mgrid[0:h, 0:w]
    surface = (basis(xx.ravel() / w - 0.5, yy.ravel() / h - 0.5) @ coef).reshape(h, w)
    resid = gray.astype(np.float64) - surface
    return cv2.normalize(resid, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)


def _fill_holes(mask: np.ndarray) -> np.ndarray:
    h, w = mask.shape
    padded = np.zeros((h + 2, w + 2), np.uint8)
    padded[1:-1, 1:-1] = mask
    flood = padded.copy()
    ff_mask = np.zeros((h + 4, w + 4), np.uint8)
    cv2.floodFill(flood, ff_mask, (0, 0), 1)
    holes = flood[1:-1, 1:-1] == 0
    return (mask.astype(bool) | holes).astype(np.uint8)
