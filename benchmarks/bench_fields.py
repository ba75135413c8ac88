"""Speed of the two wavefront fields against OpenCV's L1 distance transform.

Prints, for grids of 256^2 .. 2048^2 cells with about 60 obstacles, the
milliseconds of ``border_field`` + ``focus_field`` and of one
``cv2.distanceTransform(src, cv2.DIST_L1, 3)`` on the same grid, measured in
this process, and their ratio (target: <= 6 at 1024^2).

    python benchmarks/bench_fields.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import statistics
import time

import cv2
import numpy as np

from omplgrasp.fields import border_field, focus_field


def scene(n: int, n_obstacles: int = 60, seed: int = 0):
    rng = np.random.default_rng(seed)
    target = np.zeros((n, n), bool)
    c, r = n // 2, n // 10
    target[c - r : c + r, c - r // 2 : c + r // 2] = True
    obstacles = np.zeros_like(target)
    size = max(4, n // 25)
    for _ in range(n_obstacles):
        x, y = rng.integers(0, n - size, 2)
        w, h = rng.integers(size // 4, size, 2)
        obstacles[y : y + h, x : x + w] = True
    obstacles &= ~target
    return target, obstacles, [(float(c), float(c))]


def median_ms(fn, repeat: int) -> float:
    fn()  # warm up (compiles on first use)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    print(f"{'grid':>10} {'fields ms':>10} {'cv2 L1 ms':>10} {'ratio':>7}")
    for n in (256, 512, 1024, 2048):
        target, obstacles, focus = scene(n)
        src = (~(target | obstacles)).astype(np.uint8)

        def fields(target=target, obstacles=obstacles, focus=focus):
            border_field(target, obstacles)
            focus_field(target, obstacles, focus)

        ours = median_ms(fields, args.repeat)
        ref = median_ms(lambda src=src: cv2.distanceTransform(src, cv2.DIST_L1, 3), args.repeat)
        print(f"{n:>5}x{n:<4} {ours:>10.2f} {ref:>10.2f} {ours / ref:>7.2f}")


if __name__ == "__main__":
    main()
