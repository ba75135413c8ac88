"""Golden results of the shipped configs of the paper's planner, frictionless.

``python tests/golden.py OUT.json`` writes, for every shipped config that uses
``potential_bfs``, the grasps and the path that a search of a fixed number of
termination checks returns (counted calls, not the clock: the same on every
machine).  ``tests/data/golden_mu0.json`` was written by revision 313bb5f, before
friction, the quality record and the best-grasp phase; ``test_golden`` checks
that ``gripper.friction: 0`` without the best-grasp phase returns exactly the
same.  The searches run to their termination condition (``planner.stop:
time_limit``), as the paper's did.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: termination checks per search (each one between batches of 256 expansions)
CHECKS = 60


def shipped() -> list[Path]:
    from omplgrasp.config import load_config

    out = []
    for path in sorted((ROOT / "configs").glob("*.yaml")):
        if path.stem != "bench_suite" and load_config(path).planner.name == "potential_bfs":
            out.append(path)
    return out


def run(path: Path, params: dict | None = None) -> dict:
    from omplgrasp.config import load_config
    from omplgrasp.plan import run_problem
    from omplgrasp.problem import build_problem
    from omplgrasp.warmup import warmup

    warmup()
    cfg = load_config(path, overrides={"planner.stop": "time_limit"})  # the paper's: search to the end
    if params:
        cfg = cfg.with_planner(cfg.planner.name, params={**cfg.planner.params, **params})
    calls = iter(range(CHECKS))
    res = run_problem(build_problem(cfg), cfg, termination=lambda: next(calls, None) is None)
    return {
        "status": res.status,
        "grasps": [[float(v) for v in g.q] + [float(g.overlap)] for g in res.grasps],
        "path": [[float(v) for v in q] for q in res.path],
    }


if __name__ == "__main__":
    out = {p.name: run(p) for p in shipped()}
    Path(sys.argv[1]).write_text(json.dumps(out, indent=1) + "\n")
