import math

import pytest
import shapely
import shapely.affinity

from omplgrasp.candidates import enumerate_grasps
from omplgrasp.fields import focus_field
from omplgrasp.grasp import GraspChecker, Reason, check_grasp, close_fingers
from omplgrasp.gripper import Gripper
from omplgrasp.scene import Scene


def test_rectangle_gripped_across_is_stable(box_scene, gripper):
    # Paper Fig. 1b: the faces touch the rectangle's long sides, projections overlap.
    check = check_grasp(box_scene, gripper, (50, 54, 0.0, 21))
    assert check.stable and check.reason is None
    assert check.overlap == pytest.approx(29.5)  # target rows 40..69 under a face spanning 39..69
    (a1, b1), (a2, b2) = check.contacts
    assert a1[0] == pytest.approx(39.5) and a2[0] == pytest.approx(60.5)


def test_parallelogram_without_overlap_is_unstable():
    # Paper Fig. 1a: contact segments on the two parallel sides do not overlap.
    shape = shapely.Polygon([(30, 70), (40, 70), (70, 50), (60, 50)])
    scene = Scene.from_polygons(shape, shape=(120, 120))
    g = Gripper(finger_length=50, finger_thickness=6, palm_thickness=8, min_opening=0, max_opening=40)
    check = close_fingers(scene, g, (50, 60, math.pi / 2, 36))
    assert check.reason is Reason.NO_OVERLAP
    assert check.overlap < 0
    assert not check.stable and check.touching


def test_sheared_but_overlapping_parallelogram_is_stable():
    shape = shapely.Polygon([(30, 70), (60, 70), (70, 50), (40, 50)])
    scene = Scene.from_polygons(shape, shape=(120, 120))
    g = Gripper(finger_length=50, finger_thickness=6, palm_thickness=8, min_opening=0, max_opening=40)
    check = close_fingers(scene, g, (50, 60, math.pi / 2, 36))
    assert check.stable
    assert check.overlap == pytest.approx(21.0)  # x 40..60 shared by both edges


@pytest.mark.parametrize(
    "q, reason",
    [
        ((50, 54, 0.0, 10), Reason.COLLISION_TARGET),
        ((50, 54, 0.0, 40), Reason.NO_CONTACT_FINGER_1),
        ((44, 54, 0.0, 33), Reason.NO_CONTACT_FINGER_1),
        ((56, 54, 0.0, 33), Reason.NO_CONTACT_FINGER_2),
        ((3, 54, 0.0, 10), Reason.OUT_OF_BOUNDS),
    ],
)
def test_reasons(box_scene, gripper, q, reason):
    assert check_grasp(box_scene, gripper, q).reason is reason


def test_obstacle_collision_reason(gripper):
    scene = Scene.from_polygons(shapely.box(40, 40, 60, 69), [shapely.box(70, 50, 80, 60)], shape=(120, 120))
    assert check_grasp(scene, gripper, (50, 54, 0.0, 30)).reason is Reason.COLLISION_OBSTACLE


def test_close_fingers_recenters_onto_both_sides(box_scene, gripper):
    check = close_fingers(box_scene, gripper, (55, 54, 0.0, 50))
    assert check.stable
    assert check.q == pytest.approx((50, 54, 0.0, 21))


def test_close_fingers_symmetric_stops_at_first_contact(box_scene, gripper):
    check = close_fingers(box_scene, gripper, (55, 54, 0.0, 50), recenter=False)
    assert check.reason is Reason.NO_CONTACT_FINGER_2
    assert check.q == pytest.approx((55, 54, 0.0, 31))


def test_close_fingers_onto_an_obstacle_first(gripper):
    scene = Scene.from_polygons(shapely.box(40, 40, 50, 69), [shapely.box(56, 40, 58, 69)], shape=(120, 120))
    assert close_fingers(scene, gripper, (50, 54, 0.0, 40)).reason is Reason.COLLISION_OBSTACLE


def test_touching_is_not_collision(box_scene, gripper):
    checker = GraspChecker(box_scene, gripper)
    assert checker.collider.is_free((50, 54, 0.0, 21))
    assert not checker.collider.is_free((50, 54, 0.0, 20))


def test_enumeration_finds_only_verified_stable_grasps(box_scene, gripper):
    checker = GraspChecker(box_scene, gripper)
    vf = focus_field(box_scene.target, box_scene.obstacles, box_scene.focus_points)
    found = enumerate_grasps(checker, vf, orientations=12)
    assert found
    dists = [c.focus_distance for c in found]
    assert dists == sorted(dists)
    for cand in found:
        assert checker.check(cand.q).stable
        assert checker.collider.is_free(cand.pregrasp)
    # The box is 21 wide, 30 tall: the best grasp closes across the width.
    best = found[0]
    assert best.q[3] == pytest.approx(21, abs=1.5)


