"""YAML config: one frozen dataclass per stage, every problem reported at once.

Sections: ``scene``, ``gripper``, ``fields``, ``start``, ``planner``, ``output``
and the top-level ``units`` (``px`` or ``m``: the unit of every length in the
config -- gripper sizes, the start's x, y and d, focus points, contour boxes,
polygon coordinates; metres are divided by ``scene.resolution_m``).

Every problem is one line naming the dotted key, the bad value and what is
allowed; unknown keys get a "did you mean".  Relative paths resolve against
the config file's folder.

Hostile input is refused before anything is built: a file larger than
:data:`MAX_CONFIG_BYTES` (from its size, before reading), YAML nested deeper
than :data:`MAX_YAML_DEPTH`, aliases that expand to more than
:data:`MAX_ALIAS_NODES` nodes ("billion laughs") or a document of more than
:data:`MAX_YAML_NODES` nodes (:class:`BoundedLoader`, also used for ``--set``
values); every number must be finite and within the range it is used at
(lengths and coordinates at most :data:`MAX_CELLS` cells, ...).

The package: :mod:`~omplgrasp.config.schema` declares every key (how its value
is read, its default and its help) and the domain constructors of the
sections; :mod:`~omplgrasp.config.keys` the parts a key is declared with and
the one parser of every section; :mod:`~omplgrasp.config.parse` the
:class:`Config` and :func:`parse_config`, which reads the sections in turn;
:mod:`~omplgrasp.config.yamlio` the YAML loader with limits;
:mod:`~omplgrasp.config.types` the sections' dataclasses;
:mod:`~omplgrasp.config.robot` the ``robot`` section;
:mod:`~omplgrasp.config.units` lengths in cells and in the config's unit;
:mod:`~omplgrasp.config.messages` how problems are worded;
:mod:`~omplgrasp.config.doc` the README's table of keys.  The names below are
imported from here.
"""

# ruff: noqa: F401 (the names of the package are imported from here)
from __future__ import annotations

from .keys import _finite, _is_number, _length, _number, _range_text
from .limits import (
    CELL_DECIMALS,
    CONVERGE,
    MAX_ALIAS_NODES,
    MAX_ANGLE,
    MAX_CELLS,
    MAX_CONFIG_BYTES,
    MAX_FRICTION,
    MAX_PAIR_SAMPLES,
    MAX_PIXELS_LIMIT,
    MAX_PROBLEMS,
    MAX_SAMPLES,
    MAX_SEED,
    MAX_TIME_LIMIT,
    MAX_WEIGHT,
    MAX_YAML_DEPTH,
    MAX_YAML_NODES,
    RANKS,
    RESOLUTION_RANGE,
    SEGMENTATION_DEFAULTS,
    STOPS,
)
from .messages import Problems, _fmt, file_problem, read_file
from .parse import (
    SCENE_KEYWORDS,
    Config,
    config_mapping,
    load_config,
    parse_config,
    pipeline_names,
    planner_names,
)
from .scene import _array_problem, _resolve
from .schema import TOP_KEYS
from .types import (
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
from .units import in_user_units, shown, shown_length, shown_point, shown_q, shown_size, to_cells
from .yamlio import (
    BoundedLoader,
    YamlRefused,
    _plain,
    _yaml_problem,
    apply_override,
    read_yaml,
    safe_load,
    set_key,
)

#: The list of a config's problems (the name :mod:`omplgrasp.benchmark` reads suites with).
_Problems = Problems

__all__ = [
    "Config",
    "load_config",
    "parse_config",
    "apply_override",
    "planner_names",
    "pipeline_names",
    "safe_load",
    "BoundedLoader",
]
