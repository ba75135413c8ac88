"""The README's table of config keys, made from the declarations of
:mod:`omplgrasp.config.schema` (a test checks that the README holds it)."""

from __future__ import annotations

from collections.abc import Iterator

from ..settings.keys import Key, Section
from . import schema

#: The table's head.
HEAD = ("| key | default | meaning |", "|---|---|---|")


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


def _line(names: list[str], defaults: list[str], help: str) -> str:
    shown = ", ".join(f"`{n}`" for n in names)
    default = ", ".join(f"`{d}`" for d in defaults) if any(defaults) else ""
    return f"| {shown} | {default} | {help} |".replace("|  |", "| |")


def keys_table() -> str:
    """The README's table of config keys: a row per key (or a few that share one)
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
            lines.append(f"| **{name}** | | {section.help} |".replace("|  |", "| |"))
        lines += [_line(*row) for row in _rows(section.keys, section, f"{name}.")]
    return "\n".join(lines)
