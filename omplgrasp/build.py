"""What a config describes, built: its scene (on the camera's grid, or rectified
onto the table's metric grid by a homography), its gripper and the robot frame
of the grasps' poses; and a config restated on a rectified scene's grid."""

from __future__ import annotations

import dataclasses

import numpy as np
import shapely

from .config import Config
from .errors import ConfigError, SceneError
from .frames import RobotFrame, Tool
from .gripper import Gripper
from .imageio import to_gray8
from .rectify import Rectification
from .scene import Scene, as_geometry, as_mask, rasterize, rasterize_into, read_image

__all__ = ["build_gripper", "build_scene", "grid_config", "grid_start", "robot_frame"]


def build_scene(cfg: Config) -> Scene:
    """The scene of a config: its image segmented, its masks or its polygons rasterised.

    With a 3 x 3 ``camera.transform`` (a homography of the table plane) the
    scene lies on the table's metric grid (:class:`omplgrasp.rectify.Rectification`):
    the image or masks are warped onto it, polygons, focus points, contour boxes
    and the target's point map to it, and the cells the camera does not see
    are obstacles.

    Parameters
    ----------
    cfg : Config

    Returns
    -------
    Scene
    """
    s = cfg.scene
    H = _homography(cfg)
    if H is not None:
        return _rectified_scene(cfg, H)
    common = dict(focus=s.focus, exclude_contour=s.exclude_contour, resolution_m=s.resolution_m)
    if s.image is not None:
        return Scene.from_image(s.image, select=s.target, max_pixels=s.max_pixels, **s.segmentation, **common)
    if s.target_mask is not None:
        target = _mask(s.target_mask, "scene.target_mask", s.max_pixels)
        obstacles = (
            None if s.obstacle_mask is None else _mask(s.obstacle_mask, "scene.obstacle_mask", s.max_pixels)
        )
        return Scene.from_masks(target, obstacles, **common)
    poly = s.polygons
    assert poly is not None  # one source is given (the config's check)
    scale = poly["scale"]
    return Scene.from_polygons(
        _scaled(poly["target"], scale, "scene.polygons.target"),
        [_scaled(o, scale, f"scene.polygons.obstacles[{i}]") for i, o in enumerate(poly["obstacles"])],
        shape=tuple(poly["shape"]),
        **common,
    )


def _mask(v, key: str, max_pixels: int):
    return v if isinstance(v, np.ndarray) else read_image(v, max_pixels=max_pixels, key=key)


def _homography(cfg: Config) -> np.ndarray | None:
    """The camera's homography (3 x 3, not affine), or None."""
    t = cfg.camera.transform
    if t is None or len(t) == 2 or tuple(t[2]) == (0.0, 0.0, 1.0):
        return None
    return np.array(t, float)


def _grid_boxes(rect, boxes) -> tuple:
    """The bounding boxes on the grid of ``rect`` of the images of image boxes ``[x0, y0, x1, y1]``."""
    out = []
    for x0, y0, x1, y1 in boxes:
        gx, gy = rect.points([x0, x1, x1, x0], [y0, y0, y1, y1])
        out.append((float(gx.min()), float(gy.min()), float(gx.max()), float(gy.max())))
    return tuple(out)


def _rectified_scene(cfg: Config, H: np.ndarray) -> Scene:
    """:func:`build_scene` on the table's metric grid of the homography ``H``."""
    s = cfg.scene
    if s.image is not None:
        raw = s.image if isinstance(s.image, np.ndarray) else _mask(s.image, "scene.image", s.max_pixels)
        gray = to_gray8(raw)
        source_shape = gray.shape
    elif s.target_mask is not None:
        target = as_mask(_mask(s.target_mask, "scene.target_mask", s.max_pixels), "scene.target_mask")
        source_shape = target.shape
    else:
        assert s.polygons is not None  # one source is given (the config's check)
        source_shape = tuple(s.polygons["shape"])
    horizon = RobotFrame("camera", tuple(map(tuple, H))).horizon_problem(source_shape)
    if horizon is not None:
        raise ConfigError(f"camera.transform: {horizon}")
    rect = Rectification.of(H, source_shape, s.resolution_m, s.max_pixels)
    focus = s.focus if s.focus == "centroid" else [rect.point(x, y) for x, y in s.focus]
    boxes = _grid_boxes(rect, s.exclude_contour)
    if s.image is not None:
        select = s.target
        if isinstance(select, dict) and "point" in select:
            select = {"point": list(rect.point(*select["point"]))}
        fill = float(np.median(gray))  # background: the segmentation's minority class is the objects
        scene = Scene.from_image(
            rect.warp(gray, nearest=False, fill=fill),
            select=select,
            **s.segmentation,
            focus=focus,
            exclude_contour=boxes,
            resolution_m=s.resolution_m,
        )
    elif s.target_mask is not None:
        obstacles = None
        if s.obstacle_mask is not None:
            obstacles = as_mask(
                _mask(s.obstacle_mask, "scene.obstacle_mask", s.max_pixels), "scene.obstacle_mask"
            )
            if obstacles.shape != target.shape:
                raise SceneError(
                    f"scene.obstacle_mask: shape {obstacles.shape[1]}x{obstacles.shape[0]} differs "
                    f"from scene.target_mask {target.shape[1]}x{target.shape[0]}; give masks of one size"
                )
        warped = rect.warp(target, nearest=True, fill=0)
        if not warped.any():
            raise SceneError("scene.target_mask: the target covers no cell of the table-plane grid")
        scene = Scene.from_masks(
            warped,
            None if obstacles is None else rect.warp(obstacles, nearest=True, fill=0),
            focus=focus,
            exclude_contour=boxes,
            resolution_m=s.resolution_m,
        )
    else:
        poly = s.polygons
        assert poly is not None
        scale = poly["scale"]

        def on_grid(geom, key):
            return shapely.transform(
                _scaled(geom, scale, key), lambda xy: np.column_stack(rect.points(*xy.T))
            )

        t = rasterize(on_grid(poly["target"], "scene.polygons.target"), rect.shape)
        o = np.zeros(rect.shape, bool)
        for i, g in enumerate(poly["obstacles"]):
            rasterize_into(on_grid(g, f"scene.polygons.obstacles[{i}]"), o)
        if not t.any():
            raise SceneError("scene.polygons.target: covers no cell centre of the table-plane grid")
        scene = Scene.from_masks(t, o, focus=focus, exclude_contour=boxes, resolution_m=s.resolution_m)
    unseen = ~rect.visible() & ~scene.target  # the camera does not see there: not free
    return dataclasses.replace(scene, obstacles=scene.obstacles | unseen, rectification=rect)


