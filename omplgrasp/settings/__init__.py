"""The settings every layer reads: limits, units, how problems are worded, the config's sections.

The bottom layer of the package, beside :mod:`omplgrasp.errors`: nothing here
imports a module above it, so the grid, the grasps and the planners read a
limit, word a value or take a section's dataclass without loading the YAML
schema (:mod:`omplgrasp.config`, which re-exports every name of this package).

:mod:`~omplgrasp.settings.limits` the limits of a config and the fixed choices
of its keys; :mod:`~omplgrasp.settings.units` lengths in cells and in the
config's unit; :mod:`~omplgrasp.settings.messages` how problems are worded;
:mod:`~omplgrasp.settings.types` the sections' dataclasses;
:mod:`~omplgrasp.settings.keys` the parts a key is declared with and the one
parser of every section.
"""
