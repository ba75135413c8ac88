"""How the paper's planner scales: grid size and number of obstacles.

* the same clutter scene (a 512^2 base, gripper included) at 0.5x, 1x, 2x, 4x
  resolution (``--factors``), and
* the 512^2 scene with 10 .. 80 obstacles,

each planned in a fresh process (peak memory is that process's maximum
resident set).  Prints tables of fields time, time to the first stable grasp,
total planning time and peak memory, and the growth exponent ``k`` of a fit
``time ~ cells^k`` (or ``~ obstacles^k``).

    python benchmarks/scaling.py [--factors 0.5,1,2,4] [--seeds 3]
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys

import numpy as np

BASE = 512


def scene(factor: float, obstacles: int, seed: int) -> dict:
    import shapely
    from shapely import affinity

    from omplgrasp.benchmark import clutter_scene

    raw = clutter_scene(seed, obstacles, size=BASE)
    poly = raw["scene"]["polygons"]

    def scaled(wkt):
        return affinity.scale(shapely.from_wkt(wkt), factor, factor, origin=(0, 0)).wkt

    n = int(round(BASE * factor))
    raw["scene"]["polygons"] = {
        "shape": [n, n],
        "target": scaled(poly["target"]),
        "obstacles": [scaled(o) for o in poly["obstacles"]],
    }
    raw["gripper"] = {k: v * factor for k, v in raw["gripper"].items()}
    raw["start"] = [raw["start"][0] * factor, raw["start"][1] * factor, 0.0, raw["start"][3] * factor]
    raw["planner"] = {
        "name": "potential_bfs",
        "time_limit": 30.0,
        "seed": seed,
        "params": {"potential": "paper"},
    }
    return raw


def one(factor: float, obstacles: int, seed: int) -> dict:
    from ompl import util as ou

    from omplgrasp.config import parse_config
    from omplgrasp.plan import plan

    ou.setLogLevel(ou.LOG_ERROR)
    r = plan(parse_config(scene(factor, obstacles, seed)))
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {
        "status": r.status,
        "fields_s": r.stats["fields_s"],
        "first_grasp_s": r.stats["first_grasp_s"],
        "time_s": r.stats["time_s"],
        "peak_mb": peak_kb / 1024,
    }


def measure(factor: float, obstacles: int, seed: int) -> dict:
    out = subprocess.run(
        [sys.executable, __file__, "--one", f"{factor},{obstacles},{seed}"],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def table(rows, key_name, key_fmt, keys):
    print(f"{key_name:>10} {'fields ms':>10} {'1st grasp s':>12} {'total s':>9} {'peak MB':>8} {'solved':>7}")
    for k, runs in zip(keys, rows):
        ok = [r for r in runs if r["first_grasp_s"] is not None]
        med = lambda name, rs=ok: statistics.median(r[name] for r in rs) if rs else float("nan")  # noqa: E731
        print(
            f"{key_fmt(k):>10} {1e3 * med('fields_s', runs):>10.1f} {med('first_grasp_s'):>12.3f} "
            f"{med('time_s', runs):>9.3f} {max(r['peak_mb'] for r in runs):>8.0f} {len(ok)}/{len(runs)}"
        )


def exponent(xs, ys) -> float:
    xs, ys = np.asarray(xs, float), np.asarray(ys, float)
    good = np.isfinite(ys) & (ys > 0)
    return float(np.polyfit(np.log(xs[good]), np.log(ys[good]), 1)[0]) if good.sum() >= 2 else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--factors", default="0.5,1,2,4")
    ap.add_argument("--obstacles", default="10,20,40,80")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        f, n, s = args.one.split(",")
        print(json.dumps(one(float(f), int(n), int(s))))
        return
    seeds = range(1, args.seeds + 1)
    factors = [float(v) for v in args.factors.split(",")]
    rows = [[measure(f, 20, s) for s in seeds] for f in factors]
    print(f"grid size (clutter scene, 20 obstacles, {args.seeds} seeds; medians, peak = max)")
    table(rows, "grid", lambda f: f"{int(BASE * f)}^2", factors)
    cells = [(BASE * f) ** 2 for f in factors]
    for name in ("fields_s", "time_s"):
        k = exponent(cells, [statistics.median(r[name] for r in runs) for runs in rows])
        print(f"  {name}: ~ cells^{k:.2f}")
    k = exponent(cells, [statistics.median(r["peak_mb"] for r in runs) for runs in rows])
    print(f"  peak memory: ~ cells^{k:.2f}")
    counts = [int(v) for v in args.obstacles.split(",")]
    rows = [[measure(1.0, n, s) for s in seeds] for n in counts]
    print(f"\nobstacles ({BASE}^2 clutter scene, {args.seeds} seeds)")
    table(rows, "obstacles", str, counts)
    k = exponent(counts, [statistics.median(r["time_s"] for r in runs) for runs in rows])
    print(f"  time_s: ~ obstacles^{k:.2f}")


if __name__ == "__main__":
    main()
