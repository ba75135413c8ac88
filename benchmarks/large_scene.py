"""Peak memory and time of one plan on a large scene (default 4096 x 4096).

The clutter scene of ``scaling.py`` (20 obstacles, gripper scaled with it) is
drawn as a camera image (dark objects on a bright, slightly noisy table) and
saved as a PNG, then planned from the config in a fresh process: reading,
segmentation, fields and the search all count.  The same scene given as
polygons is planned too, and, as the reference measured in the same run, a
process that only loads omplgrasp and its compiled kernels.

Peak memory is the process's maximum resident set.  The target is at most
1.5 GB for a 4096^2 scene.

    python benchmarks/large_scene.py [--size 4096] [--seed 1] [--time-limit 60]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

LIMIT_MB = 1536


def camera_image(raw: dict, path: str, seed: int) -> None:
    """The polygons scene as an 8-bit camera image: objects dark on a bright table."""
    import cv2
    import shapely

    h, w = raw["scene"]["polygons"]["shape"]
    rng = np.random.default_rng(seed)
    img = np.clip(rng.normal(200, 4, (h, w)), 0, 255).astype(np.uint8)
    poly = raw["scene"]["polygons"]
    for wkt in [poly["target"], *poly["obstacles"]]:
        g = shapely.from_wkt(wkt)
        for part in getattr(g, "geoms", [g]):
            pts = np.round(np.asarray(part.exterior.coords) * 16).astype(np.int32)
            cv2.fillPoly(img, [pts], 60, lineType=cv2.LINE_AA, shift=4)
    cv2.imwrite(path, img)


def one(kind: str, size: int, seed: int, time_limit: float, image: str) -> dict:
    from ompl import util as ou

    from omplgrasp.config import parse_config
    from omplgrasp.plan import plan
    from omplgrasp.warmup import warmup

    ou.setLogLevel(ou.LOG_ERROR)
    if kind == "reference":
        warmup()
        return {"peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
    from scaling import BASE, scene

    raw = scene(size / BASE, 20, seed)
    raw["planner"]["time_limit"] = time_limit
    if kind == "image":
        raw["scene"] = {"image": image, "max_pixels": size * size}
    r = plan(parse_config(raw))
    return {
        "status": r.status,
        "grasps": len(r.grasps),
        "fields_s": r.stats["fields_s"],
        "first_grasp_s": r.stats["first_grasp_s"],
        "time_s": r.stats["time_s"],
        "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def measure(kind: str, args, image: str) -> dict:
    cmd = [sys.executable, __file__, "--one", kind, "--size", str(args.size), "--seed", str(args.seed)]
    cmd += ["--time-limit", str(args.time_limit), "--image", image]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=4096)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--one", help=argparse.SUPPRESS)
    ap.add_argument("--image", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(one(args.one, args.size, args.seed, args.time_limit, args.image)))
        return
    from scaling import BASE, scene

    with tempfile.TemporaryDirectory() as tmp:
        image = os.path.join(tmp, "scene.png")
        camera_image(scene(args.size / BASE, 20, args.seed), image, args.seed)
        # twice: the first run may compile kernels whose cache is stale
        ref = min((measure("reference", args, image) for _ in range(2)), key=lambda r: r["peak_mb"])
        rows = {kind: measure(kind, args, image) for kind in ("image", "polygons")}
    print(f"{args.size}x{args.size} clutter scene, 20 obstacles, seed {args.seed}")
    print(f"reference (omplgrasp loaded, kernels compiled): peak {ref['peak_mb']:.0f} MB")
    head = ("input", "status", "fields s", "1st grasp s", "total s", "peak MB", "/ ref")
    print(" ".join(f"{h:>{n}}" for h, n in zip(head, (9, 15, 9, 12, 8, 8, 6))))
    for kind, r in rows.items():
        first = "-" if r["first_grasp_s"] is None else f"{r['first_grasp_s']:.2f}"
        print(
            f"{kind:>9} {r['status']:>15} {r['fields_s']:>9.2f} {first:>12} {r['time_s']:>8.2f} "
            f"{r['peak_mb']:>8.0f} {r['peak_mb'] / ref['peak_mb']:>6.2f}"
        )
    worst = max(r["peak_mb"] for r in rows.values())
    verdict = "met" if worst <= LIMIT_MB else "MISSED"
    print(f"target: peak <= {LIMIT_MB} MB: {verdict} (worst {worst:.0f} MB)")


if __name__ == "__main__":
    main()
