"""Reading YAML within limits: :class:`BoundedLoader` (and :func:`safe_load`),
the config file (:func:`read_yaml`) and ``--set KEY=VALUE`` (:func:`apply_override`).

The limits are read from :mod:`omplgrasp.config` (:data:`MAX_YAML_DEPTH`,
:data:`MAX_ALIAS_NODES`, :data:`MAX_YAML_NODES`, :data:`MAX_CONFIG_BYTES`) each
time they are checked, so that setting them there takes effect.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Mapping
from pathlib import Path

import yaml
from yaml.composer import Composer
from yaml.constructor import ConstructorError, SafeConstructor
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, ScalarNode
from yaml.resolver import Resolver

from ..errors import ConfigError
from ..settings import limits
from ..settings.messages import read_file, shown_key, shown_value


def _limit(name: str) -> int:
    """The limit ``name`` as :mod:`omplgrasp.config` holds it now (its default in
    :mod:`~omplgrasp.settings.limits`)."""
    return getattr(sys.modules.get(__package__), name, getattr(limits, name))


def apply_override(raw: dict, assignment: str) -> None:
    """Apply ``KEY=VALUE`` (dotted key, YAML value) to a raw config mapping in place."""
    if "=" not in assignment:
        raise ConfigError(f"--set {assignment!r}: must be KEY=VALUE, e.g. planner.name=rrtstar")
    key, _, text = assignment.partition("=")
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ConfigError(f"--set {assignment!r}: the key must be a dotted path like planner.time_limit")
    max_bytes = _limit("MAX_CONFIG_BYTES")
    if len(text) > max_bytes:
        raise ConfigError(
            f"--set {shown_key(key)}: the value is {len(text)} characters, more than {max_bytes}"
        )
    try:
        value = safe_load(text) if text.strip() else None
    except YamlRefused as exc:
        raise ConfigError(f"--set {shown_key(key)}: {shown_value(text)} is refused: {exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(
            f"--set {shown_key(key)}: {shown_value(text)} is not a YAML value ({yaml_problem(exc)})"
        ) from None
    set_key(raw, key, value)


def set_key(raw: dict, key: str, value) -> None:
    """Set a dotted ``key`` of a raw config mapping, making sections as needed."""
    node = raw
    parts = key.split(".")
    for part in parts[:-1]:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ConfigError(
                f"--set {shown_key(key)}: {shown_key(part)} is not a section "
                f"(its value is {shown_value(child)})"
            )
        node = child
    node[parts[-1]] = value


def plain_value(value):
    """Numpy scalars and arrays as plain Python values (as YAML would give them)."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, Mapping):
        return {k: plain_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain_value(v) for v in value]
    return value


