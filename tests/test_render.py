import dataclasses
import importlib.util
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import shapely

from omplgrasp import draw, render
from omplgrasp.fields import border_field, focus_field
from omplgrasp.grasp import GraspChecker
from omplgrasp.gripper import Gripper
from omplgrasp.scene import Scene

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


@pytest.fixture
def gripper():
    return Gripper(finger_length=30, finger_thickness=6, palm_thickness=8, min_opening=0, max_opening=60)


@pytest.fixture
def scene():
    """The 21x30 box of tests/test_grasp.py, an obstacle bar and an excluded corner."""
    return Scene.from_polygons(
        shapely.box(40, 40, 60, 69),
        [shapely.box(95, 20, 100, 100)],
        shape=(120, 120),
        exclude_contour=[[38, 64, 46, 71]],
    )


def grasp_entry(check, gripper, vf):
    f1, f2, palm = gripper.polygons(check.q)
    c, r = int(round(check.q[0])), int(round(check.q[1]))
    return {
        "q": list(check.q),
        "stable": check.stable,
        "overlap": check.overlap,
        "potential": 0.0,
        "focus_distance": float(vf[r, c]),
        "fingers": [f1.tolist(), f2.tolist()],
        "palm": palm.tolist(),
        "contacts": [[list(a), list(b)] for a, b in check.contacts],
    }


def make_result(scene, gripper, start=(15.0, 100.0, 0.0, 60.0), n=40):
    # a document to draw, not a plan: its two grasps touch the excluded corner, which
    # the grasp test refuses (Reason.EXCLUDED_CONTACT), so they are closed without it
    checker = GraspChecker(dataclasses.replace(scene, excluded=np.zeros_like(scene.excluded)), gripper)
    best = checker.close((55, 54, 0.0, 50))  # the known stable grasp across the box's width
    assert best.stable
    other = checker.close((50, 55, math.pi / 2, 50))  # across its height
    assert other.stable
    vf = focus_field(scene.target, scene.obstacles, scene.focus_points)
    q0, q1 = np.asarray(start, float), np.asarray(best.q, float)
    path = [list(q0 + (q1 - q0) * t) for t in np.linspace(0.0, 1.0, n)]
    return {
        "schema": "omplgrasp.result/1",
        "status": "exact_solution",
        "planner": "PotentialBestFirst",
        "scene": scene.summary(),
        "gripper": gripper.as_dict(),
        "start": list(start),
        "grasps": [grasp_entry(best, gripper, vf), grasp_entry(other, gripper, vf)],
        "path": path,
        "stats": {"time_s": 0.12},
    }


def pixel(q_point, s):
    x, y = q_point
    return int(round(x * s + (s - 1) / 2)), int(round(y * s + (s - 1) / 2))


def has_colour(img, colour, centre=None, radius=2):
    if centre is not None:
        x, y = centre
        img = img[y - radius : y + radius + 1, x - radius : x + radius + 1]
    return bool(np.all(img == np.asarray(colour, np.uint8), axis=-1).any())


def has_tint(img, colour, centre, radius=2):
    """A pixel nearer ``colour`` than white, in the window: a thin anti-aliased line."""
    x, y = centre
    win = img[y - radius : y + radius + 1, x - radius : x + radius + 1].astype(int)
    d_colour = np.abs(win - np.asarray(colour)).sum(axis=-1)
    d_white = np.abs(win - 255).sum(axis=-1)
    return bool(((d_colour < d_white) & (d_colour < 150)).any())


def n_colours(img):
    return len(np.unique(img.reshape(-1, 3), axis=0))


def at(q, u, v):
    x, y, theta, _ = q
    c, s = math.cos(theta), math.sin(theta)
    return x + u * c - v * s, y + u * s + v * c


# -- scale --------------------------------------------------------------------
@pytest.mark.parametrize(
    "shape, scale",
    [((40, 40), 15), ((120, 120), 5), ((300, 400), 2), ((600, 100), 1), ((2000, 2000), 1), ((5, 3), 120)],
)
def test_default_scale(shape, scale):
    s = render.choose_scale(shape)
    assert s == scale
    assert max(shape) * s >= min(draw.MIN_LONG_SIDE_PX, max(shape)) and max(shape) * s <= 4096


