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
sections; :mod:`~omplgrasp.config.parse` the :class:`Config` and
:func:`parse_config`, which reads the sections in turn;
:mod:`~omplgrasp.config.scene` the ``scene`` section;
:mod:`~omplgrasp.config.robot` the ``robot`` section;
:mod:`~omplgrasp.config.yamlio` the YAML loader with limits;
:mod:`~omplgrasp.config.doc` the table of keys in docs/CONFIGURATION.md.  The leaf settings
they build on (limits, units, messages, the sections' dataclasses, the parts a
key is declared with) are :mod:`omplgrasp.settings`, which imports nothing of
this package.  The names below are imported from here.
"""

# ruff: noqa: F401 (the names of the package are imported from here)
from __future__ import annotations

from ..settings.keys import finite_number, is_number, range_text, read_length, read_number
from ..settings.limits import (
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
from ..settings.messages import Problems, file_problem, read_file, shown_value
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
from ..settings.units import in_user_units, shown, shown_length, shown_point, shown_q, shown_size, to_cells
from .parse import (
    SCENE_KEYWORDS,
    Config,
    config_mapping,
    load_config,
    parse_config,
    pipeline_names,
    planner_names,
)
from .scene import array_problem, resolve_path
from .schema import TOP_KEYS
from .yamlio import (
    BoundedLoader,
    YamlRefused,
    apply_override,
    plain_value,
    read_yaml,
    safe_load,
    set_key,
    yaml_problem,
)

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
