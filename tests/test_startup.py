"""Start-up: ``import omplgrasp`` leaves out the modules a plan may not need.

scipy.spatial (grasp measures, the best-grasp phase's k-d tree; robot poses
compute their quaternions with numpy) and python-fcl (the FCL checker) are imported where they are used; their
modules stay usable (the FCL checker, the measures and poses are tested
elsewhere).  Timings: ``benchmarks/startup.py``.
"""

from __future__ import annotations

import json
import subprocess
import sys

#: Imported only where they are used, not by ``import omplgrasp``.
LAZY = ("scipy.spatial", "fcl")


def _modules_after(code: str) -> set[str]:
    probe = f"{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def test_import_omplgrasp_leaves_out_the_lazy_modules():
    loaded = _modules_after("import omplgrasp")
    assert "omplgrasp.planners.potential_bfs" in loaded  # the package itself did load
    assert [m for m in LAZY if m in loaded] == []


def test_the_lazy_modules_load_where_they_are_used():
    """The probe sees the modules once the functions that use them run."""
    code = (
        "from omplgrasp.quality import ferrari_canny_l1\n"
        "ferrari_canny_l1([(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (-1.0, -1.0, -1.0)])\n"
        "from omplgrasp.ompl.validity import FclCollider\n"
        "from omplgrasp.gripper import Gripper\n"
        "FclCollider((32, 32), Gripper(finger_length=8, finger_thickness=2, palm_thickness=2, "
        "min_opening=0, max_opening=16), [])\n"
    )
    loaded = _modules_after(code)
    assert [m for m in LAZY if m not in loaded] == []
