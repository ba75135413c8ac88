"""Grasps as ``moveit_msgs/Grasp`` records (YAML), for a MoveIt pick pipeline.

:func:`moveit_grasps` turns the grasps of a result document (``omplgrasp.result/1``)
into the fields of ``moveit_msgs/msg/Grasp``, in the order of the result
(DESIGN, "Robot frame"):

- ``grasp_pose`` (``geometry_msgs/PoseStamped``): the grasp's ``ee_pose``, the
  end-effector link's pose (``Grasp.msg``: the pose of the end effector's
  parent link, not of the TCP), in the camera section's frame
  (``header.frame_id``), stamped with the image's time when one is given;
- ``pre_grasp_approach`` / ``post_grasp_retreat``
  (``moveit_msgs/GripperTranslation``): the result's records, the directions in
  ``robot.ee_link`` (the unit vector of ``robot.tool_axes[0]`` and its
  negative) or, with ``robot.directions: base``, in the camera's frame;
- ``pre_grasp_posture`` / ``grasp_posture`` (``trajectory_msgs/JointTrajectory``):
  the two fingers' positions, each half the opening (metres), for the joints
  ``robot.finger_joints``;
- ``grasp_quality``: ``(n - i) / n`` for the ``i``-th of the ``n`` grasps
  exported: in ``(0, 1]``, strictly decreasing along the result's rank order
  (MoveIt tries the highest first);
- ``allowed_touch_objects``: the target's id (``--target-id``, default ``target``).

Grasps without a free straight approach (``pre_grasp`` null) are left out: a
pick pipeline cannot execute them.  :func:`moveit_poses` gives the same grasps
as ``PoseStamped`` mappings of the end-effector link at the grasp, the
pre-grasp and the retreat's end, for stacks that plan the stages themselves
(MoveIt Task Constructor).

:func:`moveit_yaml` writes both as YAML; :func:`write_bag` (and
:func:`bag_output`, the command line's ``--bag DIR``) as ``moveit_msgs/msg/Grasp``
messages on :data:`BAG_TOPIC` and ``geometry_msgs/msg/PoseStamped`` messages on
:data:`POSES_TOPIC` in a ROS 2 bag, with the optional dependency ``rosbags``
(``pip install omplgrasp[ros]``).
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import sqlite3
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from .errors import OutputError
from .io import check_outputs, held_signals, make_folders, remove_empty_folders, write_error

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

__all__ = [
    "BAG_TOPIC",
    "FINGER_JOINTS",
    "GRASP_TYPE",
    "GRIPPER_FRAME",
    "MSG_DEFINITIONS",
    "POSES_TOPIC",
    "POSE_TYPE",
    "bag_output",
    "bag_typestore",
    "check_bag",
    "moveit_grasps",
    "moveit_poses",
    "moveit_yaml",
    "write_bag",
]

#: The frame of the directions of a result written before the ``robot`` section existed.
GRIPPER_FRAME = "gripper"
#: The default finger joints of the postures (``robot.finger_joints``; prismatic, metres
#: from the gripper's centre).
FINGER_JOINTS = ("finger_1_joint", "finger_2_joint")


def _stamp(stamp_ns: int | None) -> dict:
    """``builtin_interfaces/Time`` of nanoseconds (0: "the latest transform")."""
    ns = 0 if stamp_ns is None else int(stamp_ns)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _posture(joints: Sequence[str], width: float, seconds: float) -> dict:
    return {
        "joint_names": list(joints),
        "points": [
            {
                "positions": [width / 2] * len(joints),
                "time_from_start": {"sec": int(seconds), "nanosec": int(round((seconds % 1) * 1e9))},
            }
        ],
    }


def _translation(record: dict, stamp: dict) -> dict:
    x, y, z = record["direction"]
    return {
        "direction": {
            "header": {"stamp": stamp, "frame_id": record.get("frame", GRIPPER_FRAME)},
            "vector": {"x": x, "y": y, "z": z},
        },
        "desired_distance": record["desired_distance"],
        "min_distance": record["min_distance"],
    }


def _pose_stamped(pose: Mapping[str, Any], stamp: dict) -> dict:
    (X, Y, Z), (qx, qy, qz, qw) = pose["position"], pose["orientation"]
    return {
        "header": {"stamp": stamp, "frame_id": pose["frame"]},
        "pose": {
            "position": {"x": X, "y": Y, "z": Z},
            "orientation": {"x": qx, "y": qy, "z": qz, "w": qw},
        },
    }


def _exported(doc: Mapping[str, Any]) -> list[tuple[int, dict]]:
    """``(index in the result, record)`` of the grasps a pick pipeline can execute."""
    return [
        (i, g)
        for i, g in enumerate(doc.get("grasps", []))
        if g.get("pre_grasp") is not None and g.get("pose") is not None
    ]


def _ee(g: Mapping[str, Any], tcp: Mapping[str, Any], tcp_offset: float) -> dict:
    """The end-effector link's pose of a TCP pose of ``g``: ``tcp_offset`` back along the approach."""
    a = np.asarray(g["pose"]["approach"], float)
    return {
        "frame": tcp["frame"],
        "position": [float(c) + 0.0 for c in np.asarray(tcp["position"], float) - tcp_offset * a],
        "orientation": list(tcp["orientation"]),
    }