@pytest.mark.parametrize("bad", [0, -2, 1.5, True, "3"])
def test_bad_scale_is_refused(scene, bad):
    with pytest.raises(ValueError, match="scale"):
        render.render_scene(scene, scale=bad)


@pytest.mark.parametrize("vmax", [3, 20, 57, 80, 133, 187, 1597, 2001, 10**6])
def test_iso_step_gives_about_a_dozen_lines(vmax):
    k = render.iso_step(vmax)
    assert isinstance(k, int) and k >= 1
    assert 10 <= vmax / k <= 15 or (vmax <= 15 and k == 1)


# -- scene --------------------------------------------------------------------
def test_render_scene_colours(scene):
    img = render.render_scene(scene)
    assert img.shape == (600, 600, 3) and img.dtype == np.uint8
    assert n_colours(img) > 5
    s = 5
    target = np.round(0.6 * np.array(render.TARGET) + 0.4 * 255).astype(np.uint8)
    assert np.array_equal(img[pixel((55, 45), s)[::-1]], target)  # a target cell, inside
    assert np.all(img[pixel((10, 10), s)[::-1]] == 255)  # white background
    obstacle = img[pixel((97, 60), s)[::-1]]
    assert obstacle.mean() < 150 and obstacle[0] > obstacle[2]  # dark, bluish
    ex = np.argwhere(scene.excluded)[0]  # (row, col)
    assert np.array_equal(img[pixel((ex[1], ex[0]), s)[::-1]], render.EXCLUDED)
    fx, fy = pixel(scene.focus_points[0], s)
    assert np.all(img[fy, fx] == 255)  # white dot ...
    assert has_colour(img, render.INK, (fx, fy), radius=8)  # ... with a dark outline


def test_render_scene_scale_option(scene):
    assert render.render_scene(scene, scale=2).shape == (240, 240, 3)
    assert render.render_scene(scene, scale=1).shape == (120, 120, 3)


def test_render_scene_with_camera_image():
    h, w = 90, 130
    gray = np.full((h, w), 200, np.uint8)
    cv2.rectangle(gray, (50, 30), (80, 60), 30, -1)
    cv2.circle(gray, (20, 20), 8, 60, -1)
    scene = Scene.from_image(gray)
    img = render.render_scene(scene)
    s = render.choose_scale((h, w))
    assert img.shape == (h * s, w * s, 3)
    bg = img[pixel((110, 80), s)[::-1]]
    assert bg[0] == bg[1] == bg[2] and 75 <= bg[0] < 255  # the image, dimmed
    tgt = img[pixel((55, 35), s)[::-1]].astype(int)
    assert tgt[1] > tgt[0] + 40 and tgt[1] > tgt[2] + 40  # tinted green


def test_tiny_scene_is_upscaled_and_readable():
    scene = Scene.from_polygons(shapely.box(15, 12, 24, 27), [shapely.box(30, 5, 33, 35)], shape=(40, 40))
    img = render.render_scene(scene)
    assert img.shape == (600, 600, 3)
    assert n_colours(img) > 5


# -- result -------------------------------------------------------------------
def test_render_result(scene, gripper):
    result = make_result(scene, gripper)
    img = render.render_result(scene, gripper, result, tree=np.array([[20.0, 20.0], [25.0, 110.0]]))
    s = 5
    assert img.dtype == np.uint8 and img.ndim == 3
    assert img.shape[0] > 600 and img.shape[1] >= 600  # caption strip below, maybe a legend panel
    pic = img[:600, :600]
    assert n_colours(img) > 50
    q = tuple(result["grasps"][0]["q"])
    assert q == pytest.approx((50, 54, 0.0, 21))
    d, t = q[3], gripper.finger_thickness
    # Bold outline of the best grasp: the outer edge of both fingers.
    assert has_colour(pic, render.BEST, pixel(at(q, -d / 2 - t, 0), s), 1)
    assert has_colour(pic, render.BEST, pixel(at(q, d / 2 + t, 5), s), 1)
    # Contacts: bright lines on the inner faces.
    assert has_colour(pic, render.CONTACT, pixel(at(q, -d / 2, 3), s), 1)
    assert has_colour(pic, render.CONTACT, pixel(at(q, d / 2, -3), s), 1)
    # Projection overlap: a line between the fingers, parallel to them.
    assert has_colour(pic, render.OVERLAP, pixel(at(q, 0, 9), s), 1)
    assert has_colour(pic, render.OVERLAP, pixel(at(q, 0, -9), s), 1)
    # The other stable grasp, the start, the path, the explored centres.
    other = result["grasps"][1]
    palm = np.asarray(other["palm"])
    edge = (palm[:, 0].max(), 25.0)  # the palm's outer edge, clear of the rest
    assert has_tint(pic, render.OTHER, pixel(edge, s), 1)
    assert not has_tint(pic, render.OTHER, pixel((edge[0] + 3, 25.0), s), 2)
    assert has_colour(pic, render.START)
    assert has_colour(pic, render.PATH_LINE)
    assert has_colour(pic, render.TREE, pixel((20, 20), s), 1)
    # The target colour at a target cell away from the drawing.
    target = np.round(0.6 * np.array(render.TARGET) + 0.4 * 255).astype(np.uint8)
    assert has_colour(pic, target, pixel((57, 68), s), 1)
    # A caption strip at the bottom, with text.
    caption = img[600:]
    assert has_colour(caption, draw.STRIP) and (caption > 200).all(axis=2).any()