def test_enumeration_respects_obstacles(gripper):
    # Thin walls left and right of the box block grasps across its width;
    # grasps across its height remain.
    scene = Scene.from_polygons(
        shapely.box(40, 40, 59, 60),
        [shapely.box(35, 40, 36, 60), shapely.box(62, 40, 63, 60)],
        shape=(120, 120),
    )
    checker = GraspChecker(scene, gripper)
    vf = focus_field(scene.target, scene.obstacles, scene.focus_points)
    found = enumerate_grasps(checker, vf, orientations=4)
    assert found
    for cand in found:
        assert abs(math.sin(cand.q[2])) == pytest.approx(1.0)
        assert checker.check(cand.q).stable
    free = enumerate_grasps(
        GraspChecker(Scene.from_polygons(shapely.box(40, 40, 59, 60), shape=(120, 120)), gripper),
        vf,
        orientations=4,
    )
    assert any(abs(math.cos(c.q[2])) == pytest.approx(1.0) for c in free)


# -- fingertips: a target that widens past the tips is pinched, not held -----------------------
def _wedge(half_angle_deg: float, rot: float = 0.0) -> Scene:
    """A wedge, apex (100, 60) towards the palm, opening along the rotated +v axis."""
    a, apex, h = math.radians(half_angle_deg), (100, 60), 120
    tri = shapely.Polygon([apex, (100 + h * math.tan(a), 60 + h), (100 - h * math.tan(a), 60 + h)])
    return Scene.from_polygons(shapely.affinity.rotate(tri, math.degrees(rot), origin=apex), shape=(220, 200))


def _close_past_apex(scene: Scene, gripper: Gripper, rot: float, depth: float):
    """Close the fingers with their tips ``depth`` cells past the apex."""
    vx, vy = -math.sin(rot), math.cos(rot)
    x, y = 100 + (depth - gripper.finger_length / 2) * vx, 60 + (depth - gripper.finger_length / 2) * vy
    return close_fingers(scene, gripper, (x, y, rot, gripper.max_opening))


@pytest.mark.parametrize("rot", [0.0, 0.3, 0.7, 2.0])
@pytest.mark.parametrize("depth", [5.0, 10.0, 15.0, 20.0])
@pytest.mark.parametrize("half_angle", [30.0, 45.0])
def test_corner_pinched_by_the_fingertips_is_not_stable(gripper, half_angle, rot, depth):
    check = _close_past_apex(_wedge(half_angle, rot), gripper, rot, depth)
    assert check.reason is Reason.TIP_CONTACT, check


@pytest.mark.parametrize("rot", [0.0, 0.3, 0.7])
@pytest.mark.parametrize("depth", [5.0, 10.0, 15.0, 20.0])
def test_shallow_wedge_along_the_faces_is_stable(gripper, rot, depth):
    """Nearly parallel sides (5 degrees): a face contact, the tip rule keeps out of it."""
    assert _close_past_apex(_wedge(5.0, rot), gripper, rot, depth).stable


@pytest.mark.parametrize("rot", [0.0, 0.4, 1.1, 2.5])
def test_parallel_sides_continuing_past_the_tips_are_stable(gripper, rot):
    """A long bar grasped across with its sides running on past the fingertips."""
    # fingers along y from 55 to 85 (palm above), the bar from y = 60 on far past the tips
    bar = shapely.affinity.rotate(shapely.box(90, 60, 110, 200), math.degrees(rot), origin=(100, 70))
    scene = Scene.from_polygons(bar, shape=(280, 280))
    check = close_fingers(scene, gripper, (100, 70, rot, 60.0))
    assert check.stable, check
    assert check.overlap >= 10


def test_stem_under_a_crossbar_just_past_the_tips_is_stable(gripper):
    """A T: the fingers hold the stem, their tips one cell short of the wide bar."""
    tee = shapely.box(20, 20, 180, 50).union(shapely.box(90, 50, 110, 80))
    scene = Scene.from_polygons(tee, shape=(160, 200))
    # theta = pi: fingertips point up (-y) towards the bar, tips at y = 51; palm below the stem
    check = close_fingers(scene, gripper, (100, 66, math.pi, 60.0))
    assert check.stable, check
    assert check.q[3] == pytest.approx(21.0)


def test_big_square_has_no_stable_grasp_for_a_small_gripper():
    scene = Scene.from_polygons(shapely.box(40, 40, 120, 120), shape=(160, 160))
    g = Gripper(finger_length=20, finger_thickness=4, palm_thickness=4, min_opening=0, max_opening=40)
    checker = GraspChecker(scene, g)
    vf = focus_field(scene.target, scene.obstacles, scene.focus_points)
    assert enumerate_grasps(checker, vf) == []


