"""The result document a picture is drawn of (``omplgrasp.result/1``), checked.

:func:`check_result_doc` refuses, in one line naming the key, a document whose
parts that :func:`omplgrasp.render.render_result` reads are not of their type:
the ``render`` command's input is read like every other input.
"""

from __future__ import annotations

import math

from .errors import ConfigError
from .settings.keys import finite_number, is_number

__all__ = ["check_result_doc", "MAX_COORDINATE"]

#: The largest coordinate a result document may hold (cells).
MAX_COORDINATE = 1e6


def _number(v) -> bool:
    """``v`` a number (not a bool), finite and within 1e6."""
    return finite_number(v, MAX_COORDINATE)


def _points(v, n: int | None = None, *, size: int = 2) -> bool:
    """``v`` a list (of ``n`` items, if given) of lists of ``size`` finite numbers within 1e6."""
    return (
        isinstance(v, list)
        and (n is None or len(v) == n)
        and all(isinstance(p, list) and len(p) == size and all(map(_number, p)) for p in v)
    )


def _shape(v) -> bool:
    return (
        isinstance(v, list)
        and len(v) == 2
        and all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in v)
    )


_SCALAR = (is_number, "a number or null")
_SECTIONS = {  # section: {key: (check, what it must be)}, keys checked when present and not null
    "scene": {
        "shape": (_shape, "[rows, columns], two integers > 0"),
        "focus_points": (_points, "a list of [x, y], finite numbers within 1e6"),
    },
    "gripper": {"friction": _SCALAR},
    "stats": {"time_s": _SCALAR},
}
_GRASP_FIELDS = {
    "q": (lambda v: _points([v], size=4), "[x, y, theta, d], finite numbers within 1e6"),
    "stable": (lambda v: isinstance(v, bool), "true or false"),
    "focus_distance": _SCALAR,
    "fingers": (
        lambda v: isinstance(v, list) and len(v) == 2 and all(map(_points, v)),
        "two polygons (lists of [x, y]), finite numbers within 1e6",
    ),
    "palm": (_points, "a polygon (a list of [x, y], finite numbers within 1e6)"),
    "contacts": (
        lambda v: isinstance(v, list) and len(v) == 2 and all(_points(seg, 2) for seg in v),
        "two segments [[x, y], [x, y]], finite numbers within 1e6",
    ),
}


def _quality_ok(quality) -> bool:
    return (
        isinstance(quality, dict)
        and all(finite_number(quality.get(k), math.inf) for k in ("friction", "epsilon"))
        and (quality.get("robust") is None or _number(quality["robust"]))
    )


def check_result_doc(name: str, doc: dict) -> None:
    """Check the parts of a result document (``omplgrasp.result/1``) that a picture reads.

    Each must be of its type: ``planner``, ``status``, ``reason`` and
    ``reason_code`` strings; ``scene``, ``gripper`` and ``stats`` mappings of
    the keys drawn; ``start``, ``path`` and every grasp's ``q`` configurations
    ``[x, y, theta, d]``, and every grasp's polygons and contacts, of finite
    numbers within 1e6 cells; quality records of numbers.  A key that is
    absent or null draws nothing.

    Parameters
    ----------
    name : str
        The document's file, named in the message.
    doc : dict
        The document.

    Raises
    ------
    ConfigError
        One line naming the first key that is not of its type.
    """

    def refuse(key: str, what: str):
        raise ConfigError(f"render: {name!r}: {key} must be {what}")

    def check(record: dict, fields: dict, prefix: str) -> None:
        for key, (ok, what) in fields.items():
            if record.get(key) is not None and not ok(record[key]):
                refuse(prefix + key, what)

    for key in ("planner", "status", "reason", "reason_code"):
        if not isinstance(doc.get(key), (str, type(None))):
            refuse(key, "a string or null")
    for section, fields in _SECTIONS.items():
        if doc.get(section) is not None:
            if not isinstance(doc[section], dict):
                refuse(section, "a mapping or null")
            check(doc[section], fields, section + ".")
    check(
        doc,
        {
            "start": _GRASP_FIELDS["q"],
            "path": (lambda v: _points(v, size=4), "a list of [x, y, theta, d], finite numbers within 1e6"),
        },
        "",
    )
    grasps = doc.get("grasps") or []
    if not isinstance(grasps, list) or not all(isinstance(g, dict) for g in grasps):
        refuse("grasps", "a list of grasp records")
    for i, g in enumerate(grasps):
        check(g, _GRASP_FIELDS, f"grasps[{i}].")
        if g.get("quality") is not None and not _quality_ok(g["quality"]):  # older results have none
            refuse(f"grasps[{i}].quality", "a mapping with numbers friction, epsilon and robust (or null)")
