import math

import numpy as np
import pytest
import shapely

from omplgrasp.collision import Footprint, GridCollider
from omplgrasp.errors import GripperError
from omplgrasp.gripper import Gripper
from omplgrasp.scene import Scene


def to_image(q, u, v):
    x, y, theta, _ = q
    return (x + u * math.cos(theta) - v * math.sin(theta), y + u * math.sin(theta) + v * math.cos(theta))


@pytest.mark.parametrize("theta", [0.0, math.pi / 6, math.pi / 2, 2.0, -2.7])
def test_polygons_follow_the_gripper_frame(gripper, theta):
    q = (50.0, 40.0, theta, 20.0)
    f1, f2, palm = gripper.polygons(q)
    L, t, P, M = 30, 6, 8, 60
    expected_f1 = [
        to_image(q, u, v) for u, v in [(-10 - t, -L / 2), (-10 - t, L / 2), (-10, L / 2), (-10, -L / 2)]
    ]
    expected_f2 = [
        to_image(q, u, v) for u, v in [(10, -L / 2), (10 + t, -L / 2), (10 + t, L / 2), (10, L / 2)]
    ]
    expected_palm = [
        to_image(q, u, v)
        for u, v in [
            (-M / 2 - t, -L / 2 - P),
            (M / 2 + t, -L / 2 - P),
            (M / 2 + t, -L / 2),
            (-M / 2 - t, -L / 2),
        ]
    ]
    for got, want in [(f1, expected_f1), (f2, expected_f2), (palm, expected_palm)]:
        assert shapely.Polygon(got).symmetric_difference(shapely.Polygon(want)).area < 1e-9


def test_theta_zero_axes(gripper):
    # theta = 0: u is +x (finger 2 to the right), v is +y (fingertips down).
    f1, f2, palm = gripper.polygons((50, 50, 0.0, 20))
    assert f2[:, 0].min() == pytest.approx(60) and f1[:, 0].max() == pytest.approx(40)
    assert palm[:, 1].max() == pytest.approx(35) and f2[:, 1].max() == pytest.approx(65)


def test_rasterisation_agrees_with_shapely(gripper, rng):
    xs, ys = np.meshgrid(np.arange(-20, 160), np.arange(-20, 160))
    for _ in range(100):
        q = (rng.uniform(50, 90), rng.uniform(50, 90), rng.uniform(-math.pi, math.pi), rng.uniform(0, 60))
        cells = gripper.footprint_cells(q)
        inside = shapely.intersects_xy(gripper.shapely_footprint(q), xs, ys)
        ref = np.stack([xs[inside], ys[inside]], 1)
        ref = ref[np.lexsort((ref[:, 1], ref[:, 0]))]
        np.testing.assert_array_equal(cells, ref)


def test_custom_non_convex_finger_rasterises_like_shapely(rng):
    # An L-shaped finger: inner face on s = 0, a hook at the tip.
    finger = ((0, -15), (5, -15), (5, 10), (9, 10), (9, 15), (0, 15))
    g = Gripper(30, 5, 6, 0, 40, finger_polygon=finger)
    xs, ys = np.meshgrid(np.arange(0, 140), np.arange(0, 140))
    for _ in range(30):
        q = (rng.uniform(60, 80), rng.uniform(60, 80), rng.uniform(-3, 3), rng.uniform(0, 40))
        inside = shapely.intersects_xy(g.shapely_footprint(q), xs, ys)
        ref = np.stack([xs[inside], ys[inside]], 1)
        ref = ref[np.lexsort((ref[:, 1], ref[:, 0]))]
        np.testing.assert_array_equal(g.footprint_cells(q), ref)


def test_collision_codes_agree_with_cells(gripper, rng):
    target = shapely.Point(60, 60).buffer(15)
    obstacles = [shapely.box(10, 10, 30, 25), shapely.Point(100, 90).buffer(10)]
    scene = Scene.from_polygons(target, obstacles, shape=(120, 130))
    coll = GridCollider(scene, gripper)
    qs = np.column_stack(
        [
            rng.uniform(0, 130, 400),
            rng.uniform(0, 120, 400),
            rng.uniform(-3.2, 3.2, 400),
            rng.uniform(0, 60, 400),
        ]
    )
    codes = coll.codes(qs, early=False)
    for q, code in zip(qs, codes):
        cells = gripper.footprint_cells(q)
        x, y = cells[:, 0], cells[:, 1]
        if (x < 0).any() or (y < 0).any() or (x >= 130).any() or (y >= 120).any():
            want = Footprint.OUT_OF_BOUNDS
        elif scene.obstacles[y, x].any():
            want = Footprint.HITS_OBSTACLE
        elif scene.target[y, x].any():
            want = Footprint.HITS_TARGET
        else:
            want = Footprint.FREE
        assert code == want
    assert set(codes) == {0, 1, 2, 3}