def moveit_grasps(
    doc: Mapping[str, Any],
    *,
    target_id: str = "target",
    finger_joints: Sequence[str] | None = None,
    stamp_ns: int | None = None,
) -> list[dict[str, Any]]:
    """The grasps of a result document as ``moveit_msgs/Grasp`` mappings.

    Parameters
    ----------
    doc : mapping
        A result document (``omplgrasp.result/1``).
    target_id : str
        ``allowed_touch_objects`` of every grasp.
    finger_joints : sequence of str, optional
        The postures' joints; default the document's ``robot.finger_joints``
        (:data:`FINGER_JOINTS` without one).
    stamp_ns : int, optional
        The image's time (nanoseconds since the epoch) for every header; 0
        ("the latest transform") by default.

    Returns
    -------
    list of dict
        One mapping of the message's fields per grasp with a pre-grasp and a
        pose, in the result's order; ``id`` is ``grasp_<index in the result>``.
    """
    robot = doc.get("robot") or {}
    joints = list(finger_joints or robot.get("finger_joints") or FINGER_JOINTS)
    stamp = _stamp(stamp_ns)
    chosen = _exported(doc)
    out = []
    for rank, (i, g) in enumerate(chosen):
        ee = g.get("ee_pose") or g["pose"]
        out.append(
            {
                "id": f"grasp_{i}",
                "pre_grasp_posture": _posture(joints, g["pre_grasp"]["width_m"], 0.5),
                "grasp_posture": _posture(joints, g["width_m"], 1.0),
                "grasp_pose": _pose_stamped(ee, stamp),
                "grasp_quality": (len(chosen) - rank) / len(chosen),
                "pre_grasp_approach": _translation(g["pre_grasp_approach"], stamp),
                "post_grasp_retreat": _translation(g["post_grasp_retreat"], stamp),
                "max_contact_force": 0.0,
                "allowed_touch_objects": [target_id],
            }
        )
    return out


def moveit_poses(doc: Mapping[str, Any], *, stamp_ns: int | None = None) -> list[dict[str, Any]]:
    """The grasps of :func:`moveit_grasps` as ``PoseStamped`` mappings of the end-effector link.

    Parameters
    ----------
    doc : mapping
        A result document (``omplgrasp.result/1``).
    stamp_ns : int, optional
        As for :func:`moveit_grasps`.

    Returns
    -------
    list of dict
        Per grasp, in the same order: ``id`` and the ``geometry_msgs/PoseStamped``
        mappings ``grasp`` (the grasp's ``ee_pose``), ``pre_grasp`` and
        ``retreat`` (the TCP poses of its ``pre_grasp`` and ``retreat``
        records, moved back by ``robot.tcp_offset`` along the approach: the
        end-effector link there).
    """
    offset = float((doc.get("robot") or {}).get("tcp_offset", 0.0))
    stamp = _stamp(stamp_ns)
    out = []
    for i, g in _exported(doc):
        ee = g.get("ee_pose") or g["pose"]
        pre = (g["pre_grasp"] or {}).get("pose")
        back = (g.get("retreat") or {}).get("pose")
        out.append(
            {
                "id": f"grasp_{i}",
                "grasp": _pose_stamped(ee, stamp),
                "pre_grasp": None if pre is None else _pose_stamped(_ee(g, pre, offset), stamp),
                "retreat": None if back is None else _pose_stamped(_ee(g, back, offset), stamp),
            }
        )
    return out


