"""Time of the pictures of a large scene, against encoding one picture of that size.

A 2000 x 2000 scene (a disc target, two bars), one grasp, a 101-state path and
a 20,000-node search tree: ``render_scene``, ``render_result`` (with the tree)
and ``render_fields`` are each timed (median of ``--repeat`` runs), and so is,
as the reference measured in the same run, ``cv2.imencode`` of a 2000 x 2000
colour PNG, the least work any picture of the scene costs.

    python benchmarks/render_large.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import cv2
import numpy as np
import shapely

from omplgrasp import render
from omplgrasp.fields import border_field, focus_field
from omplgrasp.grasp import GraspChecker
from omplgrasp.gripper import Gripper
from omplgrasp.scene import Scene


def grasp_entry(check, gripper, vf) -> dict:
    """The result document's record of one checked grasp."""
    f1, f2, palm = gripper.polygons(check.q)
    return {
        "q": list(check.q),
        "stable": check.stable,
        "overlap": check.overlap,
        "potential": 0.0,
        "focus_distance": float(vf[int(round(check.q[1])), int(round(check.q[0]))]),
        "fingers": [f1.tolist(), f2.tolist()],
        "palm": palm.tolist(),
        "contacts": [[list(a), list(b)] for a, b in check.contacts],
    }


def median_s(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def large_case() -> tuple:
    """The scene, gripper, result document, tree (20,000 x 2) and fields (border, focus) drawn."""
    big = Scene.from_polygons(
        shapely.Point(1000, 1000).buffer(300),
        [shapely.box(200, 200, 600, 500), shapely.box(1500, 900, 1600, 1900)],
        shape=(2000, 2000),
    )
    g = Gripper(finger_length=400, finger_thickness=60, palm_thickness=80, min_opening=0, max_opening=700)
    check = GraspChecker(big, g).close((1000, 880, 0.0, 700))
    assert check.stable
    vf = focus_field(big.target, big.obstacles, big.focus_points)
    vb = border_field(big.target, big.obstacles)
    result = {
        "status": "exact_solution",
        "planner": "PotentialBestFirst",
        "start": [300, 1700, 0.5, 700],
        "grasps": [grasp_entry(check, g, vf)],
        "path": [[300 + 7 * i, 1700 - 7 * i, 0.5 - 0.005 * i, 700] for i in range(101)],
    }
    tree = np.random.default_rng(1).uniform(0, 2000, (20_000, 2))
    return big, g, result, tree, vb, vf


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    big, g, result, tree, vb, vf = large_case()
    picture = np.random.default_rng(2).integers(0, 255, (2000, 2000, 3), dtype=np.uint8)
    ref = median_s(lambda: cv2.imencode(".png", picture), args.repeat)
    rows = [
        ("render_scene", median_s(lambda: render.render_scene(big), args.repeat)),
        (
            "render_result (20k tree)",
            median_s(lambda: render.render_result(big, g, result, tree=tree), args.repeat),
        ),
        ("render_fields", median_s(lambda: render.render_fields(big, vb, vf), args.repeat)),
    ]
    print(f"reference: cv2.imencode of a 2000x2000 colour PNG  {ref * 1e3:8.1f} ms")
    for name, t in rows:
        print(f"{name:28s} {t * 1e3:8.1f} ms  {t / ref:6.2f}x the reference")


if __name__ == "__main__":
    main()