def test_render_result_without_grasps_or_path(scene, gripper):
    empty = {"status": "timeout", "planner": "RRTstar", "start": [15, 100, 0, 60], "grasps": [], "path": []}
    img = render.render_result(scene, gripper, empty)
    assert img.shape[0] > 600 and img.shape[1] >= 600
    assert not has_colour(img, render.BEST)
    assert not has_colour(img, render.PATH_LINE)
    assert has_colour(img, render.START)
    # Nothing at all but the status: still a picture of the scene.
    img = render.render_result(scene, gripper, {"status": "invalid_start"})
    assert img.shape[0] > 600 and n_colours(img) > 5


def test_render_result_options(scene, gripper):
    result = make_result(scene, gripper)
    img = render.render_result(scene, gripper, result, show_path=False, scale=2)
    assert img.shape[0] > 240 and img.shape[1] >= 240
    assert not has_colour(img, render.PATH_LINE)
    # Grasps without their polygons are drawn from q.
    for g in result["grasps"]:
        del g["fingers"], g["palm"]
    img = render.render_result(scene, gripper, result, scale=5)
    q = result["grasps"][0]["q"]
    assert has_colour(img, render.BEST, pixel(at(q, -q[3] / 2 - 6, 0), 5), 1)


def with_quality(result, mu, epsilon=0.12, robust=0.94):
    """``result`` with a quality record on every grasp and the gripper's friction, as plan() writes them."""
    result["gripper"] = {**result["gripper"], "friction": mu, "min_overlap": 1.0}
    for g in result["grasps"]:
        g["quality"] = {"friction": mu, "force_closure": mu > 0, "epsilon": epsilon, "robust": robust}
    return result


def cone_points(q, contacts, mu, r):
    """Points ``r`` cells along each friction-cone edge from each contact segment end, and
    the points ``r`` cells along the straight inward normal (between the edges)."""
    u = np.array([math.cos(q[2]), math.sin(q[2])])
    t = np.array([-u[1], u[0]])
    edges, normals = [], []
    for seg, sign in zip(contacts, (1.0, -1.0)):
        for p in np.asarray(seg, float):
            normals.append(p + r * sign * u)
            for e in (1.0, -1.0):
                f = sign * u + e * mu * t
                edges.append(p + r * f / np.hypot(*f))
    return edges, normals


def changed_to(new, old, colour, centre, radius=1, tol=120):
    """A pixel of the window that differs between the pictures and is near ``colour`` in ``new``."""
    x, y = centre
    win = (slice(y - radius, y + radius + 1), slice(x - radius, x + radius + 1))
    a, b = new[win].astype(int), old[win].astype(int)
    near = np.abs(a - np.asarray(colour)).sum(axis=-1) < tol
    return bool((np.any(a != b, axis=-1) & near).any())


def n_near(img, colour, tol=60):
    """How many pixels are within ``tol`` (sum of channel differences) of ``colour``."""
    return int((np.abs(img.astype(int) - np.asarray(colour)).sum(axis=-1) < tol).sum())


