"""What a whole-target grasp enumeration covers beyond a fixed lattice
(:func:`omplgrasp.candidates.enumerate_lattice` with ``faces``, ``tight`` and ``prune``).

* :func:`face_orientations`: the orientations whose closing axis is normal to
  the target's dominant faces (a regular step of orientations misses a face a
  fraction of a step off it, and a tight fit needs the fingers aligned);
* :class:`Slabs`: the target's cells seen from one orientation's lines of grasp
  centres, each line's slab the band the fingers' inner faces span: its
  extents between the fingers (the clusters a finger cannot pass between: a
  pre-grasp centred on one fits it where the line's own centres, a quarter
  opening apart, pass it by) and which pre-grasps hold no target cell between
  their fingers (their closing meets nothing: not worth trying).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .angles import wrap

__all__ = ["Slabs", "face_orientations"]

#: A face (a straight run of the target's contour) is at least this long (cells), and
#: longer than a round contour's runs (:func:`face_orientations`).
FACE_LENGTH = 3.0
#: A dominant face direction holds at least this share of the contour's length.
FACE_SHARE = 0.1
#: Neighbouring straight runs of a contour this near in direction (radians) are one face.
FACE_MERGE = math.radians(8.0)
#: At most this many dominant face directions (each gives two orientations).
FACE_AXES = 4


def face_orientations(target: np.ndarray, *, axes: int = FACE_AXES, share: float = FACE_SHARE) -> np.ndarray:
    """Orientations whose closing axis is normal to the target's dominant faces.

    The target's contours (holes included) are cut into straight runs
    (``cv2.approxPolyDP``, 1 cell; neighbouring runs within :data:`FACE_MERGE`
    that stay within a cell of one line are one), each run's direction fitted
    to its contour cells (least squares: a staircase edge gives its true
    slope).  A face is a run at least :data:`FACE_LENGTH` long and 1.25 times
    the longest chord within a cell of a circle of the target's radius (a
    round contour has none); the faces vote, by length, for their normal's
    direction (modulo a half turn, 1-degree bins, smoothed over 3); each peak
    holding at least ``share`` of the voted length is a face direction
    ``alpha`` (the length-weighted mean of its faces' normals), the strongest
    ``axes`` of them giving ``alpha`` and ``alpha + pi`` (the palm on either
    side).

    Parameters
    ----------
    target : (H, W) bool array
        The target's cells.
    axes : int
        The most face directions.
    share : float
        The least share of the voted length a face direction holds.

    Returns
    -------
    (M,) float array
        Orientations ``theta`` (radians, wrapped to ``[-pi, pi)``, sorted), ``M`` even.
    """
    rows, cols = np.nonzero(target)
    if len(rows) == 0 or axes < 1:
        return np.zeros(0)
    radius = float(np.hypot(cols - cols.mean(), rows - rows.mean()).max()) + 1.0
    normals, lengths = _face_runs(target, max(FACE_LENGTH, 2.5 * math.sqrt(2 * radius)))
    if len(normals) == 0:
        return np.zeros(0)
    bins = np.floor(normals / math.pi * 180).astype(int) % 180
    votes = np.bincount(bins, lengths, minlength=180)
    smooth = votes + np.roll(votes, 1) + np.roll(votes, -1)
    peaks = np.flatnonzero((smooth >= np.roll(smooth, 1)) & (smooth > np.roll(smooth, -1)))
    peaks = peaks[smooth[peaks] >= share * lengths.sum()]
    out: list[float] = []
    for b in peaks[np.argsort(-smooth[peaks], kind="stable")][:axes]:
        near = np.abs((bins - b + 90) % 180 - 90) <= 1  # the runs of the peak's 3 bins
        doubled = 2 * normals[near]  # directions modulo a half turn: a mean of doubled angles
        alpha = 0.5 * math.atan2(
            float(np.sum(lengths[near] * np.sin(doubled))), float(np.sum(lengths[near] * np.cos(doubled)))
        )
        out += [float(wrap(alpha)), float(wrap(alpha + math.pi))]
    return np.sort(np.asarray(out))


def _face_runs(target: np.ndarray, shortest: float) -> tuple[np.ndarray, np.ndarray]:
    """The normal directions (radians, modulo a half turn) and lengths of the straight runs
    of the target's contours at least ``shortest`` long."""
    img = np.ascontiguousarray(target, dtype=np.uint8)
    contours, _ = cv2.findContours(img, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    normals, lengths = [], []
    for contour in contours:
        pts = contour[:, 0, :].astype(float)
        if len(pts) < 4:
            continue
        cut = _indices_on(pts, cv2.approxPolyDP(contour, 1.0, True)[:, 0, :])
        runs = [_run(pts, a, b) for a, b in zip(cut, cut[1:] + cut[:1])]
        i = 0
        while len(runs) > 1 and i < len(runs):
            j = (i + 1) % len(runs)
            merged = _run(pts, runs[i][0], runs[j][1])
            apart = 0.5 * abs(float(wrap(2 * (runs[i][2] - runs[j][2]))))  # directions: modulo pi
            if apart < FACE_MERGE and merged[4] <= 1.0:
                runs[i] = merged  # one straight edge cut in two: fit it whole
                del runs[j]
                i = max(0, i - 1) if j > i else i - 1
            else:
                i += 1
        for _, _, direction, length, _ in runs:
            if length >= shortest:
                normals.append((direction + math.pi / 2) % math.pi)
                lengths.append(length)
    return np.asarray(normals, float), np.asarray(lengths, float)


def _run(pts: np.ndarray, a: int, b: int) -> tuple[int, int, float, float, float]:
    """``(a, b, direction, length, deviation)`` of the run of the closed contour ``pts`` from
    index ``a`` to ``b``: its direction fitted (least squares) to its cells but the corner
    ones, and their largest distance from that line."""
    run = pts[a : b + 1] if b > a else np.vstack([pts[a:], pts[: b + 1]])
    length = float(np.hypot(*(run[-1] - run[0])))
    inner = run[1:-1] if len(run) >= 6 else run
    dx, dy = (inner - inner.mean(axis=0)).T
    direction = 0.5 * math.atan2(2 * float(dx @ dy), float(dx @ dx - dy @ dy))
    deviation = float(np.abs(dy * math.cos(direction) - dx * math.sin(direction)).max())
    return a, b, direction, length, deviation


def _indices_on(pts: np.ndarray, corners: np.ndarray) -> list[int]:
    """The indices in the closed contour ``pts`` of ``corners`` (points of it, in its order)."""
    out: list[int] = []
    at = 0
    for c in corners:
        hits = np.flatnonzero((pts == c).all(axis=1))
        after = hits[hits >= at]
        i = int(after[0] if len(after) else hits[0])
        out.append(i)
        at = i
    return out


class Slabs:
    """The target's cells seen from a few orientations' lines of grasp centres.

    Each line ``k`` (``v = vs[k]`` across the closing axis) of each orientation has a
    slab, the band ``v in [vs[k] + lo, vs[k] + hi]`` the fingers' inner faces span,
    made of whole ``spacing``-wide bins of ``v`` (its ends rounded out); along the
    closing axis the slab is cut in ``gap``-wide bins (at least a cell) holding the
    exact extremes of their cells' ``u``.  All orientations at once: (orientations,
    lines, bins) arrays.

    Parameters
    ----------
    u, v : (O, N) float arrays
        The target's cells along and across the closing axis of each orientation (cells).
    vs : (K,) float array
        The lines' ``v``, ``spacing`` apart, ascending.
    lo, hi : float
        The inner faces' extent along ``v`` (:attr:`omplgrasp.gripper.Gripper.face_extent`).
    spacing : float
        The lines' spacing (cells).
    gap : float
        The finger's thickness (cells): cells farther apart along ``u`` than this lie in
        different bins, and a finger fits between them.
    """

    def __init__(
        self, u: np.ndarray, v: np.ndarray, vs: np.ndarray, lo: float, hi: float, spacing: float, gap: float
    ):
        self.gap, self.width = float(gap), max(1.0, float(gap))
        self.m = max(1, math.ceil((hi - lo) / spacing - 1e-9))  # the bins of a slab
        jb = np.floor((v - (vs[0] + lo)) / spacing + 1e-9).astype(np.int64)
        self.u0 = math.floor(float(u.min()))
        ib = np.floor((u - self.u0) / self.width).astype(np.int64)
        ob = np.broadcast_to(np.arange(len(u))[:, None], u.shape)
        shape = (len(u), len(vs), int(ib.max()) + 1)
        inside = (jb >= 0) & (jb < len(vs))
        at = np.ravel_multi_index((ob[inside], jb[inside], ib[inside]), shape)  # 1-D: numpy's fast ufunc.at
        low, high = np.full(math.prod(shape), np.inf), np.full(math.prod(shape), -np.inf)
        np.minimum.at(low, at, u[inside])
        np.maximum.at(high, at, u[inside])
        self.low, self.high = low.reshape(shape), high.reshape(shape)
        self._count: np.ndarray | None = None

    def clusters(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The target's extents between the fingers: ``(orientation, line, u_min, u_max)`` of
        each cluster of a slab's cells whose gaps along ``u`` are at most ``gap`` (a finger
        does not fit between them); the extents are exact.

        Returns
        -------
        orientation, line : (M,) int arrays
        u_min, u_max : (M,) float arrays
        """
        from scipy import ndimage  # scipy.ndimage: when tight fits are enumerated

        m = self.m  # slab k: the bins k .. k + m - 1
        low = ndimage.minimum_filter1d(self.low, m, axis=1, mode="constant", cval=np.inf, origin=-(m // 2))
        high = ndimage.maximum_filter1d(self.high, m, axis=1, mode="constant", cval=-np.inf, origin=-(m // 2))
        o, line, col = np.nonzero(np.isfinite(low))  # row-major: by orientation, line, then along u
        a, b = low[o, line, col], high[o, line, col]
        new = np.ones(len(line), bool)
        new[1:] = (o[1:] != o[:-1]) | (line[1:] != line[:-1]) | (a[1:] - b[:-1] > self.gap)
        first = np.flatnonzero(new)
        last = np.append(first[1:] - 1, len(line) - 1)
        return o[first], line[first], a[first], b[last]

    def holds(self, o: int, us: np.ndarray, d: float) -> np.ndarray:
        """Whether the gap of a pre-grasp (opening ``d``) at each of ``us`` on each line of
        orientation ``o`` may hold a target cell: one lies within a cell of the gap (along
        ``u``, and beyond the slab's ends along ``v``); where none does, its closing meets nothing.

        Parameters
        ----------
        o : int
            The orientation.
        us : (J,) float array
            The pre-grasps' centres along ``u`` (the origin of the cells' ``u``).
        d : float
            Their opening (cells).

        Returns
        -------
        (K, J) bool array
        """
        if self._count is None:
            from scipy import ndimage  # scipy.ndimage: when empty gaps are passed by

            size = self.m + 2  # slab k and a bin beyond each end: the bins k - 1 .. k + m
            occupied = np.isfinite(self.low).astype(np.uint8)
            occupied = ndimage.maximum_filter1d(
                occupied, size, axis=1, mode="constant", cval=0, origin=1 - size // 2
            )
            self._count = np.concatenate(
                [np.zeros(occupied.shape[:2] + (1,), np.int32), np.cumsum(occupied, axis=2, dtype=np.int32)],
                axis=2,
            )
        count = self._count[o]
        n = count.shape[1] - 1
        a = np.clip(np.floor((us - d / 2 - 1 - self.u0) / self.width).astype(np.int64), 0, n)
        b = np.clip(np.floor((us + d / 2 + 1 - self.u0) / self.width).astype(np.int64) + 1, 0, n)
        return count[:, b] - count[:, a] > 0
