"""Synthesise the example "camera images" of ``examples/data/``.

Three small 8-bit gray PNGs of planar scenes, like the paper's figures:

* ``fig2_object.png`` (240x240): one non-convex object alone (Fig. 2);
* ``fig3_pegs.png`` (320x320): a peg in the middle of other pegs and of the
  holes of a board (Fig. 3);
* ``fig4_object.png`` (260x260): a wrench among a few small parts, bright on
  a dark cloth (Fig. 4).

Each scene is a list of polygons (image coordinates: ``x`` = column, ``y`` =
row, origin at the top-left pixel's centre) painted on a table, seen through
a simple camera model: antialiased edges (4x supersampling), a faint cast
shadow, uneven lighting (a linear gradient and a radial vignette), a little
optical blur, Gaussian sensor noise and a few specks of dust and hot pixels.
Everything is seeded, so the script writes the same pixels every time::

    python examples/make_scenes.py [--out examples/data]

The imperfections are strong enough that a plain Otsu threshold of the raw
image misses objects of ``fig2`` and ``fig3`` (the lighting is too uneven) and
mild enough that ``Scene.from_image(path, **SPECS[name].from_image_kwargs())``
(``background="flatten"``, ``polarity`` dark or bright, the default Otsu
threshold, 3-cell opening and closing, ``min_area=20``, hole filling) finds
every object.  The recommended options, collision-free gripper starts and
waypoints of a collision-free motion from each start to a pre-grasp are in
``SPECS`` and in ``examples/data/README.md``.
"""

from __future__ import annotations

import argparse
import math
import os
from dataclasses import dataclass, field

import cv2
import numpy as np
import shapely
from shapely import affinity
from shapely.geometry.base import BaseGeometry

__all__ = ["Part", "SceneSpec", "SPECS", "intended_masks", "render", "segment_samples", "write_all"]

#: Supersampling factor of the polygon rasteriser (antialiased edges).
SUPER = 4
#: Fixed-point bits of cv2.fillPoly vertex coordinates.
_SHIFT = 4
#: PNG encoding: the "average" filter and Huffman-only coding suit noisy images best
#: (about 10 % smaller than the defaults).
PNG_PARAMS = [
    cv2.IMWRITE_PNG_COMPRESSION,
    9,
    cv2.IMWRITE_PNG_STRATEGY,
    cv2.IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY,
    cv2.IMWRITE_PNG_FILTER,
    cv2.IMWRITE_PNG_FILTER_AVG,
]


@dataclass(frozen=True)
class Part:
    """One object on the table.

    ``geometry`` is a shapely polygon in image coordinates (pixels);
    ``role`` is ``"target"`` or ``"obstacle"``; ``albedo`` its reflectance
    relative to full scale (the table has its own); ``tint`` a relative
    brightness change across the part (shading of a 3-D body) along
    ``tint_dir`` (radians).
    """

    geometry: BaseGeometry
    role: str = "obstacle"
    albedo: float = 0.3
    tint: float = 0.06
    tint_dir: float = 0.7


@dataclass(frozen=True)
class SceneSpec:
    """A synthetic scene, its camera and its documented use."""

    name: str
    size: tuple[int, int]  # (W, H)
    seed: int
    parts: tuple[Part, ...]
    table_albedo: float = 0.8
    exposure: float = 255.0
    gradient: tuple[float, float] = (0.16, 0.08)  # relative light change across x, y
    vignette: float = 0.28  # relative fall-off at the corners
    blur_sigma: float = 0.8
    noise_sigma: float = 2.5
    shadow: tuple[float, float, float, float] = (2.0, 3.0, 2.5, 0.12)  # dx, dy, sigma, strength
    specks: int = 14
    hot_pixels: int = 10
    segmentation: dict = field(default_factory=dict)  # Scene.from_image / scene.segmentation options
    select: str | dict = "center"  # Scene.from_image(select=...) / scene.target
    starts: dict = field(default_factory=dict)  # name -> (x, y, theta, d), collision-free
    paths: dict = field(default_factory=dict)  # start name -> collision-free waypoints to a pre-grasp
    description: str = ""

    def from_image_kwargs(self) -> dict:
        """Keyword arguments of ``Scene.from_image`` that segment this image correctly."""
        return dict(self.segmentation, select=self.select)

    @property
    def n_objects(self) -> int:
        return len(self.parts)

    @property
    def target(self) -> BaseGeometry:
        (t,) = [p.geometry for p in self.parts if p.role == "target"]
        return t


# -- shapes ------------------------------------------------------------------
def rounded_rect(cx, cy, w, h, angle_deg, r=4.0) -> BaseGeometry:
    """A ``w`` x ``h`` rectangle with corner radius ``r``, centred, rotated."""
    core = shapely.box(cx - w / 2 + r, cy - h / 2 + r, cx + w / 2 - r, cy + h / 2 - r)
    shape = (
        core.buffer(r, quad_segs=6) if r > 0 else shapely.box(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)
    )
    return affinity.rotate(shape, angle_deg, origin=(cx, cy))