def moveit_yaml(
    doc: Mapping[str, Any],
    *,
    target_id: str = "target",
    finger_joints: Sequence[str] | None = None,
    stamp_ns: int | None = None,
) -> str:
    """:func:`moveit_grasps` and :func:`moveit_poses` as a YAML document: ``{grasps: [...], poses: [...]}``.

    Parameters
    ----------
    doc : mapping
        A result document (``omplgrasp.result/1``).
    target_id, finger_joints, stamp_ns
        As for :func:`moveit_grasps`.

    Returns
    -------
    str
        The YAML text, keys in the message's order.
    """
    grasps = moveit_grasps(doc, target_id=target_id, finger_joints=finger_joints, stamp_ns=stamp_ns)
    poses = moveit_poses(doc, stamp_ns=stamp_ns)
    return yaml.safe_dump({"grasps": grasps, "poses": poses}, sort_keys=False)


# -- ROS 2 bag ------------------------------------------------------------------------------------
#: The topic of the grasps in a bag, and their message type.
BAG_TOPIC = "/omplgrasp/grasps"
GRASP_TYPE = "moveit_msgs/msg/Grasp"
#: The topic of the end-effector poses (grasp, pre-grasp, retreat of each grasp, in turn).
POSES_TOPIC = "/omplgrasp/grasp_poses"
POSE_TYPE = "geometry_msgs/msg/PoseStamped"

#: The ``.msg`` definitions of the moveit_msgs types (not in rosbags' typestores);
#: geometry_msgs and trajectory_msgs are.
MSG_DEFINITIONS = {
    "moveit_msgs/msg/GripperTranslation": """\
# defines a translation for the gripper, used in pickup or place tasks
# for example for lifting an object off a table or approaching the table for placing

# the direction of the translation
geometry_msgs/Vector3Stamped direction

# the desired translation distance
float32 desired_distance

# the min distance that must be considered feasible before the
# grasp is even attempted
float32 min_distance
""",
    GRASP_TYPE: """\
# This message contains a description of a grasp that would be used
# with a particular end-effector to grasp an object, including how to
# approach it, grip it, etc.  This message does not contain any
# information about a "grasp point" (a position ON the object).
# Whatever generates this message should have already combined
# information about grasp points with information about the geometry
# of the end-effector to compute the grasp_pose in this message.

# A name for this grasp
string id

# The internal posture of the hand for the pre-grasp
# only positions are used
trajectory_msgs/JointTrajectory pre_grasp_posture

# The internal posture of the hand for the grasp
# positions and efforts are used
trajectory_msgs/JointTrajectory grasp_posture

# The position of the end-effector for the grasp.  This is the pose of
# the "parent_link" of the end-effector, not actually the pose of any
# link *in* the end-effector.  Typically this would be the pose of the
# most distal wrist link before the hand (end-effector) links began.
geometry_msgs/PoseStamped grasp_pose

# The estimated probability of success for this grasp, or some other
# measure of how "good" it is.
float64 grasp_quality

# The approach direction to take before picking an object
GripperTranslation pre_grasp_approach

# The retreat direction to take after a grasp has been completed (object is attached)
GripperTranslation post_grasp_retreat

# The retreat motion to perform when releasing the object; this information
# is not necessary for the grasp itself, but when releasing the object,
# the information will be necessary. The grasp used to perform a pickup
# is returned as part of the result, so this information is available for
# later use.
GripperTranslation post_place_retreat

# the maximum contact force to use while grasping (<=0 to disable)
float32 max_contact_force

# an optional list of obstacles that we have semantic information about
# and that can be touched/pushed/moved in the course of grasping
string[] allowed_touch_objects
""",
}


def _rosbags(label: str = "omplgrasp.export"):
    """The ``rosbags`` package, or a one-line :class:`OutputError` saying how to install it."""
    try:
        import rosbags.rosbag2
        import rosbags.typesys
    except ImportError:
        raise OutputError(
            f"{label}: needs the optional package rosbags; pip install omplgrasp[ros]"
        ) from None
    return rosbags


def bag_typestore() -> Typestore:
    """rosbags' latest ROS 2 typestore with :data:`MSG_DEFINITIONS` registered.

    Returns
    -------
    rosbags.typesys.store.Typestore

    Raises
    ------
    OutputError
        If ``rosbags`` is not installed.
    """
    typesys = _rosbags().typesys
    store = typesys.get_typestore(typesys.Stores.LATEST)
    types = {}
    for name, text in MSG_DEFINITIONS.items():
        types.update(typesys.get_types_from_msg(text, name))
    store.register(types)
    return store