def test_friction_cones_at_the_contacts(scene, gripper):
    s = 5
    plain = render.render_result(scene, gripper, make_result(scene, gripper), scale=s)
    result = with_quality(make_result(scene, gripper), 0.3)
    img = render.render_result(scene, gripper, result, scale=s)
    best = result["grasps"][0]
    q, contacts = best["q"], best["contacts"]
    d = q[3]
    assert d == pytest.approx(21)
    pic, ref = img[: 120 * s, : 120 * s], plain[: 120 * s, : 120 * s]
    edges, normals = cone_points(q, contacts, 0.3, d / 6)  # half way along each edge
    assert len(edges) == 8
    for p in edges:
        assert changed_to(pic, ref, render.FRICTION, pixel(p, s)), p
    for p in normals:  # the two edges of a cone open by +-atan(mu) about the normal
        assert not changed_to(pic, ref, render.FRICTION, pixel(p, s)), p
    # Into the target, not out of it: nothing on the mirror image of an edge.
    u = np.array([math.cos(q[2]), math.sin(q[2])])
    for (a, _), sign in zip(contacts, (1.0, -1.0)):
        out = np.asarray(a, float) - sign * u * d / 6
        assert not changed_to(pic, ref, render.FRICTION, pixel(out, s), radius=2)
    # About a third of the opening long: nothing just past the edge's end.
    far, _ = cone_points(q, contacts, 0.3, d / 3 + 1.5)
    for p in far[4:6]:  # finger 2's upper end, clear of the rest
        assert not changed_to(pic, ref, render.FRICTION, pixel(p, s), radius=2)
    # A quality record without its own friction takes the result gripper's.
    for g in result["grasps"]:
        del g["quality"]["friction"]
    assert np.array_equal(render.render_result(scene, gripper, result, scale=s), img)
    # Only near the contacts; the rest of the picture outside the legend is untouched.
    changed = np.any(pic != ref, axis=-1)
    ys, xs = np.nonzero(changed[:, : 100 * s])
    assert len(xs) and xs.min() >= (contacts[0][0][0] - 2) * s and xs.max() <= (contacts[1][0][0] + 2) * s
    # The legend names the cone and its friction coefficient.
    has = dict(
        obstacles=True, excluded=True, start=True, path=True, tree=False, best=True,
        contacts=True, friction=0.3, overlap=True, others=1,
    )  # fmt: skip
    entries = [text for text, _, _ in render._legend_entries(has)]
    assert "friction cone (mu = 0.3)" in entries
    assert entries.index("friction cone (mu = 0.3)") == entries.index("contacts") + 1
    assert not any("friction" in e for e in render._legend_entries({**has, "friction": 0.0}))
    # The legend (a panel at the right here) has the cone's swatch, the plain picture's has not.
    assert n_near(img[: 120 * s, 120 * s :], render.FRICTION) > 5
    assert n_near(plain[: 120 * s, 120 * s :], render.FRICTION) == 0


def test_no_friction_cones_without_friction(scene, gripper):
    s = 5
    plain = render.render_result(scene, gripper, make_result(scene, gripper), scale=s)
    result = with_quality(make_result(scene, gripper), 0.0, epsilon=0.0)
    img = render.render_result(scene, gripper, result, scale=s)
    # mu = 0: the same picture (only the caption tells epsilon and robust).
    assert np.array_equal(img[: 120 * s], plain[: 120 * s])
    # Friction in the gripper but no quality record (a hand-made result): no cones either.
    result = make_result(scene, gripper)
    result["gripper"] = {**result["gripper"], "friction": 0.5}
    assert np.array_equal(render.render_result(scene, gripper, result, scale=s), plain)
    # A malformed quality record draws nothing and breaks nothing.
    for bad in ("junk", [0.3], {"friction": "0.3", "epsilon": "x"}, {"friction": float("nan")}):
        result = make_result(scene, gripper)
        result["grasps"][0]["quality"] = bad
        img = render.render_result(scene, gripper, result, scale=s)
        assert np.array_equal(img[: 120 * s], plain[: 120 * s])