def square_outline(cx, cy, side, width, angle_deg=0.0) -> BaseGeometry:
    """The dark rim of a square hole in a board (a closed outline)."""
    outer = shapely.box(cx - side / 2, cy - side / 2, cx + side / 2, cy + side / 2)
    inner = outer.buffer(-width, join_style="mitre")
    return affinity.rotate(outer.difference(inner), angle_deg, origin=(cx, cy))


def ring(cx, cy, r_out, width) -> BaseGeometry:
    """The dark rim of a round hole."""
    return (
        shapely.Point(cx, cy)
        .buffer(r_out, quad_segs=16)
        .difference(shapely.Point(cx, cy).buffer(r_out - width, quad_segs=16))
    )


def _fig2_object() -> BaseGeometry:
    """A chunky asymmetric boomerang with a stub on its apex.

    The stub (the part nearest the centre of mass that a gripper can reach)
    has a straight left side with a notch and a right side with a shallow
    ridge (a convex vertex) opposite the notch: the stable grasp there has one
    finger on the two lips of the notch and the other on the ridge vertex.
    Its faces are not parallel, and a point contact model finds nothing
    opposite the ridge vertex (the notch), yet the contact areas' projections
    overlap.
    """
    return shapely.Polygon(
        [
            (102, 38),
            (136, 38),  # stub end
            (143, 56),  # ridge vertex (right side of the stub)
            (138, 80),  # stub base, right
            (196, 112),
            (184, 150),  # right arm, slanted end
            (132, 124),  # concave elbow
            (84, 178),
            (50, 150),  # left arm end
            (102, 84),  # stub base, left
            (102, 62),
            (109, 62),
            (109, 52),
            (102, 52),  # notch in the stub's left side
        ]
    )


def _wrench() -> BaseGeometry:
    """An open-end wrench: a long tapered handle, a jawed head, a rounded tail."""
    handle = shapely.Polygon([(-62, -9), (40, -11), (40, 11), (-62, 9)])
    tail = shapely.Point(-62, 0).buffer(12, quad_segs=12)
    head = shapely.Point(58, 0).buffer(24, quad_segs=16)
    jaw = shapely.box(58, -9, 90, 9).union(shapely.Point(58, 0).buffer(9, quad_segs=12))
    jaw = affinity.rotate(jaw, 15, origin=(58, 0))
    shape = handle.union(tail).union(head).difference(jaw)
    return affinity.translate(affinity.rotate(shape, -32, origin=(0, 0)), 124, 136)


# -- the scenes ----------------------------------------------------------------
_SEG = {"background": "flatten", "polarity": "dark", "kernel": 3, "min_area": 20, "fill_holes": True}
_OPEN = 60.0  # start with the fingers wide open

FIG2 = SceneSpec(
    name="fig2_object.png",
    size=(240, 240),
    seed=20020,
    parts=(Part(_fig2_object(), "target", albedo=0.28, tint=0.08, tint_dir=2.2),),
    segmentation=dict(_SEG),
    starts={"beside": (190.0, 60.0, 1.571, _OPEN)},
    paths={
        "beside": (
            (190.0, 60.0, 1.571, 60.0),
            (136.0, 46.0, 0.785, 60.0),
            (119.13, 48.93, 6.11, 60.0),
        ),
    },
    description="one non-convex object alone (paper Fig. 2): a chunky boomerang with a notched, ridged stub",
)