def _message(store, msgtype: str, value: Mapping):
    """A message of ``store``'s class ``msgtype`` from a mapping of its fields (as
    :func:`moveit_grasps` gives them); a field not in the mapping gets its zero value."""
    from rosbags.interfaces import Nodetype

    def field(desc, v):
        kind, arg = desc
        if kind == Nodetype.NAME:
            return _message(store, arg, v or {})
        if kind == Nodetype.BASE:
            if v is not None:
                return v
            return "" if arg[0] in ("string", "wstring") else False if arg[0] == "bool" else 0
        (sub_kind, sub_arg), length = arg  # an array (fixed length) or a sequence
        items = list(v) if v is not None else [None] * (length if kind == Nodetype.ARRAY else 0)
        if sub_kind == Nodetype.BASE and sub_arg[0] not in ("string", "wstring"):
            dtype = {"byte": np.uint8, "char": np.uint8, "bool": np.bool_}.get(sub_arg[0], sub_arg[0])
            return np.array([0 if x is None else x for x in items], dtype=dtype)
        return [field((sub_kind, sub_arg), x) for x in items]

    _, fields = store.fielddefs[msgtype]
    return store.types[msgtype](**{name: field(desc, value.get(name)) for name, desc in fields})


def check_bag(
    path: str | os.PathLike,
    outputs: Mapping[str, str | os.PathLike | None] | None = None,
    inputs: Mapping[str, str | os.PathLike | None] | None = None,
    *,
    label: str = "path",
) -> None:
    """Refuse, before any work, a bag that cannot be written.

    Parameters
    ----------
    path : path-like
        The bag's folder.
    outputs, inputs : mapping of option to path, optional
        The run's other outputs and its inputs (:func:`omplgrasp.io.check_outputs`),
        which ``path`` must not be.
    label : str
        What ``path`` is called in a message: the parameter (default), or the
        command line's option (``--bag``).

    Raises
    ------
    OutputError
        One line: ``rosbags`` missing, ``path`` already there (a bag is a new
        folder, never merged into or replaced), in a folder that cannot be
        written, or one of ``outputs`` or ``inputs``.
    """
    _rosbags(label)
    if os.path.lexists(path):
        raise OutputError(
            f"{label}: {os.fspath(path)!r} already exists; a bag is written as a new folder: "
            "choose a new name or remove the old bag"
        )
    check_outputs({**(outputs or {}), label: path}, inputs)
    bag = Path(os.path.realpath(path))
    for other, out in (outputs or {}).items():
        if out is None or str(out) == "-":
            continue
        real = Path(os.path.realpath(out))
        if real.is_relative_to(bag):
            raise OutputError(
                f"{other}: {os.fspath(out)!r} lies inside the bag folder {os.fspath(path)!r} ({label}); "
                f"a bag is a new folder of its own: write {other} outside it"
            )
        if bag.is_relative_to(real):
            raise OutputError(
                f"{label}: {os.fspath(path)!r} lies under the {other} output {os.fspath(out)!r}; "
                "give the bag a folder of its own"
            )


def _bag_error(label: str, path: str, exc: Exception) -> OutputError:
    """One line for an error of the bag's writer: an OSError, or the database's own
    (sqlite3: "database or disk is full") or rosbags' that name no errno."""
    if isinstance(exc, OSError):
        return write_error(label, path, exc)
    why = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
    full = "full" in why or "space" in why
    fix = "free some space or write to another disk" if full else "check the path or choose another one"
    return OutputError(f"{label}: cannot write {path!r} ({why[:200]}); {fix}")


