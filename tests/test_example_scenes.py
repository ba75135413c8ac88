"""The synthetic camera images of examples/data/ and what their README promises."""

import importlib.util
import math
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from omplgrasp.candidates import enumerate_grasps
from omplgrasp.collision import GridCollider
from omplgrasp.fields import focus_field
from omplgrasp.grasp import GraspChecker
from omplgrasp.gripper import Gripper
from omplgrasp.scene import Scene, read_image, segment

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "examples" / "data"


def _load_module():
    name = "examples_make_scenes"
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / "make_scenes.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


ms = _load_module()
NAMES = sorted(ms.SPECS)
GRIPPER = Gripper(30, 6, 8, 0, 60)
_scenes: dict = {}


def scene_of(name) -> Scene:
    if name not in _scenes:
        _scenes[name] = Scene.from_image(DATA / name, **ms.SPECS[name].from_image_kwargs())
    return _scenes[name]


def iou(a, b) -> float:
    return float((a & b).sum() / (a | b).sum())


def test_regenerated_images_equal_the_committed_ones(tmp_path):
    paths = ms.write_all(tmp_path)
    assert sorted(Path(p).name for p in paths) == NAMES
    for name in NAMES:
        new = cv2.imread(str(tmp_path / name), cv2.IMREAD_UNCHANGED)
        old = cv2.imread(str(DATA / name), cv2.IMREAD_UNCHANGED)
        assert old is not None, f"{name} is missing from examples/data"
        assert old.dtype == np.uint8 and old.ndim == 2
        assert old.shape == ms.SPECS[name].size[::-1]
        assert np.array_equal(new, old), f"{name}: regenerated pixels differ"
        assert (DATA / name).stat().st_size < 60_000


@pytest.mark.parametrize("name", NAMES)
def test_documented_options_segment_every_object(name):
    spec = ms.SPECS[name]
    scene = scene_of(name)
    labels = scene.labels
    assert labels.max() == spec.n_objects
    matched = set()
    for part, mask in zip(spec.parts, ms.intended_masks(spec)):
        labs, counts = np.unique(labels[mask], return_counts=True)
        lab = int(labs[np.argmax(counts)])
        assert lab > 0
        assert iou(labels == lab, mask) > 0.9, (part.role, part.geometry.centroid)
        matched.add(lab)
    assert len(matched) == spec.n_objects  # one component per object


@pytest.mark.parametrize("name", NAMES)
def test_select_center_picks_the_intended_target(name):
    spec = ms.SPECS[name]
    assert spec.select == "center"
    scene = scene_of(name)
    (target_mask,) = [m for p, m in zip(spec.parts, ms.intended_masks(spec)) if p.role == "target"]
    assert iou(scene.target, target_mask) > 0.95
    # The centre of mass lies on the object itself (the focus point is not snapped).
    cx, cy = scene.centroid
    assert scene.target[round(cy), round(cx)]
    assert scene.focus_points == ((cx, cy),)
    assert spec.target.contains(ms.shapely.Point(spec.target.centroid))


@pytest.mark.parametrize("name", ["fig2_object.png", "fig3_pegs.png"])
def test_uneven_lighting_needs_flattening(name):
    # Plain Otsu on the raw image does not find the objects: the imperfections matter.
    spec = ms.SPECS[name]
    opts = dict(spec.segmentation, background="none")
    labels = segment(read_image(DATA / name), **opts)
    assert labels.max() != spec.n_objects


@pytest.mark.parametrize("name, start", [(n, s) for n in NAMES for s in ms.SPECS[n].starts])
def test_documented_starts_are_collision_free(name, start):
    q = ms.SPECS[name].starts[start]
    assert GridCollider(scene_of(name), GRIPPER).is_free(q)


@pytest.mark.parametrize("name, start", [(n, s) for n in NAMES for s in ms.SPECS[n].paths])
def test_documented_paths_reach_a_stable_grasp(name, start):
    spec = ms.SPECS[name]
    checker = GraspChecker(scene_of(name), GRIPPER)
    path = spec.paths[start]
    assert tuple(path[0]) == tuple(spec.starts[start])
    for a, b in zip(path, path[1:]):
        codes = checker.collider.codes(ms.segment_samples(a, b))
        assert (codes == 0).all(), (a, b)
    assert checker.close(path[-1]).stable


@pytest.mark.parametrize(
    "name, at_least", [("fig2_object.png", 3), ("fig3_pegs.png", 3), ("fig4_object.png", 3)]
)
def test_enumeration_finds_stable_grasps(name, at_least):
    scene = scene_of(name)
    checker = GraspChecker(scene, GRIPPER)
    found = enumerate_grasps(checker, focus_field(scene.target, scene.obstacles, scene.focus_points))
    assert len(found) >= at_least
    assert all(checker.check(c.q).stable for c in found[:10])


def _contact_span(check, finger):
    (a, b) = check.contacts[finger]
    x, y, theta, _ = check.q
    c, s = math.cos(theta), math.sin(theta)
    va = -(a[0] - x) * s + (a[1] - y) * c
    vb = -(b[0] - x) * s + (b[1] - y) * c
    return min(va, vb), max(va, vb)


def test_fig2_best_grasp_is_neither_parallel_faces_nor_point_contacts():
    scene = scene_of("fig2_object.png")
    checker = GraspChecker(scene, GRIPPER)
    found = enumerate_grasps(checker, focus_field(scene.target, scene.obstacles, scene.focus_points))
    assert len(found) >= 3
    best = found[0].grasp
    assert best.stable
    x, y, theta, d = best.q
    c, s = math.cos(theta), math.sin(theta)
    spans = [_contact_span(best, 0), _contact_span(best, 1)]
    lengths = [hi - lo for lo, hi in spans]
    face = int(np.argmax(lengths))  # the finger lying against a face
    tip = 1 - face  # the finger touching a vertex
    assert lengths[face] >= 15 and lengths[tip] <= 8
    sign_face, sign_tip = (-1, 1) if face == 0 else (1, -1)
    v_tip = 0.5 * sum(spans[tip])

    def occupied(u, v):
        col, row = x + u * c - v * s, y + u * s + v * c
        return bool(scene.target[int(round(row)), int(round(col))])

    # Not parallel faces: on the vertex side the contour recedes from the
    # finger away from the contact (a ridge), unlike a face parallel to it.
    u_tip = sign_tip * (d / 2 - 0.5)
    for dv in (-10, 10):
        assert not any(occupied(u_tip - sign_tip * k, v_tip + dv) for k in range(2))
    # Not point contacts: right opposite the vertex the other finger's face
    # touches nothing (a notch); only the contact *area* spanning it overlaps.
    u_face = sign_face * (d / 2 - 0.5)
    assert spans[face][0] < v_tip < spans[face][1]
    assert not any(occupied(u_face, v_tip + dv) for dv in (-2, -1, 0, 1, 2))
