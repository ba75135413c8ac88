import cv2
import numpy as np
import pytest
import shapely

from omplgrasp.errors import SceneError
from omplgrasp.scene import Scene, read_image, segment


def shaded_image(rng, h=160, w=200, dark_objects=True, shading=1.0):
    """Gray image with a lighting gradient, sensor noise, speckle and four discs."""
    yy, xx = np.mgrid[0:h, 0:w]
    base = 150 if dark_objects else 70
    background = base + shading * (60 * xx / w + 30 * yy / h)
    img = background.copy()
    centres = [(50, 50, 18), (140, 60, 22), (100, 120, 15), (170, 130, 12)]
    for cx, cy, r in centres:
        disc = (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r
        img[disc] = background[disc] - 90 if dark_objects else background[disc] + 90
    img += rng.normal(0, 8, img.shape)
    img[rng.random(img.shape) < 0.002] = 255  # speckle
    return np.clip(img, 0, 255).astype(np.uint8), centres


@pytest.mark.parametrize("background, shading", [("none", 0.3), ("flatten", 1.0)])
def test_segmentation_of_shaded_noisy_image(rng, background, shading):
    img, centres = shaded_image(rng, shading=shading)
    labels = segment(img, background=background)
    assert labels.max() == len(centres)
    for cx, cy, r in centres:
        lab = labels[cy, cx]
        assert lab > 0
        assert abs((labels == lab).sum() - np.pi * r * r) < 0.15 * np.pi * r * r


def test_polarity_bright_objects_and_16_bit(rng, tmp_path):
    img, centres = shaded_image(rng, dark_objects=False)
    path = tmp_path / "bright16.png"
    cv2.imwrite(str(path), img.astype(np.uint16) * 257)
    loaded = read_image(path)
    assert loaded.dtype == np.uint16
    scene = Scene.from_image(path, select={"point": [140, 60]}, background="flatten")
    assert scene.target[60, 140] and scene.target_area == pytest.approx(np.pi * 22**2, rel=0.15)
    assert scene.obstacles[50, 50] and not scene.obstacles[60, 140]


def test_colour_image_and_selection_rules(rng, tmp_path):
    img, centres = shaded_image(rng)
    path = tmp_path / "colour.jpg"
    cv2.imwrite(str(path), cv2.merge([img, img, img]))
    opts = dict(background="flatten")
    assert Scene.from_image(path, select="largest", **opts).target[60, 140]
    assert Scene.from_image(path, select="center", **opts).target[60, 140]  # nearest pixel to (99.5, 79.5)
    assert Scene.from_image(path, select={"label": 1}, **opts).target[60, 140]
    # a pixel off every object: the nearest component
    assert Scene.from_image(path, select={"point": [165, 150]}, **opts).target[130, 170]


def test_coins_image_finds_24_coins():
    data = pytest.importorskip("skimage.data")
    labels = segment(data.coins())
    assert 23 <= labels.max() <= 25


def test_default_focus_is_centroid_on_target():
    scene = Scene.from_polygons(shapely.box(10, 10, 30, 20), shape=(40, 40))
    assert scene.focus_points == ((20.0, 15.0),)


def test_centroid_off_a_non_convex_target_snaps_onto_it():
    ring = shapely.Point(20, 20).buffer(15).difference(shapely.Point(20, 20).buffer(8))
    # a C shape (ring with a gap) so hole filling does not apply to polygons
    c_shape = ring.difference(shapely.box(20, 15, 40, 25))
    scene = Scene.from_polygons(c_shape, shape=(40, 40))
    ((x, y),) = scene.focus_points
    assert scene.target[int(y), int(x)]


def test_polygons_in_metres():
    scene = Scene.from_polygons(
        shapely.box(0.01, 0.01, 0.02, 0.03), shape=(40, 40), units="m", resolution_m=0.001
    )
    assert scene.target_area == 11 * 21


def test_exclude_contour_marks_border_cells_only():
    scene = Scene.from_polygons(shapely.box(10, 10, 20, 20), shape=(30, 30), exclude_contour=[[0, 0, 30, 12]])
    assert scene.excluded[10, 15] and not scene.excluded[11, 15]  # row 11 is interior
    assert scene.excluded[12, 10] and not scene.excluded[13, 10]


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda p: Scene.from_masks(np.zeros((5, 5))), "empty"),
        (lambda p: Scene.from_masks(np.ones((5, 5)), np.ones((5, 6))), "obstacle_mask"),
        (lambda p: Scene.from_masks(np.eye(5), focus=[[0, 4]]), "not on the target"),
        (lambda p: Scene.from_masks(np.eye(5), focus="middle"), "scene.focus"),
        (lambda p: Scene.from_image(p / "missing.png"), "does not exist"),
        (lambda p: Scene.from_image(p / "garbage.png"), "cannot decode"),
        (lambda p: Scene.from_image(p / "blank.png"), "found no object"),
        (lambda p: Scene.from_image(p / "disc.png", select={"label": 7}), "label"),
        (lambda p: Scene.from_image(p / "disc.png", select={"point": [500, 5]}), "outside"),
        (lambda p: Scene.from_image(p / "disc.png", select="smallest"), "scene.target"),
        (lambda p: Scene.from_image(p / "disc.png", max_pixels=100), "max_pixels"),
        (lambda p: Scene.from_image(np.zeros((0, 4), np.uint8)), "non-empty"),
        (lambda p: Scene.from_polygons([[0, 0], [1, 0]], shape=(10, 10)), "polygons.target"),
    ],
)
def test_bad_scene_input(tmp_path, make, match):
    (tmp_path / "garbage.png").write_bytes(b"not an image at all")
    cv2.imwrite(str(tmp_path / "blank.png"), np.full((20, 20), 128, np.uint8))
    disc = np.full((40, 40), 200, np.uint8)
    cv2.circle(disc, (20, 20), 8, 30, -1)
    cv2.imwrite(str(tmp_path / "disc.png"), disc)
    with pytest.raises(SceneError, match=match) as info:
        make(tmp_path)
    assert "\n" not in str(info.value)