def yaml_problem(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    return f"{problem} at line {mark.line + 1}, column {mark.column + 1}" if mark else problem


# -- a YAML loader with limits ------------------------------------------------------------------
try:  # libyaml's scanner and parser (fast); the composer below stays in Python, with the limits
    from yaml.cyaml import CParser as _CParser

    _PARSER_BASES: tuple = (_CParser,)
except ImportError:  # PyYAML built without libyaml
    from yaml.parser import Parser
    from yaml.reader import Reader
    from yaml.scanner import Scanner

    _CParser = None
    _PARSER_BASES = (Reader, Scanner, Parser)


class YamlRefused(yaml.YAMLError):
    """The YAML is refused by a limit of :class:`BoundedLoader` (its message
    says which, where, and what to do instead)."""

    def __init__(self, problem: str, mark=None, fix: str = ""):
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        super().__init__(f"{problem}{where}{'; ' + fix if fix else ''}")


_MERGE_TAG = "tag:yaml.org,2002:merge"
_INT_TAG, _FLOAT_TAG = "tag:yaml.org,2002:int", "tag:yaml.org,2002:float"
#: YAML 1.1's octal integers (``010``, ``-00``): a zero and more digits.
_LEADING_ZERO = re.compile(r"[-+]?0[0-9_]+")
#: Key tags compared as the values they construct; other keys by their text.
_PLAIN_TAGS = frozenset(
    f"tag:yaml.org,2002:{t}" for t in ("null", "bool", "int", "float", "str", "timestamp", "binary")
)


class _BoundedComposer(Composer):
    """PyYAML's composer with limits, checked as each node is composed (before
    any Python object is built):

    * collections nest at most :data:`MAX_YAML_DEPTH` deep;
    * an alias adds the size of the subtree it repeats; the aliases of a
      document add at most :data:`MAX_ALIAS_NODES` nodes (a "billion laughs"
      of aliases of aliases is refused at its first large alias, in
      microseconds, and never expanded);
    * a document has at most :data:`MAX_YAML_NODES` nodes, aliases expanded;
    * an alias inside its own anchor (a recursive structure) is refused;
    * a plain number YAML 1.1 reads otherwise than YAML 1.2 (sexagesimal
      ``1:30``, octal ``010``) is refused, naming its key;
    * a key given twice in one mapping is refused (PyYAML would keep the last
      silently); keys are compared as the values they construct (``1`` and
      ``0x1`` are the same key), merge keys (``<<``) may be overridden.
    """

    def _start_limits(self):
        self._depth = 0
        self._nodes = 0
        self._aliased = 0
        self._sizes: dict[int, int] = {}  # id(anchored node) -> its size, once composed
        self._keys: dict[int, dict] = {}  # id(mapping node) -> {key value: its key node}
        self._path: list[str] = []  # the keys (and indices) of the values being composed
        self._max_depth = _limit("MAX_YAML_DEPTH")
        self._max_aliased = _limit("MAX_ALIAS_NODES")
        self._max_nodes = _limit("MAX_YAML_NODES")

    def _check_key(self, mapping, key_node):
        """Refuse ``key_node`` when ``mapping`` already has that key."""
        if not isinstance(key_node, ScalarNode) or key_node.tag == _MERGE_TAG:
            return
        key = self.construct_object(key_node, deep=True) if key_node.tag in _PLAIN_TAGS else key_node.value
        seen = self._keys.setdefault(id(mapping), {})
        try:
            first = seen.get((key_node.tag in _PLAIN_TAGS, key))
        except TypeError:  # not hashable: the constructor reports it
            return
        if first is not None:
            name = ".".join([*self._path, str(key)]).replace(".[", "[")
            raise YamlRefused(
                f"key {shown_value(name)} is given twice (first at line {first.start_mark.line + 1})",
                key_node.start_mark,
                "keep only one of them",
            )
        seen[(key_node.tag in _PLAIN_TAGS, key)] = key_node

    def compose_node(self, parent, index):
        if isinstance(parent, MappingNode) and index is not None:  # a value, ``index`` its key
            self._check_key(parent, index)
            self._path.append(str(index.value) if isinstance(index, ScalarNode) else "?")
            try:
                return self._compose_node(parent, index)
            finally:
                self._path.pop()
        if isinstance(index, int):  # an item of a sequence
            self._path.append(f"[{index}]")
            try:
                return self._compose_node(parent, index)
            finally:
                self._path.pop()
        return self._compose_node(parent, index)

    def _compose_node(self, parent, index):
        if self.check_event(AliasEvent):
            event = self.peek_event()
            node = self.anchors.get(event.anchor)
            if node is not None:  # an undefined alias is PyYAML's own error
                size = self._sizes.get(id(node))
                if size is None:
                    raise YamlRefused(
                        f"alias *{event.anchor} lies inside its own anchor (a recursive structure)",
                        event.start_mark,
                        "write the value out",
                    )
                self._aliased += size
                self._nodes += size
                if self._aliased > self._max_aliased:
                    raise YamlRefused(
                        f"aliases expand to more than {self._max_aliased} nodes (an alias bomb?)",
                        event.start_mark,
                        "write the values out, or alias smaller parts",
                    )
                self._count_nodes(event)
            return super().compose_node(parent, index)
        event = self.peek_event()
        self._depth += 1
        if self._depth > self._max_depth:
            raise YamlRefused(
                f"collections nest deeper than {self._max_depth} levels", event.start_mark, "flatten it"
            )
        self._nodes += 1
        self._count_nodes(event)
        before = self._nodes
        node = super().compose_node(parent, index)
        self._depth -= 1
        if isinstance(node, ScalarNode):
            self._check_yaml11_number(node)
        if event.anchor is not None:
            self._sizes[id(node)] = self._nodes - before + 1
        return node

    def _check_yaml11_number(self, node: ScalarNode) -> None:
        """Refuse the numbers YAML 1.1 reads otherwise than YAML 1.2 and a reader
        expects: sexagesimal (``1:30`` is 90) and a leading zero (``010`` is 8)."""
        if node.style or node.tag not in (_INT_TAG, _FLOAT_TAG):  # plain: None, or "" from libyaml
            return
        name = ".".join(self._path).replace(".[", "[") or "the value"
        if ":" in node.value:
            read = self.construct_object(node)
            raise YamlRefused(
                f"{name}: {node.value} is a base-60 number to YAML 1.1 (read as {read:g})",
                node.start_mark,
                "write the number meant, or quote it if it is text",
            )
        if _LEADING_ZERO.fullmatch(node.value):
            read = self.construct_object(node)
            raise YamlRefused(
                f"{name}: {node.value} has a leading zero, an octal number to YAML 1.1 (read as {read})",
                node.start_mark,
                "write it without the leading zero",
            )

    def _count_nodes(self, event):
        if self._nodes > self._max_nodes:
            raise YamlRefused(
                f"more than {self._max_nodes} values (aliases expanded)",
                event.start_mark,
                "a config holds a few hundred; give large shapes as WKT or as image files",
            )


class _Resolver(Resolver):
    """PyYAML's YAML 1.1 resolver, and exponents without a dot or a sign are
    floats too, as in YAML 1.2 (``1e10``, ``1.5e-3``; YAML 1.1 reads them as
    strings, and ``time_limit: 1e10`` would be "not a number")."""


_Resolver.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


class BoundedLoader(_BoundedComposer, *_PARSER_BASES, SafeConstructor, _Resolver):
    """``yaml.SafeLoader`` with the limits of :class:`_BoundedComposer`, on
    libyaml's parser when PyYAML has it, and YAML 1.2's exponent floats
    (:class:`_Resolver`).  A value the safe constructor cannot build (a
    5000-digit integer, a 13th month) is a ``ConstructorError`` with its
    place, not a ``ValueError``."""

    def __init__(self, stream):
        if _CParser is not None:
            _CParser.__init__(self, stream)
        else:
            Reader.__init__(self, stream)
            Scanner.__init__(self)
            Parser.__init__(self)
        Composer.__init__(self)
        SafeConstructor.__init__(self)
        _Resolver.__init__(self)
        self._start_limits()

    def construct_object(self, node, deep=False):
        try:
            return super().construct_object(node, deep=deep)
        except (ValueError, OverflowError, TypeError) as exc:
            reason = str(exc).split(";")[0].splitlines()[0] if str(exc) else type(exc).__name__
            shown = shown_value(node.value) if isinstance(node, ScalarNode) else node.tag
            problem = f"cannot read the value {shown} ({reason})"
            raise ConstructorError(None, None, problem, node.start_mark) from None


def safe_load(text: str):
    """``yaml.safe_load`` with the limits of :class:`BoundedLoader`; raises
    :class:`YamlRefused` (a ``yaml.YAMLError``) past one of them."""
    loader = BoundedLoader(text)
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()


def read_yaml(path: str | os.PathLike) -> dict:
    """The raw mapping of a YAML config file, within the limits: a regular
    file of at most :data:`MAX_CONFIG_BYTES` (:func:`~.messages.read_file`),
    then :func:`safe_load`."""
    path = Path(path)
    data = read_file(
        path,
        _limit("MAX_CONFIG_BYTES"),
        "config",
        too_big="the limit of a config file; give large shapes as files",
    )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"config: cannot read {str(path)!r} ({exc.__class__.__name__})") from None
    try:
        raw = safe_load(text)
    except YamlRefused as exc:
        raise ConfigError(f"config: {str(path)!r} is refused: {exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"config: {str(path)!r} is not valid YAML ({yaml_problem(exc)})") from None
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError(f"config: {str(path)!r} must hold a mapping of sections, got {type(raw).__name__}")
    return raw