def test_caption_gives_epsilon_and_robust(scene, gripper):
    result = with_quality(make_result(scene, gripper), 0.3)
    line = "   |   ".join(render._caption(result, result["grasps"]))
    assert "best focus distance 0 cells, epsilon 0.12, robust 0.94" in line
    result["grasps"][0]["quality"]["robust"] = None  # no perturbed samples
    line = "   |   ".join(render._caption(result, result["grasps"]))
    assert "epsilon 0.12" in line and "robust" not in line
    plain = make_result(scene, gripper)  # an old result: no quality record
    line = "   |   ".join(render._caption(plain, plain["grasps"]))
    assert "best focus distance 0 cells   |" in line and "epsilon" not in line
    # The caption strip of the picture holds the longer text: it differs from the plain one's.
    s = 5
    no_friction = with_quality(make_result(scene, gripper), 0.0, epsilon=0.0)
    a = render.render_result(scene, gripper, no_friction, scale=s)
    b = render.render_result(scene, gripper, plain, scale=s)
    assert not np.array_equal(a[120 * s :], b[120 * s :])


def test_result_documents_with_and_without_quality_pass_validation(scene, gripper):
    from omplgrasp.resultdoc import check_result_doc

    check_result_doc("r.json", make_result(scene, gripper))
    check_result_doc("r.json", with_quality(make_result(scene, gripper), 0.3))
    check_result_doc("r.json", with_quality(make_result(scene, gripper), 0.3, robust=None))


def test_ghosts_are_about_twenty():
    for n in (1, 5, 20, 21, 60, 500, 10_000):
        idx = render._ghost_indices(n)
        assert idx[0] == 0 and idx[-1] == n - 1
        assert idx == sorted(set(idx))
        assert len(idx) == n if n <= 20 else 15 <= len(idx) <= 25


# -- fields -------------------------------------------------------------------
def test_render_fields_with_unreached_cells():
    ring = shapely.Point(90, 30).buffer(16).difference(shapely.Point(90, 30).buffer(10))
    scene = Scene.from_polygons(shapely.box(30, 40, 50, 60), [ring], shape=(100, 120))
    vb = border_field(scene.target, scene.obstacles, scene.excluded)
    vf = focus_field(scene.target, scene.obstacles, scene.focus_points)
    assert vb[30, 90] == -1 and vf[30, 90] == -1  # inside the ring
    img = render.render_fields(scene, vb, vf)
    s = render.choose_scale(scene.shape)
    assert s == 5
    assert img.dtype == np.uint8
    assert img.shape[1] > 2 * 120 * s and img.shape[0] > 100 * s
    assert n_colours(img) > 100
    # Find the panels: the title strip's dark rows lie above them.
    strip_rows = np.all(img[:, 5] == draw.STRIP, axis=-1)
    top = int(np.argmin(strip_rows))  # first row below the title strip
    left = img[top : top + 100 * s, : 120 * s]
    right_x0 = img.shape[1] - 120 * s
    right = img[top : top + 100 * s, right_x0:]
    for panel in (left, right):
        assert has_colour(panel, draw.UNREACHED, pixel((90, 30), s), 1)  # unreached: grey
        ob = panel[pixel((90, 44), s)[1], pixel((90, 44), s)[0]]
        assert tuple(ob) in (draw.OBSTACLE_FIELD, (110, 110, 110))  # obstacle: dark hatched
        far = panel[pixel((5, 95), s)[::-1]].astype(int)
        assert far.std() > 10  # a colour of the heat map, not grey
    assert has_colour(left, draw.UNREACHED, pixel((40, 50), s), 1)  # Vb: the target's interior
    assert not has_colour(right, draw.UNREACHED, pixel((40, 50), s), 1)  # Vf runs through it
    assert has_colour(right, render.WHITE, pixel(scene.focus_points[0], s), 1)


def test_render_fields_checks_shapes(scene):
    vb = border_field(scene.target, scene.obstacles)
    with pytest.raises(ValueError, match="shape"):
        render.render_fields(scene, vb, vb[:-1])


def test_render_fields_all_unreached(scene):
    field = np.full(scene.shape, -1, np.int32)
    img = render.render_fields(scene, field, field, scale=2)
    assert img.shape[1] > 2 * 240


