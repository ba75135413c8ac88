"""The ``robot`` section of a config: how the robot's tool is described (DESIGN,
"Robot frame"), its keys declared as :mod:`omplgrasp.config.schema` declares the others."""

from __future__ import annotations

import math
from dataclasses import MISSING, fields
from typing import Any

from ..settings.keys import Context, Key, Number, OneOf, Section, finite_number, frame_name, is_number
from ..settings.messages import Problems, shown_value
from ..settings.types import RobotConfig


def _defaults(cls) -> dict:
    return {f.name: f.default if f.default_factory is MISSING else f.default_factory() for f in fields(cls)}


# -- robot ---------------------------------------------------------------------------------------
#: The tool axes ``robot.tool_axes`` names.
TOOL_AXES = ("x", "y", "z")


def _tool_axes(p: Problems, key: str, v: Any, ctx: Context) -> Any:
    if (
        not isinstance(v, (list, tuple))
        or len(v) != 2
        or not all(isinstance(a, str) and a in TOOL_AXES for a in v)
        or v[0] == v[1]
    ):
        p.add(
            f"{key}: {shown_value(v)} must be two different axes of x, y, z: [approach, closing], like [z, y]"
        )
        return None
    return (v[0], v[1])


def _joints(p: Problems, key: str, v: Any, ctx: Context) -> Any:
    if (
        not isinstance(v, (list, tuple))
        or len(v) != 2
        or not all(isinstance(j, str) and j.strip() and len(j) <= 256 for j in v)
        or v[0] == v[1]
    ):
        p.add(f"{key}: {shown_value(v)} must be the names of the two finger joints, [finger_1, finger_2]")
        return None
    return (v[0], v[1])


def _yaw_limits(p: Problems, key: str, v: Any, ctx: Context) -> Any:
    """``[lo, hi]`` radians with ``hi - lo >= pi`` (one of theta, theta + pi always lies in it)."""
    if (
        not isinstance(v, (list, tuple))
        or len(v) != 2
        or not all(is_number(a) and finite_number(a, 4 * math.pi) for a in v)
    ):
        p.add(f"{key}: {shown_value(v)} must be [lo, hi], radians within -4 pi .. 4 pi")
        return None
    lo, hi = float(v[0]), float(v[1])
    if hi - lo < math.pi - 1e-9:
        p.add(
            f"{key}: {shown_value(v)} must span at least pi ({math.pi:.5f}) radians: one of a grasp's two "
            "yaws (theta, theta + pi) must lie in it"
        )
        return None
    return (lo, hi)


ROBOT = Section(
    "robot",
    (
        Key(
            "approach",
            OneOf(("planar", "top_down"), "planar or top_down", strings=True),
            "`planar` (the tool approaches in the table plane) or `top_down` (from above, along -Z); "
            "default `top_down` when `gripper.palm_thickness` is 0, else `planar`",
            default="",
        ),
        Key(
            "tool_axes",
            _tool_axes,
            "the tool axes along the approach and the closing directions; the third completes a "
            "right-handed frame",
        ),
        Key(
            "tcp_offset",
            Number(nonneg=True, hi=10.0, unit=" m"),
            "metres from the end-effector link's origin to the TCP, along the approach",
        ),
        Key("ee_link", frame_name, "the end-effector link: frame of the MoveIt directions"),
        Key(
            "directions",
            OneOf(("ee_link", "base"), "ee_link or base", strings=True),
            "frame of `pre_grasp_approach` and `post_grasp_retreat`: `ee_link`, or `base` (`camera.frame`)",
        ),
        Key("finger_joints", _joints, "the joints of the MoveIt postures (half the width each)"),
        Key(
            "yaw_limits",
            _yaw_limits,
            "radians: the allowed yaw of the closing axis about the table normal; of theta and "
            "theta + pi the one in it nearest the start's; must span at least pi",
            default="[-3.14159, 3.14159]",
        ),
    ),
    lambda p, got, ctx: RobotConfig(**got),
    help='how the robot\'s tool is described (see "Robot frame" below)',
    given_order=True,
    defaults=_defaults(RobotConfig),
)