def _reference_extremes(checker, q):
    """The finger closing's extreme ``u`` of the target and of the other obstacle
    cells in the gap, by a scan of every cell of each gap row (the reference of
    the row runs the kernel reads)."""
    import numpy as np

    from omplgrasp import raster

    gap = checker.gripper.gap
    x, y, theta, d = q
    pts = np.empty((int(gap.nv[0]), 2))
    raster.place(gap, 0, x, y, theta, d, pts)
    r0, r1 = raster.row_span(pts, int(gap.nv[0]))
    target, obstacles = checker.scene.target, checker.scene.obstacles
    h, w = target.shape
    c, s = math.cos(theta), math.sin(theta)
    t, o = [], []
    for r in range(max(r0, 0), min(r1, h - 1) + 1):
        lo, hi = raster.row_interval(pts, int(gap.nv[0]), r)
        for col in range(max(math.ceil(lo - 1e-9), 0), min(math.floor(hi + 1e-9), w - 1) + 1):
            if target[r, col]:
                t.append((col - x) * c + (r - y) * s)
            elif obstacles[r, col]:
                o.append((col - x) * c + (r - y) * s)
    return t, o


def test_row_runs_give_the_first_and_last_set_cell_of_each_row():
    import numpy as np

    from omplgrasp.contact import row_runs

    rng = np.random.default_rng(3)
    mask = rng.random((7, 40)) < 0.15
    mask[2] = False
    nxt, prv = row_runs(mask)
    for r in range(7):
        cols = np.flatnonzero(mask[r])
        for c in range(40):
            right, left = cols[cols >= c], cols[cols <= c]
            assert nxt[r, c] == (right[0] if len(right) else 40)
            assert prv[r, c] == (left[-1] if len(left) else -1)


@pytest.mark.parametrize("seed", range(4))
def test_closing_agrees_with_a_scan_of_every_gap_cell(gripper, seed):
    """The closing reads each gap row's first and last target and obstacle cell
    from row runs; on random clutter its result equals the closing computed from
    a scan of every gap cell (the extremes decide where the fingers stop)."""
    import numpy as np

    from omplgrasp.contact import close

    rng = np.random.default_rng(seed)
    h, w = 90, 110
    target = np.zeros((h, w), bool)
    target[30:60, 40:70] = True
    target[rng.integers(0, h, 60), rng.integers(0, w, 60)] = True
    obstacles = np.zeros_like(target)
    obstacles[rng.integers(0, h, 250), rng.integers(0, w, 250)] = True
    obstacles[10:14, 5:100] = True
    obstacles &= ~target
    scene = Scene(target, obstacles, np.zeros_like(target), ((55.0, 45.0),))
    checker = GraspChecker(scene, gripper)
    qs = np.column_stack(
        [
            rng.uniform(0, w, 400),
            rng.uniform(0, h, 400),
            rng.uniform(-math.pi, math.pi, 400),
            rng.uniform(8, 40, 400),
        ]
    )
    qs[:40, 2] = rng.choice(
        [0.0, math.pi / 2, -math.pi / 2, math.pi], 40
    )  # axis-aligned: u constant or reversed
    out = np.empty(4)
    hits = 0
    for q in qs:
        t, o = _reference_extremes(checker, q)
        code = close(checker.kernel, *q, True, out)
        if not t:
            assert code != 0
            continue
        hits += 1
        t_max, t_min = max(t), min(t)
        o_max, o_min = (max(o), min(o)) if o else (-math.inf, math.inf)
        if o_max > t_max + 1e-9 or o_min < t_min - 1e-9:
            assert code != 0
            continue
        f2, f1 = min(q[3] / 2, t_max + 0.5), max(-q[3] / 2, t_min - 0.5)
        if f2 - f1 < checker.gripper.min_opening:
            assert code != 0
            continue
        assert code == 0
        mid = 0.5 * (f1 + f2)
        assert out[3] == f2 - f1
        assert (out[0], out[1]) == (q[0] + mid * math.cos(q[2]), q[1] + mid * math.sin(q[2]))
    assert hits > 50


# -- excluded (fragile) contour parts ----------------------------------------------------------
#: a 17 x 31-cell box (x 52..68, y 45..75) whose left and right sides (rows 47..73) are excluded
SIDES = [[50, 47, 53, 73], [67, 47, 70, 73]]


def sides_config(planner: str, boxes) -> dict:
    small = {
        "finger_length": 20,
        "finger_thickness": 4,
        "palm_thickness": 4,
        "min_opening": 0,
        "max_opening": 40,
    }
    return {
        "scene": {
            "polygons": {
                "shape": [120, 120],
                "target": [[51.5, 44.5], [68.5, 44.5], [68.5, 75.5], [51.5, 75.5]],
            },
            "exclude_contour": boxes,
            "focus": [[60, 50]],  # nearer the centre of a grasp on the left and right sides
        },
        "gripper": small,
        "start": [60, 15, 0.0, 40],
        "planner": {"name": planner, "time_limit": 4.0, "seed": 1},
    }


