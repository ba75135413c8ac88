"""The configuration reference, docs/CONFIGURATION.md, made from the declarations of
:mod:`omplgrasp.config.schema` and the parameter table of the paper's planner (a test
checks that the committed file is the one made here).

Regenerate it with ``python -m omplgrasp.config.doc docs/CONFIGURATION.md``.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

from ..planners.potential_bfs import parameters_table
from ..settings.keys import Key, Section
from . import schema

#: The table's head.
HEAD = ("| key | default | meaning |", "|---|---|---|")

#: Where the keys' help points at another part of the docs: the link there.
LINKS = {
    '(see "Robot frame" below)': "(see [ROBOT_FRAME.md](ROBOT_FRAME.md))",
    '(see "Grasp physics and quality")': "(see [GRASPING.md](GRASPING.md))",
    "an OMPL planner (see below)": "an OMPL planner ([PLANNERS.md](PLANNERS.md))",
}


def _yaml(v) -> str:
    """A default as YAML writes it: ``30``, ``0.035``, ``true``, ``[]``, ``{}``."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_yaml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_yaml(x)}" for k, x in v.items()) + "}"
    return "" if v is None else str(v)


def _default(key: Key, section: Section | None) -> str:
    if key.default is not None:
        return key.default
    if section is None:
        return ""
    return _yaml(section.defaults.get(key.into))


def _rows(keys: list[Key], section: Section | None, prefix: str) -> Iterator[list]:
    """``[names, defaults, help]`` of each row; keys ``with_previous`` join the row before."""
    row: list | None = None
    for key in keys:
        if isinstance(key.read, Section):
            if row is not None:
                yield row
                row = None
            yield from _rows(key.read.keys, key.read, f"{prefix}{key.name}.")
            continue
        if key.with_previous and row is not None:
            row[0].append(f"{prefix}{key.name}")
            row[1].append(_default(key, section))
            continue
        if row is not None:
            yield row
        row = [[f"{prefix}{key.name}"], [_default(key, section)], key.help]
    if row is not None:
        yield row


def _linked(help: str) -> str:
    """``help`` with its pointers at other parts of the docs made links (:data:`LINKS`)."""
    for old, new in LINKS.items():
        help = help.replace(old, new)
    return help


def _line(names: list[str], defaults: list[str], help: str) -> str:
    help = _linked(help)
    shown = ", ".join(f"`{n}`" for n in names)
    default = ", ".join(f"`{d}`" for d in defaults) if any(defaults) else ""
    return f"| {shown} | {default} | {help} |".replace("|  |", "| |")


def keys_table() -> str:
    """The reference's table of config keys: a row per key (or a few that share one)
    and a heading row per section, in the order the keys are checked.

    Returns
    -------
    str
        The table's lines, in Markdown.
    """
    lines = list(HEAD)
    lines.append(_line(*next(_rows([schema.UNITS], None, ""))))
    order = ["scene", "gripper", "fields", "start", "planner", "output", "quality", "camera", "approach"]
    for name in [*order, "retreat", "robot"]:
        if name == "start":
            lines.append(f"| **start** | | {schema.START.help} |")
            continue
        section = schema.SECTIONS[name]
        if section.help is not None:
            lines.append(f"| **{name}** | | {_linked(section.help)} |".replace("|  |", "| |"))
        lines += [_line(*row) for row in _rows(section.keys, section, f"{name}.")]
    return "\n".join(lines)


