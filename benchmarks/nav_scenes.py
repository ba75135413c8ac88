"""The navigation function against the paper's potential and the two-phase baseline,
on scenes the project does not ship (issue 21).

Scenes (built here): scikit-image's ``coins`` photo with a small gripper, a box in
a ring of pegs with one narrow way in, a thick part among debris (a tight fit),
concave targets (an L, a U, a ring), a tiny target, and the debris scene at 512².

For each scene and each of ``paper`` (``potential_bfs``, the paper's potential),
``navigation`` (``potential_bfs`` with ``potential: navigation``), ``combined``
(``potential: combined``) and
``antipodal_rrtconnect`` (the two-phase pipeline): the status, the time to the
first grasp and to the end (``planner.stop`` as configured: ``converged``), and
grasps[0]'s focus distance; against an independent reference: the best stable
grasp of a 144-orientation, 0.5-cell lattice (the project's own stability test),
``ref`` the best one whose pre-grasp the start reaches on a full-resolution
navigation function (144 orientations, 1-cell cells, centre poses), ``met`` when
grasps[0] lies within ``max(3 cells, 10% of the target's equivalent radius)``
of ``ref``.

``--repeats N`` plans each scene N times (the same seed: the same search) and reports
the least first-grasp, end and CPU (``cpu_s``: the whole ``plan`` call) seconds, the
machine being shared.

    python benchmarks/nav_scenes.py [--only coins pegs] [--time-limit 10] [--no-reference] [--repeats 3]
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

GRIPPERS = {
    "coins": {
        "finger_length": 26,
        "finger_thickness": 5,
        "palm_thickness": 6,
        "min_opening": 0,
        "max_opening": 52,
    },
    "mid": {
        "finger_length": 30,
        "finger_thickness": 6,
        "palm_thickness": 8,
        "min_opening": 0,
        "max_opening": 50,
    },
    "small": {
        "finger_length": 20,
        "finger_thickness": 4,
        "palm_thickness": 5,
        "min_opening": 0,
        "max_opening": 34,
    },
    "tiny": {
        "finger_length": 12,
        "finger_thickness": 3,
        "palm_thickness": 3,
        "min_opening": 0,
        "max_opening": 16,
    },
}


def _square(x: float, y: float, s: float) -> list[list[float]]:
    return [[x - s, y - s], [x + s, y - s], [x + s, y + s], [x - s, y + s]]


def _debris(rng, n: int, shape: int, keep_out: list[tuple[float, float, float]], size=(3, 7)) -> list:
    out = []
    while len(out) < n:
        x, y = rng.uniform(8, shape - 8, 2)
        if any(math.hypot(x - a, y - b) < r for a, b, r in keep_out):
            continue
        out.append(_square(x, y, rng.uniform(*size)))
    return out


def scenes(folder: Path) -> list[dict]:
    """The raw configs, each ``{"name", "raw"}``."""
    import cv2
    import shapely
    from shapely import affinity

    from omplgrasp.benchmark.suite import first_free_start

    rng = np.random.default_rng(21)
    out = []
    try:
        from skimage import data

        path = folder / "coins.png"
        cv2.imwrite(str(path), data.coins())
        raw = {"scene": {"image": str(path), "target": {"select": "center"}}, "gripper": GRIPPERS["coins"]}
        raw["start"] = first_free_start(raw)
        out.append({"name": "coins", "raw": raw})
        # a start between the coins that the guide joins to a goal (114 of its cells away)
        out.append({"name": "coins_mid", "raw": {**raw, "start": [120.0, 96.0, 0.0, 52.0]}})
    except ImportError:
        pass
    # a box in a ring of pegs, the way in facing away from the start
    pegs = []
    for k in range(20):
        a = 2 * math.pi * k / 20
        if abs(math.remainder(a - math.pi / 2, 2 * math.pi)) < 0.4:
            continue
        pegs.append(_square(128 + 80 * math.cos(a), 128 + 80 * math.sin(a), 7))
    out.append(
        {
            "name": "pegs",
            "raw": {
                "scene": {
                    "polygons": {"shape": [256, 256], "target": _square(128, 128, 15), "obstacles": pegs}
                },
                "gripper": GRIPPERS["mid"],
                "start": [128.0, 24.0, 0.0, 50.0],
            },
        }
    )

    # a thick part among debris: 44 wide for an opening of 50
    def debris_scene(scale: int) -> dict:
        c = 128 * scale
        part = affinity.rotate(shapely.box(c - 22, c - 15, c + 22, c + 15), 20, origin=(c, c))
        part = [list(p) for p in part.exterior.coords[:-1]]
        sub = np.random.default_rng(5)
        obs = _debris(sub, 40 * scale * scale, 256 * scale, [(c, c, 48), (c, 24, 40)])
        return {
            "scene": {"polygons": {"shape": [256 * scale, 256 * scale], "target": part, "obstacles": obs}},
            "gripper": GRIPPERS["mid"],
            "start": [float(c), 24.0, 0.0, 50.0],
        }

    out.append({"name": "debris", "raw": debris_scene(1)})
    # concave targets with a little clutter
    ell = shapely.box(70, 60, 90, 140).union(shapely.box(70, 120, 140, 140))
    you = (
        shapely.box(60, 60, 80, 140)
        .union(shapely.box(60, 120, 140, 140))
        .union(shapely.box(120, 60, 140, 140))
    )
    ring = shapely.Point(100, 100).buffer(36).difference(shapely.Point(100, 100).buffer(22))
    for name, geom in (("L", ell), ("U", you), ("ring", ring)):
        obs = _debris(rng, 12, 200, [(100, 100, 70), (100, 20, 30)])
        poly = [list(p) for p in geom.exterior.coords[:-1]]
        out.append(
            {
                "name": name,
                "raw": {
                    "scene": {"polygons": {"shape": [200, 200], "target": poly, "obstacles": obs}},
                    "gripper": GRIPPERS["small"],
                    "start": [100.0, 20.0, 0.0, 34.0],
                },
            }
        )
    obs = _debris(rng, 14, 160, [(80, 80, 22), (80, 14, 16)], size=(2, 4))
    out.append(
        {
            "name": "tiny",
            "raw": {
                "scene": {"polygons": {"shape": [160, 160], "target": _square(80, 80, 3), "obstacles": obs}},
                "gripper": GRIPPERS["tiny"],
                "start": [80.0, 14.0, 0.0, 16.0],
            },
        }
    )
    out.append({"name": "debris512", "raw": debris_scene(2)})
    return out


def reference(problem, cell: int = 1) -> tuple[float | None, float | None, str]:
    """``(best lattice focus distance, best reachable one, what was covered)`` of a
    144-orientation, 0.5-cell lattice, reachability by a full-resolution navigation function."""
    from omplgrasp.candidates import enumerate_lattice
    from omplgrasp.navigation import build_navigation

    enum = enumerate_lattice(problem.checker, problem.fields.focus, orientations=144, spacing=0.5, openings=3)
    if not enum.candidates:
        return None, None, enum.describe()
    sc = problem.scene
    fargs = (problem.collider.foot, problem.collider.grid)
    nav = build_navigation(
        sc.target | sc.obstacles,
        problem.gripper,
        enum.candidates,
        fargs,
        orientations=144,
        cell=cell,
        whole_cells=False,
        enumeration=enum.describe(),
    )
    return enum.candidates[0].focus_distance, nav.best_reachable(problem.start), nav.covered


METHODS = {
    "paper": {"name": "potential_bfs", "params": {"potential": "paper"}},
    "navigation": {"name": "potential_bfs", "params": {"potential": "navigation"}},
    "combined": {"name": "potential_bfs", "params": {"potential": "combined"}},
    "antipodal": {"name": "antipodal_rrtconnect"},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", nargs="*")
    ap.add_argument("--methods", nargs="*", default=list(METHODS))
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--no-reference", action="store_true")
    ap.add_argument("--repeats", type=int, default=1, help="plans per scene and method (least times)")
    ap.add_argument("--rank", default=None, help="quality.rank of the plans (default: the scenes')")
    ap.add_argument(
        "--seeds",
        type=int,
        default=1,
        help="planner seeds 1..N: the table is seed 1's, `met` adds how many seeds met the tolerance",
    )
    args = ap.parse_args()
    from ompl import util as ou

    from omplgrasp.config import parse_config
    from omplgrasp.plan import plan
    from omplgrasp.problem import build_problem

    ou.setLogLevel(ou.LOG_ERROR)
    ou.RNG.setSeed(1)
    tmp = tempfile.TemporaryDirectory()
    todo = [s for s in scenes(Path(tmp.name)) if not args.only or s["name"] in args.only]
    cols = "scene grid lattice ref tol method status first_s time_s cpu_s grasps[0] met expansions".split()
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    rows = []
    for scene in todo:
        problem = build_problem(parse_config(scene["raw"]))
        h, w = problem.scene.shape
        area = int(problem.scene.target.sum())
        tol = max(3.0, 0.1 * math.sqrt(area / math.pi))
        if args.no_reference:
            lower = ref = None
        else:
            t0 = time.perf_counter()
            lower, ref, _ = reference(problem, cell=1 if h * w <= 300 * 300 else 2)
            ref_s = time.perf_counter() - t0
            print(f"<!-- {scene['name']}: reference in {ref_s:.1f} s -->", flush=True)
        for method in args.methods:
            raw = dict(scene["raw"])
            raw["planner"] = {**METHODS[method], "time_limit": args.time_limit, "seed": 1}
            if args.rank:
                raw["quality"] = {**raw.get("quality", {}), "rank": args.rank}
            firsts, times, cpus = [], [], []
            for _ in range(max(1, args.repeats)):
                c0 = time.process_time()
                res = plan(parse_config(raw))
                cpus.append(time.process_time() - c0)
                firsts.append(res.stats.get("first_grasp_s"))
                times.append(res.stats.get("time_s"))
            st = res.stats
            g0 = res.grasps[0].focus_distance if res.grasps else None
            if ref is None or g0 is None:
                met = "-" if ref is None and g0 is None else ("no" if g0 is None else "n/a")
            else:
                met = "yes" if g0 <= ref + tol else "no"
            if args.seeds > 1 and ref is not None:  # the same scene and method, other seeds
                ok = int(met == "yes")
                for seed in range(2, args.seeds + 1):
                    other = plan(parse_config({**raw, "planner": {**raw["planner"], "seed": seed}}))
                    ok += bool(other.grasps) and other.grasps[0].focus_distance <= ref + tol
                met += f" ({ok}/{args.seeds} seeds)"
            solved = [v for v in firsts if v is not None]
            # the least over the repeats that found a grasp (a two-phase pipeline may not every time)
            first = min(solved) if solved else None
            runs = "" if len(solved) in (0, len(firsts)) else f" ({len(solved)}/{len(firsts)} runs)"
            row = {
                "scene": scene["name"],
                "method": method,
                "first": first,
                "time": min(times) if None not in times else None,
                "cpu": min(cpus),
                "status": str(res.status),
            }
            rows.append(row)

            def f(v, spec="g"):
                return "-" if v is None else format(v, spec)

            print(
                f"| {scene['name']} | {w}x{h} | {f(lower)} | {f(ref)} | {tol:.1f} | {method} | "
                f"{res.status}{runs} | "
                f"{f(row['first'], '.3f')} | {f(row['time'], '.2f')} | {row['cpu']:.2f} | {f(g0)} | {met} | "
                f"{f(st.get('expansions'))} |",
                flush=True,
            )
            if args.rank and res.grasps:
                q = res.grasps[0].quality
                nav = st.get("navigation_s")
                print(
                    f"<!-- {scene['name']}: grasps[0] epsilon {q.epsilon:.4g}, robust {q.robust}, "
                    f"navigation_s {nav} -->",
                    flush=True,
                )
    # first-grasp medians of the scenes every method solved
    for method in args.methods:
        firsts = [r["first"] for r in rows if r["method"] == method and r["first"] is not None]
        if firsts:
            print(
                f"<!-- {method}: first grasp median {statistics.median(firsts):.3f} s, "
                f"worst {max(firsts):.3f} s "
                f"over {len(firsts)} solved scenes -->"
            )


if __name__ == "__main__":
    main()