@contextlib.contextmanager
def bag_output(
    doc: Mapping[str, Any],
    path: str | os.PathLike | None,
    *,
    topic: str = BAG_TOPIC,
    target_id: str = "target",
    timestamp: int | None = None,
    label: str = "path",
    stamp_ns: int | None = None,
) -> Iterator[Path | None]:
    """Write the bag of :func:`write_bag`, then run the block; if the block raises, remove the bag.

    The bag is written complete into a hidden folder beside ``path`` and renamed
    into place, so ``path`` never holds half a bag; the block (the writing of the
    run's other outputs) then decides: on its failure, or on a signal, the bag
    goes again.

    Parameters
    ----------
    doc : mapping
        A result document (``omplgrasp.result/1``).
    path : path-like or None
        The bag's folder (:func:`check_bag`); None writes nothing.
    topic, target_id, timestamp, stamp_ns
        As for :func:`write_bag`.
    label : str
        What ``path`` is called in a message: the parameter (default), or the
        command line's option (``--bag``).

    Yields
    ------
    Path or None
        The bag's absolute path; None when ``path`` is None.

    Raises
    ------
    OutputError
        As for :func:`write_bag`.
    """
    if path is None:
        yield None
        return
    check_bag(path, label=label)
    target = Path(os.path.abspath(path))
    made: list[Path] = []
    staging = target.with_name(f".{target.name}.{secrets.token_hex(4)}.tmp")
    placed = False
    try:
        try:
            make_folders(target.parent, made)
            staging.mkdir(mode=0o700)
            _write_bag(doc, staging / target.name, topic, target_id, timestamp, stamp_ns)
        except (OSError, sqlite3.Error, _rosbags(label).rosbag2.WriterError) as exc:
            raise _bag_error(label, os.fspath(path), exc) from None
        with held_signals():
            if os.path.lexists(target):  # made since the check
                raise OutputError(f"{label}: {os.fspath(path)!r} appeared since the check; not replaced")
            os.rename(staging / target.name, target)
            placed = True
        staging.rmdir()
        yield target
    except BaseException:
        with held_signals():
            if placed:
                shutil.rmtree(target, ignore_errors=True)
            shutil.rmtree(staging, ignore_errors=True)
            remove_empty_folders(made)
        raise


def write_bag(
    doc: Mapping[str, Any],
    path: str | os.PathLike,
    *,
    topic: str = BAG_TOPIC,
    target_id: str = "target",
    timestamp: int | None = None,
    stamp_ns: int | None = None,
) -> Path:
    """Write the grasps of a result document as a ROS 2 bag (rosbags' default storage, sqlite3).

    Parameters
    ----------
    doc : mapping
        A result document (``omplgrasp.result/1``).
    path : path-like
        The bag's folder; it must not exist (:func:`check_bag`).  Written complete
        or not at all.
    topic : str
        The topic of the ``moveit_msgs/msg/Grasp`` messages, one per grasp of
        :func:`moveit_grasps`, in rank order (``post_place_retreat`` zero); the
        ``PoseStamped`` messages of :func:`moveit_poses` go on :data:`POSES_TOPIC`,
        three per grasp (grasp, pre-grasp, retreat).
    target_id : str
        ``allowed_touch_objects`` of every grasp.
    timestamp : int, optional
        Bag time (ns) of the first message, the next ones 1 ns apart; default now.
    stamp_ns : int, optional
        The image's time (ns) in every header; 0 ("the latest transform") by default.

    Returns
    -------
    Path
        The bag's folder.

    Raises
    ------
    OutputError
        ``rosbags`` missing, ``path`` already there or not writable.
    """
    label = "write_bag: path"  # a library call's messages name its parameter, not an option
    with bag_output(
        doc, path, topic=topic, target_id=target_id, timestamp=timestamp, stamp_ns=stamp_ns, label=label
    ) as out:
        return out


def _write_bag(
    doc: Mapping[str, Any],
    path: Path,
    topic: str,
    target_id: str,
    timestamp: int | None,
    stamp_ns: int | None = None,
) -> None:
    rosbag2 = _rosbags().rosbag2
    store = bag_typestore()
    start = time.time_ns() if timestamp is None else int(timestamp)
    with rosbag2.Writer(path, version=rosbag2.Writer.VERSION_LATEST) as writer:
        conn = writer.add_connection(topic, GRASP_TYPE, typestore=store)
        for i, grasp in enumerate(moveit_grasps(doc, target_id=target_id, stamp_ns=stamp_ns)):
            data = store.serialize_cdr(_message(store, GRASP_TYPE, grasp), GRASP_TYPE)
            writer.write(conn, start + i, data)
        poses = writer.add_connection(POSES_TOPIC, POSE_TYPE, typestore=store)
        t = start
        for record in moveit_poses(doc, stamp_ns=stamp_ns):
            for key in ("grasp", "pre_grasp", "retreat"):
                if record[key] is not None:
                    writer.write(
                        poses, t, store.serialize_cdr(_message(store, POSE_TYPE, record[key]), POSE_TYPE)
                    )
                    t += 1