# -- big scenes, files ----------------------------------------------------------
def test_large_scene_renders_whole():
    """A 2000^2 scene and a 20,000-node tree render whole (their speed: benchmarks/render_large.py)."""
    spec = importlib.util.spec_from_file_location("bench_render_large", BENCHMARKS / "render_large.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    big, g, result, tree, vb, vf = bench.large_case()
    img = render.render_scene(big)
    res = render.render_result(big, g, result, tree=tree)
    fields = render.render_fields(big, vb, vf)
    assert img.shape == (2000, 2000, 3)
    assert res.shape[0] > 2000 and res.shape[1] >= 2000
    assert fields.shape[1] > 4000
    # target, obstacle and free table are told apart (rows, columns)
    target, obstacle, free = img[1000, 1200], img[300, 300], img[50, 1950]
    assert len({tuple(target), tuple(obstacle), tuple(free)}) == 3


def test_save_png_round_trip(tmp_path, scene):
    img = render.render_scene(scene, scale=2)
    path = render.save_png(tmp_path / "sub" / "scene.png", img)
    assert path.exists()
    back = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert np.array_equal(back, img)
    with pytest.raises(ValueError):
        render.save_png(tmp_path / "bad.png", img.astype(np.float32))


def test_tiny_pictures_at_scale_one_keep_legible_strips(gripper):
    scene = Scene.from_polygons(shapely.box(3, 3, 6, 6), shape=(10, 10))
    vb = border_field(scene.target, scene.obstacles)
    vf = focus_field(scene.target, scene.obstacles, scene.focus_points)
    fields = render.render_fields(scene, vb, vf, scale=1)
    assert fields.shape[1] >= 2 * draw.MIN_PANEL_PX
    result = {"status": "timeout", "planner": "PotentialBestFirst", "grasps": [], "path": [], "start": None}
    img = render.render_result(scene, gripper, result, scale=1)
    assert img.shape[0] > 10 and img.shape[1] > 10
    assert render.render_scene(scene, scale=1).shape == (10, 10, 3)


@pytest.mark.parametrize(
    "quality",
    [3, {"friction": "a", "epsilon": 0.1}, {"friction": 0.1, "epsilon": float("nan")}, {"friction": 0.1}],
)
def test_render_refuses_a_malformed_quality_record(tmp_path, quality):
    from omplgrasp.errors import ConfigError
    from omplgrasp.resultdoc import check_result_doc

    doc = {"start": [1, 2, 0, 3], "path": [], "grasps": [{"q": [1, 2, 0, 3], "quality": quality}]}
    with pytest.raises(ConfigError, match=r"grasps\[0\]\.quality must be a mapping"):
        check_result_doc("r.json", doc)
    doc["grasps"][0]["quality"] = {"friction": 0.1, "epsilon": 0.2, "robust": None}
    check_result_doc("r.json", doc)


def test_legend_is_beside_the_scene_never_over_it(scene, gripper):
    s = 5
    base = render.render_scene(scene, scale=s)
    img = render.render_result(scene, gripper, make_result(scene, gripper), scale=s, show_path=False)
    h, w = base.shape[:2]
    assert img.shape[1] > w  # a panel at the right
    # the panel's left edge is a dark line at x = w, and its inside is mostly white
    panel = img[:h, w + 1 :]
    assert (panel == 255).all(axis=-1).mean() > 0.5


def test_picture_without_a_grasp_says_why(scene, gripper):
    reason = (
        "unreachable: the target is enclosed by obstacles: no free region the start's footprint "
        "lies in comes within 3 cells of the target; move obstacles or the start"
    )
    result = {**make_result(scene, gripper), "grasps": [], "path": [], "status": "infeasible"}
    result.update(reason=reason, reason_code="unreachable")
    parts = render._caption(result, [])
    assert parts[-1] == f"reason (unreachable): {reason}"
    style = render.Style(600)
    lines = render.wrap_parts(parts, 600, style)
    assert len(lines) > 2 and " ".join(lines).count("enclosed") == 1
    assert all(style.text_size(line)[0] <= 600 - 2 * style.pad for line in lines if " " in line)
    assert " ".join(lines).replace("   |   ", " ").split() == " ".join(parts).split()  # no word lost
    img = render.render_result(scene, gripper, result, scale=5)
    with_grasp = render.render_result(scene, gripper, make_result(scene, gripper), scale=5)
    assert img.shape[0] > with_grasp.shape[0]  # the reason's lines below the scene
