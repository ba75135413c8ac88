"""``parse_config``: a config mapping checked, section by section, into a :class:`Config`.

The sections' keys are declared in :mod:`omplgrasp.config.schema`; each is read
by :meth:`~omplgrasp.settings.keys.Section.read` and every problem is reported
at once (:class:`~omplgrasp.settings.messages.Problems`).
"""

from __future__ import annotations

import difflib
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .. import planners
from ..errors import ConfigError
from ..planners import PLANNERS
from ..settings.keys import Context
from ..settings.messages import Problems
from ..settings.types import (
    CameraConfig,
    FieldsConfig,
    GripperConfig,
    OutputConfig,
    PlannerConfig,
    QualityConfig,
    RobotConfig,
    SceneConfig,
    TranslationConfig,
)
from . import schema
from .schema import TOP_KEYS
from .yamlio import apply_override, plain_value, read_yaml, set_key


@dataclass(frozen=True)
class Config:
    """A checked config.  Lengths are already in cells."""

    scene: SceneConfig
    gripper: GripperConfig
    fields: FieldsConfig
    start: tuple[float, float, float, float] | None
    planner: PlannerConfig
    output: OutputConfig
    units: str = "px"
    path: str | None = None  # the config file, if any
    quality: QualityConfig = field(default_factory=QualityConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    approach: TranslationConfig = field(default_factory=TranslationConfig)
    retreat: TranslationConfig = field(default_factory=TranslationConfig)
    #: the robot's tool (``approach`` resolved by :func:`parse_config`; None: by the gripper's palm)
    robot: RobotConfig = field(default_factory=RobotConfig)

    def with_planner(self, name: str, **changes: Any) -> Config:
        """This config with the planner ``name`` and the :class:`PlannerConfig`
        fields in ``changes`` (``params={...}``, ``time_limit=...``) replaced."""
        return replace(self, planner=replace(self.planner, name=name, **changes))

    @classmethod
    def from_dict(cls, raw: Mapping, **keywords: Any) -> Config:
        """The checked config of a mapping of sections, as a YAML file holds them
        (relative paths from the working folder), with the entries of
        ``keywords`` (:func:`config_mapping`) over it.  ``scene.image``,
        ``scene.target_mask`` and ``scene.obstacle_mask`` may be arrays: a camera
        frame needs no file."""
        return parse_config(config_mapping(raw, **keywords))


#: :func:`config_mapping` keywords that are entries of the ``scene`` section.
SCENE_KEYWORDS = (
    "image",
    "polygons",
    "resolution_m",
    "focus",
    "exclude_contour",
    "segmentation",
    "max_pixels",
)


def config_mapping(raw: Mapping | None = None, **keywords) -> dict:
    """A config mapping: ``raw`` with the entries ``keywords`` give over it.

    A keyword is a top-level section (``gripper={...}``, ``start=[...]``,
    ``planner="rrtconnect"`` for ``{name: ...}``, ...; a mapping is merged
    into the section, key by key) or an entry of ``scene``: ``image``,
    ``polygons``, ``resolution_m``, ``focus``, ... (:data:`SCENE_KEYWORDS`);
    ``target`` is ``scene.target_mask`` when it is an array and the target
    selection (``"center"``, ``{"point": [x, y]}``, ...) otherwise;
    ``obstacles`` is ``scene.obstacle_mask``.
    """
    out = {k: dict(v) if isinstance(v, Mapping) else v for k, v in (raw or {}).items()}
    scene = dict(out.get("scene") or {})
    for key, value in keywords.items():
        if key == "target":
            scene["target_mask" if isinstance(value, np.ndarray) else "target"] = value
        elif key == "obstacles":
            scene["obstacle_mask"] = value
        elif key in SCENE_KEYWORDS:
            scene[key] = value
        elif key in TOP_KEYS:
            if key == "planner" and isinstance(value, str):
                value = {"name": value}
            if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
                value = {**out[key], **value}
            out[key] = dict(value) if isinstance(value, Mapping) else value
        else:
            allowed = ["target", "obstacles", *SCENE_KEYWORDS, *TOP_KEYS]
            near = difflib.get_close_matches(key, allowed, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else f"; give one of {', '.join(allowed)}"
            raise ConfigError(f"{key}: unknown keyword{hint}")
    if scene:
        out["scene"] = scene
    return out


def planner_names() -> list[str]:
    """The planners of the registry (``potential_bfs`` and OMPL's); ``planner.name``
    also takes ``antipodal_<name>`` for each OMPL planner (:func:`pipeline_names`)."""
    return sorted(PLANNERS)


def pipeline_names() -> list[str]:
    """Every value of ``planner.name``."""
    return planners.pipeline_names()


def parse_config(raw: Any, *, path: str | os.PathLike | None = None) -> Config:
    """Check a config mapping (as loaded from YAML) and build a :class:`Config`."""
    p = Problems()
    base = Path(path).resolve().parent if path is not None else None
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise ConfigError(f"config: the top level must be a mapping of sections, got {type(raw).__name__}")
    raw = _plain_config(raw)
    for k in raw:
        if k not in TOP_KEYS:
            p.unknown("", str(k), TOP_KEYS)
    units = schema.UNITS.read(p, "units", raw.get("units", "px"), Context()) or "px"
    ctx = Context(base=base, units=units)
    scene = schema.SCENE.read(p, raw.get("scene"), ctx)  # sets ctx.scale from scene.resolution_m
    gripper = schema.GRIPPER.read(p, raw.get("gripper"), ctx)
    fields_cfg = schema.FIELDS.read(p, raw.get("fields"), ctx)
    start = schema.build_start(p, raw.get("start"), gripper, ctx)
    planner = schema.PLANNER.read(p, raw.get("planner"), ctx)
    output = schema.OUTPUT.read(p, raw.get("output"), ctx)
    quality = schema.QUALITY.read(p, raw.get("quality"), ctx)
    camera = schema.CAMERA.read(p, raw.get("camera"), ctx)
    approach = schema.APPROACH.read(p, raw.get("approach"), ctx)
    retreat = schema.RETREAT.read(p, raw.get("retreat"), ctx)
    robot = schema.ROBOT.read(p, raw.get("robot"), ctx)
    if robot.approach is None:  # a gripper without a palm in the plane picks from above
        robot = replace(robot, approach="top_down" if gripper.palm_thickness == 0 else "planar")
    p.raise_if_any()
    return Config(
        scene,
        gripper,
        fields_cfg,
        start,
        planner,
        output,
        units,
        str(path) if path is not None else None,
        quality,
        camera,
        approach,
        retreat,
        robot,
    )


#: ``scene`` keys whose value may be an array, kept as it is: a camera frame, bitmaps.
ARRAY_KEYS = frozenset({"image", "target_mask", "obstacle_mask"})


def _plain_config(raw: Mapping) -> dict:
    """``raw`` with numpy arrays and scalars as the lists and numbers YAML would give
    (``start=np.array([...])``, a transform as an array, ...), but for the arrays of
    :data:`ARRAY_KEYS`."""
    out = {k: v if k == "scene" else plain_value(v) for k, v in raw.items()}
    scene = raw.get("scene")
    if isinstance(scene, Mapping):
        out["scene"] = {
            k: v if k in ARRAY_KEYS and isinstance(v, np.ndarray) else plain_value(v)
            for k, v in scene.items()
        }
    return out


def load_config(path: str | os.PathLike, overrides: Mapping[str, Any] | list[str] | None = None) -> Config:
    """Read, override and check a YAML config.

    ``overrides`` is a mapping ``{"planner.name": "rrtstar"}`` of values or a
    list of ``"KEY=VALUE"`` strings (YAML values), as ``--set`` takes them.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise ConfigError(
            f"config: {type(path).__name__} is not the path of a YAML config; "
            "for a dict of values use omplgrasp.config.parse_config"
        )
    raw = read_yaml(path)
    if isinstance(overrides, Mapping):
        for key, value in overrides.items():
            if not isinstance(key, str):
                raise ConfigError(
                    f"overrides: the key {key!r} is not a dotted config key like 'planner.name'"
                )
            set_key(raw, key, plain_value(value))
    elif overrides:
        for item in overrides:
            apply_override(raw, item)
    return parse_config(raw, path=path)