def test_control_points(gripper):
    pts = gripper.control_points((50, 50, 0.0, 20))
    assert len(pts) == 12
    np.testing.assert_allclose(pts[:5, 0], 40.5)  # half a cell in front of finger 1's face
    np.testing.assert_allclose(pts[5:10, 0], 59.5)
    np.testing.assert_allclose(pts[:5, 1], np.linspace(35, 65, 5))
    np.testing.assert_allclose(pts[10:], [[37, 65.5], [63, 65.5]])  # just past the fingertips


@pytest.mark.parametrize(
    "kwargs, key",
    [
        (dict(finger_length=-1), "finger_length"),
        (dict(finger_thickness=0), "finger_thickness"),
        (dict(max_opening=-3), "max_opening"),
        (dict(min_opening=-1), "min_opening"),
        (dict(finger_polygon=((0, 0), (1, 1))), "finger_polygon"),
        (dict(finger_polygon=((1, -5), (4, -5), (4, 5), (1, 5))), "finger_polygon"),
    ],
)
def test_bad_gripper(kwargs, key):
    base = dict(finger_length=30, finger_thickness=6, palm_thickness=8, min_opening=0, max_opening=60)
    base.update(kwargs)
    with pytest.raises(GripperError, match=key):
        Gripper(**base)


GRIPPERS = {
    "default": lambda g: g,
    "l_finger": lambda g: Gripper(
        30, 5, 6, 0, 40, finger_polygon=((0, -15), (5, -15), (5, 10), (9, 10), (9, 15), (0, 15))
    ),
    "thin": lambda g: Gripper(20, 1.2, 0, 2, 30),
}


@pytest.mark.parametrize("kind", sorted(GRIPPERS))
def test_probes_lie_on_footprint_cells(gripper, rng, kind):
    """Each probe's nearest cell is a footprint cell, at any pose and opening."""
    g = GRIPPERS[kind](gripper)
    probes = g.probes
    assert probes.shape[0] == 3
    if kind == "thin":
        assert probes.shape[1] == 0  # fingers 1.2 cells thick: none fits; the palm's do
    else:
        assert probes.shape[1] >= 4
    for _ in range(60):
        q = (
            rng.uniform(60, 80),
            rng.uniform(60, 80),
            rng.uniform(-3.2, 3.2),
            rng.uniform(g.min_opening, g.max_opening),
        )
        cells = {tuple(c) for c in g.footprint_cells(q)}
        x, y, theta, d = q
        c, s = math.cos(theta), math.sin(theta)
        for u0, sg, v in probes.T:
            u = u0 + sg * d / 2
            cell = (math.floor(x + u * c - v * s + 0.5), math.floor(y + u * s + v * c + 0.5))
            assert cell in cells, (q, (u0, sg, v))


@pytest.mark.parametrize("kind", sorted(GRIPPERS))
def test_batch_codes_with_probes_tell_free_poses_as_the_full_test(gripper, rng, kind):
    """The batch test looks at the probes first (early): it finds the same free
    poses as the full footprint test, and a hit only where the full test hits."""
    g = GRIPPERS[kind](gripper)
    target = shapely.Point(110, 100).buffer(18)
    obstacles = [
        shapely.box(30, 30, 50, 45),
        shapely.Point(160, 150).buffer(10),
        shapely.box(120, 25, 124, 70),
    ]
    scene = Scene.from_polygons(target, obstacles, shape=(200, 220))
    coll = GridCollider(scene, g)
    qs = np.column_stack(
        [
            rng.uniform(0, 130, 1500),
            rng.uniform(0, 120, 1500),
            rng.uniform(-3.2, 3.2, 1500),
            rng.uniform(0, 45, 1500),
        ]
    )
    early = coll.codes(qs, early=True)
    full = coll.codes(qs, early=False)
    np.testing.assert_array_equal(early == 0, full == 0)
    assert (full == 0).sum() > 100 and (full != 0).sum() > 500


def test_placed_templates_are_the_compiled_placement_bit_for_bit(rng):
    """``Templates.place`` (numpy) computes what the kernels' ``raster.place`` does, to the bit."""
    from omplgrasp import raster

    g = Gripper(finger_length=30, finger_thickness=5, palm_thickness=6, min_opening=0, max_opening=40)
    for t in (g.templates, g.outline_templates, g.contact_bands, g.gap):
        for q in rng.uniform([-50, -50, -7, 0], [150, 150, 7, 40], (50, 4)):
            for p, pts in enumerate(t.place(q)):
                out = np.empty_like(pts)
                assert raster.place(t, p, *map(float, q), out) == len(pts)
                assert out.tobytes() == pts.tobytes()