#: docs/CONFIGURATION.md around the generated tables (``{keys}``, ``{params}``).
TEMPLATE = """\
# Configuration reference

<!-- Made by `python -m omplgrasp.config.doc docs/CONFIGURATION.md` from the keys'
declarations (omplgrasp/config/schema.py, omplgrasp/config/robot.py), the parameter
table of the paper's planner (omplgrasp/planners/bfs_params.py) and the text of
omplgrasp/config/doc.py; tests/test_docs.py checks that it is up to date. -->

YAML, one section per stage. Lengths are in cells (pixels) unless the top
level says `units: m`, then every length below is in metres and divided by
`scene.resolution_m`. Angles are radians. Relative paths resolve against the
config file's folder. Unknown keys, wrong types and out-of-range values are
errors (all reported at once, with a "did you mean"). The shipped configs of
`configs/` are examples of every section; `--set KEY=VALUE` on the command line
([CLI.md](CLI.md)) and the keywords of `omplgrasp.plan` ([LIBRARY.md](LIBRARY.md))
set the same keys.

## Limits of a config file

Limits of a config file, checked before anything is built: at most
10,000,000 bytes (a regular file, read at most that far); collections
nested at most 100 deep; aliases may repeat at most 10,000 nodes in all, and
a document holds at most 1,000,000 nodes with aliases expanded (a "billion
laughs" is refused at its first large alias); an alias inside its own anchor
is refused. `--set` values are read the same way. Exponents are numbers as
in YAML 1.2 (`1e10`, `1.5e-3`); numbers YAML 1.1 reads otherwise than YAML
1.2 are refused with their key: base 60 (`time_limit: 1:30`, 90 to YAML 1.1)
and a leading zero (`finger_length: 010`, octal 8). Every number must be finite; lengths,
coordinates and openings (after the metres conversion) are at most 1e6
cells, `start`'s theta within -1000 .. 1000 radians, `planner.orientations`
and `planner.goals` 1 .. 3600, `planner.samples` 1 .. 1000000. Parameters of OMPL planners are checked
before they are set: `range` > 0, `goal_bias` in [0, 1], `rewire_factor`
and `radius_multiplier` in (0, 1000], `border_fraction` in (0, 1], sample
and batch counts 1 .. 1000000, booleans true/false; those of `potential_bfs`
against `omplgrasp.planners.potential_bfs.BOUNDS` (`max_grasps` 1 .. 10000,
lengths at most 1e6, angles at most 2 pi).

## Keys

{keys}

## The gripper and the frames

Image coordinates: `x` = column, `y` = row, origin at the top-left pixel's
centre, `y` down. The gripper frame sits at the grasp centre, midway between
the inner faces and halfway along the fingers; `u = (cos theta, sin theta)`
is the closing axis (finger 1 on `-u`, finger 2 on `+u`),
`v = (-sin theta, cos theta)` the approach axis (palm on `-v`, fingertips on
`+v`). Finger `i` is the rectangle `u in [-d/2 - t, -d/2]` or
`[d/2, d/2 + t]`, `v in [-L/2, L/2]`; the palm is
`u in [-(max_opening/2 + t), max_opening/2 + t]`, `v in [-L/2 - palm, -L/2]`.
`palm_thickness: 0` is a gripper whose palm is above the table (a top-down
pick: only the finger pads lie in the plane): the footprint is the two
fingers alone, two separate polygons, and an obstacle between the fingers'
bases, where a palm would be, does not collide. Collision and motion checks,
control points and pictures use the two fingers; each grasp's `palm` in the
result JSON is then the empty list `[]`. How these poses map into the robot's
frame: [ROBOT_FRAME.md](ROBOT_FRAME.md).

## `planner.params` of the paper's planner (`potential_bfs`)

Parameters of `potential_bfs` (`derived`: from the scene, the gripper and the other
parameters at `setup()`; the table is `omplgrasp.planners.potential_bfs.parameters_table()`):

{params}
Which `potential` to use, and what the navigation function costs:
[PLANNERS.md](PLANNERS.md#which-potential).

## `planner.params` of OMPL planners

Parameters of OMPL planners are named as OMPL names them and set through
the planner's typed setters: `range`, `goal_bias`, `rewire_factor`,
`max_nearest_neighbors`, `samples_per_batch`, ... An unknown name is an error
that lists the valid ones. A planner's name in a benchmark log carries the
parameters its config gives, but the seed (the wheel binds no ParamSet), e.g.
`PotentialBestFirst[max_grasps=3]`, or `PotentialBestFirst[potential=paper]`
for the shipped paper configs.
"""


def reference() -> str:
    """docs/CONFIGURATION.md: the keys' table and the paper's planner's parameter
    table in :data:`TEMPLATE`.

    Returns
    -------
    str
        The file's text, in Markdown.
    """
    return TEMPLATE.replace("{keys}", keys_table()).replace("{params}", parameters_table())


def main(argv: list[str] | None = None) -> int:
    """Write :func:`reference` to the file named in ``argv`` (stdout without one)."""
    args = sys.argv[1:] if argv is None else argv
    if not args:
        sys.stdout.write(reference())
        return 0
    Path(args[0]).write_text(reference(), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