def test_a_face_on_an_excluded_cell_is_no_grasp():
    from omplgrasp.config import parse_config
    from omplgrasp.problem import build_scene

    g = Gripper(finger_length=20, finger_thickness=4, palm_thickness=4, min_opening=0, max_opening=40)
    free = build_scene(parse_config(sides_config("potential_bfs", [])))
    fragile = build_scene(parse_config(sides_config("potential_bfs", SIDES)))
    assert fragile.excluded[47:74, 52].all() and fragile.excluded[47:74, 68].all()
    across = (60.0, 54.0, 0.0, 18.0)  # the fingers on the left and right sides, the palm above
    along = (60.0, 60.0, math.pi / 2, 32.0)  # on the top and bottom sides
    assert check_grasp(free, g, across).stable and check_grasp(free, g, along).stable
    assert check_grasp(fragile, g, across).reason is Reason.EXCLUDED_CONTACT
    assert check_grasp(fragile, g, along).stable
    assert close_fingers(fragile, g, (60.0, 54.0, 0.0, 40.0)).reason is Reason.EXCLUDED_CONTACT


@pytest.mark.parametrize("planner", ["potential_bfs", "rrtconnect", "antipodal_rrtconnect"])
def test_no_planner_grasps_an_excluded_side(planner):
    """Without the exclusion every planner's best grasp holds the box across its
    narrow width (on its left and right sides, nearer the focus point); with them
    excluded, every grasp holds it on the top and bottom."""
    import omplgrasp
    from omplgrasp.config import parse_config

    def sides_touched(result) -> set:
        out = set()
        for g in result.grasps:
            for (x0, y0), (_, y1) in g.contacts:  # a contact segment reaching rows 47..73
                if max(y0, y1) > 46.5 and min(y0, y1) < 73.5:
                    out.add("left" if x0 < 60 else "right")
        return out

    free = omplgrasp.plan(parse_config(sides_config(planner, [])))
    assert free.status == "exact_solution" and sides_touched(free) == {"left", "right"}
    fragile = omplgrasp.plan(parse_config(sides_config(planner, SIDES)))
    assert fragile.status == "exact_solution"
    assert sides_touched(fragile) == set()


@pytest.mark.parametrize("planner", ["potential_bfs", "rrtconnect", "antipodal_rrtconnect"])
def test_the_whole_contour_excluded_ends_exhausted_before_any_search(planner):
    import omplgrasp
    from omplgrasp.config import parse_config

    result = omplgrasp.plan(parse_config(sides_config(planner, [[0, 0, 119, 119]])))
    assert result.status == "exhausted" and result.reason_code == "excluded_contour"
    assert not result.grasps and "expansions" not in result.stats
    assert result.reason.startswith("excluded contour: scene.exclude_contour covers all")


def test_result_codes_and_info_slots_name_the_compiled_ints():
    """``Code`` and ``Info`` are the ints the kernels return and fill, and the
    kernels return them: off the grid, in free space, at a stable grasp."""
    import numpy as np

    from omplgrasp import contact, raster
    from omplgrasp.collision import Footprint
    from omplgrasp.grasp import _REASONS

    assert [int(c) for c in contact.Code] == list(range(9))
    assert all(getattr(contact, c.name) == c for c in contact.Code)
    assert [int(i) for i in contact.Info] == list(range(contact.N_INFO))
    assert all(getattr(contact, i.name) == i for i in contact.Info)
    assert all(getattr(raster, f.name) == f for f in Footprint)
    assert set(_REASONS) == set(contact.Code) - {contact.Code.STABLE}

    target = np.zeros((60, 60), bool)
    target[26:35, 25:35] = True
    checker = GraspChecker(Scene.from_masks(target, np.zeros_like(target)), Gripper(10, 3, 3, 0, 20))
    info = np.full(contact.N_INFO, np.nan)
    assert contact.evaluate(checker.kernel, -50.0, 30.0, 0.0, 14.0, info) == contact.Code.OUT_OF_BOUNDS
    assert contact.evaluate(checker.kernel, 20.0, 12.0, 0.0, 6.0, info) == contact.Code.NO_CONTACT_1
    assert contact.evaluate(checker.kernel, 29.5, 30.0, 0.0, 11.0, info) == contact.Code.STABLE
    check = checker.check((29.5, 30.0, 0.0, 11.0))
    assert check.reason is None and check.overlap == info[contact.Info.OVERLAP]
