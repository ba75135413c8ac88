"""Footprint parts thinner than a cell, and tips sharper than a right angle.

The grid covers the cells whose centres a part holds; a part thinner than a
cell could pass between the centres into an object.  The grid therefore tests
such parts widened (:data:`omplgrasp.gripper.MIN_PART_WIDTH`), away from the
gap between the fingers and the palm away from the fingers, while FCL and the
pictures keep the real shape.  Checked here against FCL on the real shape, with
the one-cell allowance of the grid's rounding (:func:`support.fcl_with_band`).
"""

from __future__ import annotations

import math
import os
from types import SimpleNamespace

import numpy as np
import pytest
import shapely
import shapely.affinity
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support import fcl_with_band

from omplgrasp.collision import GridCollider
from omplgrasp.footparts import MIN_PART_WIDTH
from omplgrasp.gripper import Gripper
from omplgrasp.scene import Scene

SHAPE = (64, 64)


def _widths(ring: np.ndarray) -> float:
    """The least width of a convex polygon (its (n, 2) vertices)."""
    out = math.inf
    for a, b in zip(ring, np.roll(ring, -1, axis=0)):
        e = b - a
        if np.hypot(*e) > 1e-12:
            m = np.array([-e[1], e[0]]) / np.hypot(*e)
            out = min(out, float(np.ptp((ring - a) @ m)))
    return out


def _parts(templates, sign: float | None = None) -> list[np.ndarray]:
    rings = []
    for p in range(len(templates.nv)):
        n = int(templates.nv[p])
        if sign is None or templates.sg[p, 0] == sign:
            rings.append(np.column_stack([templates.u0[p, :n], templates.v[p, :n]]))
    return rings


# -- the widened parts -------------------------------------------------------------------------


@pytest.mark.parametrize("t", [1.5, 2.0, 6.0])
def test_parts_a_cell_wide_or_more_are_tested_as_they_are(t):
    g = Gripper(finger_length=20, finger_thickness=t, palm_thickness=t, min_opening=0, max_opening=30)
    for grid, exact in zip(_parts(g.templates), _parts(g.parts)):
        assert np.array_equal(grid, exact)


THIN = [
    dict(finger_length=14, finger_thickness=0.5, palm_thickness=0.5, min_opening=0, max_opening=12),
    dict(finger_length=0.6, finger_thickness=0.4, palm_thickness=0.0, min_opening=0, max_opening=12),
    # a tapered finger: its tip is sharper than a right angle
    dict(
        finger_length=14,
        finger_thickness=2,
        palm_thickness=2,
        min_opening=0,
        max_opening=12,
        finger_polygon=[[0, -7], [3, -7], [0.2, 7], [0, 7]],
    ),
    # a hook: a thin bar across the fingertip, and a thin shank
    dict(
        finger_length=14,
        finger_thickness=2,
        palm_thickness=0,
        min_opening=0,
        max_opening=12,
        finger_polygon=[[0, -7], [0.6, -7], [0.6, 6.5], [3, 6.5], [3, 7], [0, 7]],
    ),
]


@pytest.mark.parametrize("sizes", THIN, ids=["thin-rectangles", "tiny-finger", "taper", "hook"])
def test_thin_parts_are_tested_widened_never_into_the_gap(sizes):
    g = Gripper(**sizes)
    grid = [shapely.Polygon(r) for r in _parts(g.templates)]
    real = shapely.union_all([shapely.Polygon(r) for r in _parts(g.parts)])
    assert shapely.union_all(grid).buffer(1e-9).contains(real)
    assert min(_widths(r) for r in _parts(g.templates)) >= MIN_PART_WIDTH - 1e-9
    # finger 2 (sg +1) stays at u0 >= 0 and finger 1 at u0 <= 0: the inner faces do not move
    assert min(r[:, 0].min() for r in _parts(g.templates, 1.0)) >= -1e-12
    assert max(r[:, 0].max() for r in _parts(g.templates, -1.0)) <= 1e-12
    if g.has_palm:  # the palm does not grow into the gap
        palm = _parts(g.templates, 0.0)
        assert max(r[:, 1].max() for r in palm) <= g._palm_box()[3] + 1e-12  # noqa: SLF001
    assert g.radius >= Gripper(**sizes).radius


def test_the_real_shape_is_drawn_and_reported():
    g = Gripper(**THIN[0])
    f1, f2, palm = g.polygons((30.0, 30.0, 0.0, 4.0))
    assert np.ptp(f2[:, 0]) == pytest.approx(0.5)
    assert np.ptp(palm[:, 1]) == pytest.approx(0.5)
    assert g.as_dict()["finger_thickness"] == 0.5


# -- grid free means FCL free, for thin fingers, palms and tips ---------------------------------


@st.composite
def thin_grippers(draw):
    t = draw(st.floats(0.2, 1.6))
    length = draw(st.floats(0.5, 16.0))
    palm = draw(st.sampled_from([0.0, draw(st.floats(0.2, 2.0))]))
    opening = draw(st.floats(2.0, 14.0))
    kind = draw(st.sampled_from(["rectangle", "taper", "hook"]))
    poly = None
    if kind == "taper":
        tip = draw(st.floats(0.0, 0.5))
        poly = [[0, -length / 2], [t + 1, -length / 2], [tip, length / 2], [0, length / 2]]
    elif kind == "hook":
        bar = draw(st.floats(0.2, 1.0))
        poly = [
            [0, -length / 2],
            [t, -length / 2],
            [t, length / 2 - bar],
            [t + 2, length / 2 - bar],
            [t + 2, length / 2],
            [0, length / 2],
        ]
    return Gripper(
        finger_length=length,
        finger_thickness=t,
        palm_thickness=palm,
        min_opening=0,
        max_opening=opening,
        finger_polygon=poly,
    )


@st.composite
def clutter(draw):
    boxes = []
    for _ in range(draw(st.integers(1, 4))):
        x, y = draw(st.floats(8, 50)), draw(st.floats(8, 50))
        w, h = draw(st.floats(2.0, 10)), draw(st.floats(2.0, 10))
        a = draw(st.floats(0, 90))
        boxes.append(shapely.affinity.rotate(shapely.box(x, y, x + w, y + h), a))
    return boxes


#: examples of the property, seeded (the same on every run); to hunt, THIN_EXAMPLES=3000 and
#: THIN_SEEDED=0 draw many new ones
EXAMPLES = int(os.environ.get("THIN_EXAMPLES", 40))
SEEDED = os.environ.get("THIN_SEEDED", "1") != "0"


@settings(
    max_examples=EXAMPLES,
    derandomize=SEEDED,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(gripper=thin_grippers(), objects=clutter(), seed=st.integers(0, 2**31))
def test_grid_free_poses_of_thin_parts_are_free_for_fcl(gripper, objects, seed):
    scene = Scene.from_polygons(objects[0], objects[1:], shape=SHAPE)
    collider = GridCollider(scene, gripper)
    fcl = fcl_with_band(SimpleNamespace(scene=scene, gripper=gripper))
    rng = np.random.default_rng(seed)
    qs = np.column_stack(
        [
            rng.uniform(10, 54, 600),
            rng.uniform(10, 54, 600),
            rng.uniform(-math.pi, math.pi, 600),
            rng.uniform(0, gripper.max_opening, 600),
        ]
    )
    free = qs[collider.codes(qs, early=True) == 0]
    bad = [tuple(q) for q in free if not fcl.is_free((q[0] + 1.0, q[1] + 1.0, q[2], q[3]))]
    assert bad == []