_PEG = dict(albedo=0.26, tint=0.10)
FIG3 = SceneSpec(
    name="fig3_pegs.png",
    size=(320, 320),
    seed=20030,
    noise_sigma=2.0,
    parts=(
        Part(rounded_rect(160, 160, 20, 40, 45), "target", **_PEG, tint_dir=0.4),
        # pegs around it, leaving a lane from the top-left corner
        Part(rounded_rect(234, 162, 20, 40, 10), **_PEG, tint_dir=0.9),
        Part(rounded_rect(202, 226, 20, 40, -35), **_PEG, tint_dir=1.3),
        Part(rounded_rect(134, 232, 20, 40, 80), **_PEG, tint_dir=2.0),
        Part(rounded_rect(88, 186, 20, 40, 20), **_PEG, tint_dir=0.2),
        Part(rounded_rect(186, 90, 20, 40, 100), **_PEG, tint_dir=1.7),
        Part(rounded_rect(238, 96, 20, 40, 40), **_PEG, tint_dir=2.6),
        Part(rounded_rect(104, 56, 20, 40, 75), **_PEG, tint_dir=0.5),
        Part(rounded_rect(64, 268, 20, 40, 60), **_PEG, tint_dir=1.1),
        # holes of the board: square and round rims
        Part(square_outline(272, 270, 30, 4, 10), albedo=0.22, tint=0.04),
        Part(square_outline(42, 124, 28, 4), albedo=0.22, tint=0.04),
        Part(ring(282, 30, 16, 4), albedo=0.22, tint=0.04),
        Part(ring(196, 292, 14, 4), albedo=0.22, tint=0.04),
    ),
    segmentation=dict(_SEG),
    starts={
        "over the peg": (160.0, 160.0, -0.785, _OPEN),
        "far away": (45.0, 45.0, 0.0, _OPEN),
        "other": (200.0, 40.0, 0.0, _OPEN),
    },
    paths={
        "over the peg": (
            (160.0, 160.0, -0.785, 60.0),
            (155.47, 165.37, 5.41, 60.0),
        ),
        "far away": (
            (45.0, 45.0, 0.0, 60.0),
            (46.0, 88.0, 0.0, 60.0),
            (60.0, 100.0, 0.196, 60.0),
            (116.0, 100.0, 0.196, 60.0),
            (155.47, 165.37, 5.41, 60.0),
        ),
        "other": (
            (200.0, 40.0, 0.0, 60.0),
            (166.0, 72.0, 5.89, 60.0),
            (142.0, 80.0, 5.498, 40.0),
            (142.0, 82.0, 5.498, 20.0),
            (142.0, 98.0, 5.498, 20.0),
            (150.0, 138.0, 5.498, 60.0),
            (155.47, 165.37, 5.41, 60.0),
        ),
    },
    description="a peg among eight other pegs and four holes of a board (paper Fig. 3)",
)

FIG4 = SceneSpec(
    name="fig4_object.png",
    size=(260, 260),
    seed=20040,
    parts=(
        Part(_wrench(), "target", albedo=0.78, tint=0.12, tint_dir=0.3),
        Part(shapely.Point(58, 64).buffer(13, quad_segs=12), albedo=0.72, tint=0.10),  # washer-like disc
        Part(rounded_rect(206, 70, 16, 30, 30, r=3), albedo=0.75, tint=0.08),  # a small block
        Part(rounded_rect(64, 212, 34, 12, -15, r=3), albedo=0.70, tint=0.08),  # a bolt-ish bar
    ),
    table_albedo=0.2,
    gradient=(0.20, -0.10),
    vignette=0.30,
    noise_sigma=2.0,
    segmentation=dict(_SEG, polarity="bright"),
    starts={"start": (220.0, 30.0, 0.0, _OPEN)},
    paths={
        "start": (
            (220.0, 30.0, 0.0, 60.0),
            (162.0, 36.0, 0.1, 60.0),
            (114.0, 90.0, -0.69, 48.0),
            (46.0, 140.0, -0.69, 60.0),
            (55.26, 163.61, -1.28, 27.37),
        ),
    },
    description='"another kind of object" (paper Fig. 4): a wrench on a dark cloth with three small parts',
)

SPECS: dict[str, SceneSpec] = {s.name: s for s in (FIG2, FIG3, FIG4)}


