"""Benchmark planners with ``ompl.tools.Benchmark``, for Planner Arena.

Two experiment kinds per scene:

* ``end_to_end``: time to the first stable, reachable grasp -- the paper's
  one-phase planner against the classical two-phase pipeline (grasp
  enumeration, then each OMPL planner to the pre-grasps, then closing);
* ``approach``: the motion alone, start to the pre-grasps of the enumerated
  grasps, the same for every OMPL planner (path length, time, states,
  validity checks).

A *unit* is one scene x experiment kind x planner, run in a fresh process
(:mod:`.unit`: OMPL's seed is set before its first sampler, so serial,
parallel and distributed runs give the same results for the same seeds).
The units of one scene and kind are merged into one OMPL log
(:mod:`.ompllog`), so that each problem is one experiment holding every
planner's runs, as Planner Arena compares them; the wheel's
``ompl_benchmark_statistics`` turns the logs into one SQLite database
(:mod:`.database`).  Beside OMPL's run properties, the ``runs`` table has
:data:`EXTRA_COLUMNS` (grasp found and stable, focus distance, time to the
first grasp, validity checks, the clocks' parts, the best grasp's overlap,
epsilon, robust and force closure), and the ``progress`` table has, for
every end-to-end planner, the grasps found and the best grasp's focus
distance and overlap over time (:data:`PROGRESS_PROPERTIES`).  The clocks
are :func:`~.unit.run_clock`'s, the same for every planner.

The best grasp of an end-to-end run is the first of the planner's grasps,
the one ``grasp_stable`` and ``focus_distance`` describe.  Its quality is
measured after the run (outside OMPL's clock) with a
:class:`~omplgrasp.quality.QualityModel` of the run's problem checker and the
scene's ``quality`` settings, seeded with the run's seed (the suite's seed
plus the run's index, the seed the paper's planner runs with), so the numbers
are those :func:`omplgrasp.plan` reports for that grasp with that
``planner.seed``.  The quality columns are NULL when the run found no grasp
or its grasp fails the re-check; ``robust`` is also NULL with
``quality.samples: 0``.

:mod:`.report` draws the plots per scene and writes ``report.md``.
"""

from .database import format_scene_table, format_summary, read_runs, scene_table, summarize
from .ompllog import merge_logs, parse_log
from .report import plot, write_report
from .run import run_benchmark_cli, run_suite, write_logs
from .suite import DEFAULT_PLANNERS, EXPERIMENTS, clutter_scene, coins_scene, load_suite
from .unit import EXTRA_COLUMNS, PROGRESS_PROPERTIES, experiment_name, run_clock, run_unit, units_of

__all__ = [
    "DEFAULT_PLANNERS",
    "EXPERIMENTS",
    "EXTRA_COLUMNS",
    "PROGRESS_PROPERTIES",
    "load_suite",
    "clutter_scene",
    "coins_scene",
    "units_of",
    "run_unit",
    "run_clock",
    "experiment_name",
    "run_suite",
    "write_logs",
    "parse_log",
    "merge_logs",
    "read_runs",
    "summarize",
    "scene_table",
    "format_summary",
    "format_scene_table",
    "plot",
    "write_report",
    "run_benchmark_cli",
]