def _scaled(geom, scale: float, key: str):
    return as_geometry(geom, key, scale)


def build_gripper(cfg: Config) -> Gripper:
    """The gripper of a config's ``gripper`` section.

    Parameters
    ----------
    cfg : Config

    Returns
    -------
    Gripper
    """
    g = cfg.gripper
    return Gripper(
        finger_length=g.finger_length,
        finger_thickness=g.finger_thickness,
        palm_thickness=g.palm_thickness,
        min_opening=g.min_opening,
        max_opening=g.max_opening,
        face_points=g.face_points,
        finger_polygon=g.finger_polygon,
    )


def grid_start(start, scene: Scene):
    """A config's ``start`` on the grid of ``scene``: as it is, or mapped from the
    camera image onto a rectified scene's grid (:class:`omplgrasp.rectify.Rectification`:
    the position exactly, ``theta`` as the image direction runs there, ``d`` kept,
    the gripper's lengths being cells of ``resolution_m`` already).

    Parameters
    ----------
    start : tuple or None
        ``(x, y, theta, d)``, ``("auto", None)`` or ``("auto", (x, y, theta))``.
    scene : Scene

    Returns
    -------
    tuple or None
        Of the same kind.
    """
    rect = scene.rectification
    if rect is None or start is None:
        return start
    if start[0] == "auto":
        if start[1] is None:
            return start
        x, y, theta = start[1]
        return ("auto", (*rect.point(x, y), rect.angle(x, y, theta)))
    x, y, theta, d = start
    return (*rect.point(x, y), rect.angle(x, y, theta), d)


def grid_config(cfg: Config, scene: Scene) -> Config:
    """``cfg`` restated on the grid of ``scene``.

    Of a rectified scene: its target and obstacles as the scene's masks, its
    points mapped (:func:`grid_start`) and ``camera.transform`` the grid's
    affine map, so that a scene made of the grid's masks is not rectified
    again; else ``cfg`` itself.

    Parameters
    ----------
    cfg : Config
    scene : Scene
        :func:`build_scene` of ``cfg``.

    Returns
    -------
    Config
    """
    rect = scene.rectification
    if rect is None:
        return cfg
    s = cfg.scene
    target = s.target
    if isinstance(target, dict) and "point" in target:
        target = {"point": list(rect.point(*target["point"]))}
    return dataclasses.replace(
        cfg,
        scene=dataclasses.replace(
            s,
            image=None,
            polygons=None,
            target_mask=scene.target,
            obstacle_mask=scene.obstacles,
            target=target,
            focus=scene.focus_points if s.focus != "centroid" else "centroid",
            exclude_contour=(),
        ),
        camera=dataclasses.replace(cfg.camera, transform=rect.grid_transform),
        start=grid_start(cfg.start, scene),
    )


def robot_frame(cfg: Config, scene: Scene) -> RobotFrame:
    """The frame of the grasps' poses on ``scene``: the ``camera`` section's, with the ``robot``
    section's tool (:meth:`omplgrasp.frames.Tool.of`).

    Parameters
    ----------
    cfg : Config
        Its ``camera``, ``robot`` and ``gripper.palm_thickness``.
    scene : Scene
        A scene rectified by a homography (:attr:`Scene.grid_transform`) maps
        its cells to the frame by that affine map.

    Returns
    -------
    RobotFrame
    """
    tool = Tool.of(cfg.robot, cfg.gripper.palm_thickness)
    frame = RobotFrame.of(cfg.camera, scene.resolution_m, tool)
    if scene.grid_transform is not None:
        frame = dataclasses.replace(frame, transform=scene.grid_transform)
    return frame