def segment_samples(a, b, step: float = 0.25, reach: float = 45.0) -> np.ndarray:
    """Configurations along the straight motion ``a -> b`` as an (N, 4) array.

    ``x``, ``y`` and ``d`` change linearly, ``theta`` the shorter way round;
    consecutive samples move no footprint point (within ``reach`` cells of the
    grasp centre) more than about ``step`` cells.  The ``paths`` of a spec
    are collision-free at these samples.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    dth = (b[2] - a[2] + math.pi) % (2 * math.pi) - math.pi
    length = max(abs(b[0] - a[0]), abs(b[1] - a[1]), abs(dth) * reach, abs(b[3] - a[3]))
    s = np.linspace(0.0, 1.0, max(2, int(math.ceil(length / step)) + 1))[:, None]
    qs = a + s * (b - a)
    qs[:, 2] = a[2] + s[:, 0] * dth
    return qs


# -- the camera ----------------------------------------------------------------
def _coverage(geom: BaseGeometry, w: int, h: int) -> np.ndarray:
    """Fraction of each pixel covered by ``geom`` (4x4 supersampling)."""
    hi = np.zeros((h * SUPER, w * SUPER), np.uint8)
    offset = (SUPER - 1) / 2  # pixel centre x maps to SUPER * x + offset in the fine grid

    def ring_pts(coords):
        pts = (np.asarray(coords)[:, :2] * SUPER + offset) * (1 << _SHIFT)
        return np.round(pts).astype(np.int32).reshape(-1, 1, 2)

    polys = list(getattr(geom, "geoms", [geom]))
    for poly in polys:
        cv2.fillPoly(hi, [ring_pts(poly.exterior.coords)], 255, cv2.LINE_8, _SHIFT)
        for interior in poly.interiors:
            cv2.fillPoly(hi, [ring_pts(interior.coords)], 0, cv2.LINE_8, _SHIFT)
    return hi.reshape(h, SUPER, w, SUPER).mean(axis=(1, 3)) / 255.0


def _gauss_kernel(sigma: float) -> np.ndarray:
    r = max(1, int(math.ceil(3 * sigma)))
    x = np.arange(-r, r + 1, dtype=np.float64)
    k = np.exp(-0.5 * (x / sigma) ** 2)
    return k / k.sum()


def _blur(img: np.ndarray, sigma: float) -> np.ndarray:
    """Separable Gaussian blur in plain numpy (edge-replicated borders)."""
    if sigma <= 0:
        return img
    k = _gauss_kernel(sigma)
    r = len(k) // 2
    out = img
    for axis in (0, 1):
        pad = [(0, 0), (0, 0)]
        pad[axis] = (r, r)
        p = np.pad(out, pad, mode="edge")
        n = out.shape[axis]
        acc = np.zeros_like(out)
        for i, kv in enumerate(k):
            acc += kv * (p[i : i + n, :] if axis == 0 else p[:, i : i + n])
        out = acc
    return out


def render(spec: SceneSpec) -> np.ndarray:
    """The gray uint8 image of a scene."""
    w, h = spec.size
    rng = np.random.default_rng(spec.seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    xn, yn = xx / (w - 1) - 0.5, yy / (h - 1) - 0.5

    # Table: a faint low-frequency texture.
    tex = _blur(rng.normal(0.0, 1.0, (h, w)), 6.0)
    tex /= max(1e-9, float(np.abs(tex).max()))
    reflect = spec.table_albedo * (1.0 + 0.02 * tex)

    covers = [_coverage(p.geometry, w, h) for p in spec.parts]
    union = np.clip(np.sum(covers, axis=0), 0.0, 1.0)

    # A soft shadow cast down and to the right of every part.
    dx, dy, s_sigma, s_strength = spec.shadow
    m = np.float64([[1, 0, dx], [0, 1, dy]])
    shifted = cv2.warpAffine(union, m, (w, h), flags=cv2.INTER_LINEAR, borderValue=0.0)
    reflect *= 1.0 - s_strength * _blur(shifted, s_sigma)

    for part, cov in zip(spec.parts, covers):
        cx, cy = part.geometry.centroid.x, part.geometry.centroid.y
        ux, uy = math.cos(part.tint_dir), math.sin(part.tint_dir)
        minx, miny, maxx, maxy = part.geometry.bounds
        span = max(1.0, max(maxx - minx, maxy - miny))
        along = ((xx - cx) * ux + (yy - cy) * uy) / span
        albedo = part.albedo * (1.0 + part.tint * np.clip(along, -0.5, 0.5) * 2.0)
        reflect = reflect * (1.0 - cov) + albedo * cov

    # Lighting: a linear gradient and a radial vignette.
    gx, gy = spec.gradient
    light = 1.0 + gx * xn + gy * yn - spec.vignette * 2.0 * (xn * xn + yn * yn)
    img = spec.exposure * reflect * light

    img = _blur(img, spec.blur_sigma)
    img = img + rng.normal(0.0, spec.noise_sigma, img.shape)

    # Dust specks (dark, 1-2 px) and hot pixels (bright, single).
    for _ in range(spec.specks):
        x, y = int(rng.integers(2, w - 3)), int(rng.integers(2, h - 3))
        size = int(rng.integers(1, 3))
        img[y : y + size, x : x + size] *= 0.55
    for _ in range(spec.hot_pixels):
        x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
        img[y, x] = 255.0
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def intended_masks(spec: SceneSpec) -> list[np.ndarray]:
    """Per part, the cells whose centres lie in its filled outline (holes filled)."""
    from omplgrasp.scene import rasterize

    w, h = spec.size
    out = []
    for p in spec.parts:
        g = p.geometry
        filled = shapely.Polygon(g.exterior) if isinstance(g, shapely.Polygon) else g
        out.append(rasterize(filled, (h, w)))
    return out


def write_all(out_dir: str | os.PathLike) -> list[str]:
    """Render every scene into ``out_dir``; returns the paths written."""
    os.makedirs(out_dir, exist_ok=True)
    paths = []
    for spec in SPECS.values():
        path = os.path.join(os.fspath(out_dir), spec.name)
        if not cv2.imwrite(path, render(spec), PNG_PARAMS):
            raise OSError(f"cannot write {path}")
        paths.append(path)
    return paths


def main(argv=None) -> int:
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--out", default=os.path.join(here, "data"), help="output folder (default: examples/data)"
    )
    args = ap.parse_args(argv)
    for path in write_all(args.out):
        print(f"{path}  {os.path.getsize(path)} bytes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
