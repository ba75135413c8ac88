"""The public API type-checks for users: mypy on a user's script (``tests/data/typed_user.py``)
finds no error, and the types it asserts (``assert_type``) hold: ``PlanResult.status`` a
``Status``, ``stats`` typed, ``make_planner`` a typed planner, every public error exported.

The package is seen as an installed one is (``follow_imports = silent``: errors inside
it are not the user's), from this checkout (``MYPYPATH``); the README's editable install
(``editable_mode=compat``) makes an installed checkout visible to type checkers the same way.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mypy", reason="mypy is in the dev extra")

ROOT = Path(__file__).resolve().parents[1]


def test_a_users_script_type_checks(tmp_path):
    config = tmp_path / "mypy.ini"
    config.write_text("[mypy]\n[mypy-omplgrasp.*]\nfollow_imports = silent\n")
    env = {**os.environ, "MYPYPATH": str(ROOT)}
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "mypy",
            "--config-file",
            str(config),
            "--cache-dir",
            str(tmp_path / "cache"),
            str(ROOT / "tests" / "data" / "typed_user.py"),
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Success: no issues found" in proc.stdout
