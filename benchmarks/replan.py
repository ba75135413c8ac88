"""Camera-rate re-planning: a warm :class:`omplgrasp.Replanner` against a cold
:func:`omplgrasp.plan` per frame, on 512^2 scenes, first grasp only.

The scene is the clutter scene of ``scaling.py`` (512^2, 20 obstacles, the
default gripper) plus one box that slides back and forth across the
workspace, between the start's corner and the target, a few cells per frame:
most frames leave the last path free, some cut it.  Each frame is given to
both as bitmaps (the target's and the obstacles'), as a segmentation would
give them; the cold plans get their configs parsed before the clock starts.
Both run in this process, frame by frame in turn, so they share its load.

Every path of the replanner is checked again outside the clock against a
collision grid built from the frame's bitmaps (the exact swept-footprint test).

Prints re-plans per second of both and their ratio, how many frames the
replanner reused and how many it searched, and the mean time of each kind.

    python benchmarks/replan.py [--frames 60] [--step 3] [--box 12] [--seeds 1,2,3]
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

import numpy as np

SIZE = 512
TARGET_RATE = 20.0


def frames(seed: int, n: int, step: int, box: int) -> tuple[dict, np.ndarray, list[np.ndarray]]:
    """The raw config, the target bitmap and ``n`` obstacle bitmaps: the clutter
    obstacles and a ``box``-cell square sliding ``step`` cells a frame along a row
    between the start's corner and the target, back and forth."""
    from omplgrasp.benchmark import clutter_scene
    from omplgrasp.config import parse_config
    from omplgrasp.problem import build_scene

    raw = clutter_scene(seed, 20, size=SIZE)
    raw["planner"] = {"name": "potential_bfs", "time_limit": 5.0, "seed": seed, "stop": "first"}
    scene = build_scene(parse_config(raw))
    target, still = scene.target, scene.obstacles
    row = int(0.3 * SIZE)  # between the start (45, 45) and the target at the centre
    lo, hi = 60, SIZE - 60 - box
    span = hi - lo
    out = []
    for k in range(n):
        t = (k * step) % (2 * span)
        x = lo + (t if t <= span else 2 * span - t)
        mask = still.copy()
        mask[row : row + box, x : x + box] = True
        out.append(mask & ~target)
    return raw, target, out


def free_in_frame(target, obstacles, gripper, path) -> bool:
    """The exact swept-footprint test of the whole path on a grid of the frame's bitmaps."""
    from omplgrasp.collision import GridCollider
    from omplgrasp.scene import Scene

    collider = GridCollider(Scene.from_masks(target, obstacles), gripper)
    return collider.is_free(path[0]) and collider.path_free(path) < 0


def run(seed: int, n: int, step: int, box: int) -> dict:
    from omplgrasp import Replanner, plan
    from omplgrasp.config import parse_config
    from omplgrasp.problem import build_gripper

    raw, target, masks = frames(seed, n, step, box)
    colds = []
    for mask in masks:
        r = copy.deepcopy(raw)
        r["scene"] = {"target_mask": target, "obstacle_mask": mask}
        colds.append(parse_config(r))
    gripper = build_gripper(colds[0])  # for the check outside the clock
    warm = Replanner(colds[0])
    first = warm.plan()  # the first frame: a cold plan inside the replanner, not counted
    plan(colds[0])  # the same for the cold side's caches
    rows = []
    for k in range(1, n):
        t0 = time.perf_counter()
        res = warm.plan(obstacles=masks[k])
        t1 = time.perf_counter()
        cold = plan(colds[k])
        t2 = time.perf_counter()
        ok = res.solved and free_in_frame(target, masks[k], gripper, res.path)
        rows.append(
            {
                "warm_s": t1 - t0,
                "cold_s": t2 - t1,
                "reused": bool(res.stats["reused"]),
                "fields_kept": bool(res.stats["reused"]) and res.stats["fields_s"] == 0.0,
                "code": res.stats["replan"],
                "warm_ok": ok,
                "warm_solved": res.solved,
                "cold_solved": cold.solved,
            }
        )
    return {"first": first.solved, "rows": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=60, help="frames per scene (the first is not counted)")
    ap.add_argument("--step", type=int, default=3, help="cells the box moves a frame")
    ap.add_argument("--box", type=int, default=12, help="side of the moving box (cells)")
    ap.add_argument("--seeds", default="1,2,3", help="clutter scenes")
    args = ap.parse_args()

    from ompl import util as ou

    from omplgrasp.warmup import warmup

    ou.setLogLevel(ou.LOG_ERROR)
    warmup()
    seeds = [int(s) for s in args.seeds.split(",")]
    print(
        f"{SIZE}^2 clutter scenes (20 obstacles + a {args.box}-cell box moving {args.step} cells a frame), "
        f"{args.frames - 1} frames each, planner.stop: first"
    )
    print(
        f"{'seed':>4} {'warm /s':>8} {'cold /s':>8} {'ratio':>6} {'reused':>7} {'searched':>9} "
        f"{'reused ms':>10} {'searched ms':>12} {'cold ms':>8} {'warm ok':>8} {'cold ok':>8}"
    )
    everything = []
    for seed in seeds:
        out = run(seed, args.frames, args.step, args.box)
        rows = out["rows"]
        everything += rows
        line(str(seed), rows)
    if len(seeds) > 1:
        line("all", everything)
    codes = {}
    for r in everything:
        codes[r["code"]] = codes.get(r["code"], 0) + 1
    print("frames by stats['replan']: " + ", ".join(f"{k} {v}" for k, v in sorted(codes.items())))
    kept = sum(r["fields_kept"] for r in everything)
    print(f"reused frames that computed no fields (the last ones provably held): {kept}")
    rate = len(everything) / sum(r["warm_s"] for r in everything)
    verdict = "met" if rate >= TARGET_RATE else f"missed by {TARGET_RATE - rate:.1f}/s"
    print(f"target {TARGET_RATE:g} re-plans/s: {verdict} ({rate:.1f}/s)")


def line(name: str, rows: list[dict]) -> None:
    warm = sum(r["warm_s"] for r in rows)
    cold = sum(r["cold_s"] for r in rows)
    reused = [r["warm_s"] for r in rows if r["reused"]]
    searched = [r["warm_s"] for r in rows if not r["reused"]]

    def ms(xs):
        return f"{1e3 * statistics.mean(xs):.1f}" if xs else "-"

    n = len(rows)
    warm_ok = sum(r["warm_ok"] for r in rows)
    cold_ok = sum(r["cold_solved"] for r in rows)
    print(
        f"{name:>4} {n / warm:>8.1f} {n / cold:>8.1f} {cold / warm:>6.2f} {len(reused):>7} "
        f"{len(searched):>9} {ms(reused):>10} {ms(searched):>12} {ms([r['cold_s'] for r in rows]):>8} "
        f"{warm_ok:>4}/{n:<3} {cold_ok:>4}/{n:<3}"
    )


if __name__ == "__main__":
    main()
