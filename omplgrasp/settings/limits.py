"""The limits of a config and the fixed choices of its keys (re-exported by :mod:`omplgrasp.config`)."""

from __future__ import annotations

#: A config file larger than this (bytes) is refused from its size, before it is read.
MAX_CONFIG_BYTES = 10_000_000
#: Collections nested deeper than this are refused while the YAML is composed.
MAX_YAML_DEPTH = 100
#: Aliases may add at most this many nodes in all (the anchored subtrees they repeat).
MAX_ALIAS_NODES = 10_000
#: A document of more nodes than this (aliases expanded) is refused.
MAX_YAML_NODES = 1_000_000
#: Every length and coordinate (after the metres conversion) is at most this many cells.
MAX_CELLS = 1_000_000.0
#: The start's angle is at most this many radians either way.
MAX_ANGLE = 1000.0
#: ``scene.resolution_m`` range (metres per cell): a nanometre to a kilometre.
RESOLUTION_RANGE = (1e-9, 1e3)
#: ``planner.time_limit`` upper bound (seconds; OMPL's clock overflows near 1e10).
MAX_TIME_LIMIT = 1e6
#: ``fields.alpha`` and ``fields.beta`` upper bound (only their ratio matters).
MAX_WEIGHT = 1e6
#: ``planner.seed`` upper bound: OMPL's generator takes 32 bits, the paper's planner 31.
MAX_SEED = 2**31 - 1
#: ``scene.max_pixels`` upper bound: OpenCV's own default limit of an image (2**30 pixels).
MAX_PIXELS_LIMIT = 2**30
#: At most this many problems are listed in one error (the rest are counted).
MAX_PROBLEMS = 20

SEGMENTATION_DEFAULTS = {
    "polarity": "auto",
    "threshold": "otsu",
    "background": "none",
    "kernel": 3,
    "min_area": 20,
    "fill_holes": True,
}

#: ``planner.stop`` values of the paper's planner: at the ``first`` stable grasp;
#: ``converged``, once its best grasp has not improved for a while (its
#: ``converge`` parameter, :data:`CONVERGE`) or ``max_grasps`` are found; or at
#: the ``time_limit`` (or ``max_grasps``), as an anytime planner.
STOPS = ("converged", "first", "time_limit")
#: The ``converge`` parameter ``planner.stop: converged`` gives the paper's planner.
CONVERGE = 4.0

#: The largest ``planner.samples`` (each first contact is tested against every contour point).
MAX_PAIR_SAMPLES = 1_000_000

#: ``quality.rank`` values: how ``grasps`` are ordered.
RANKS = ("focus", "epsilon", "robust")
#: The largest ``quality.samples`` (perturbed closings per grasp).
MAX_SAMPLES = 10_000
#: The largest friction coefficient (a pad that never slips is mu = inf; 1000 is as good).
MAX_FRICTION = 1000.0

#: Decimals of a cell kept of a length or a coordinate converted from metres
#: (:func:`~omplgrasp.settings.units.to_cells`).
CELL_DECIMALS = 9
