"""omplgrasp: plan a collision-free motion of a parallel gripper to a stable grasp.

The method of artificial grid fields (a border field and a focus field over
the workspace grid, control points on the gripper, best-first search with
backtracking) built on OMPL.
"""

from __future__ import annotations

__version__ = "0.1.0"
