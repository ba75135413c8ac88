"""Speed of the two wavefront fields against OpenCV's L1 distance transform.

Prints, for grids of 256^2 .. 2048^2 cells with about 60 obstacles, the
milliseconds of

* ``both``: :func:`~omplgrasp.fields.border_and_focus_fields` (the two waves
  in two threads when the process may use two CPUs, as ``Fields.compute``
  runs them);
* ``1 thread``: ``border_field`` then ``focus_field``;
* ``cv2 L1``: one ``cv2.distanceTransform(src, cv2.DIST_L1, 3)`` on the same
  grid (single-threaded);

and the ratios to ``cv2 L1`` (target: both fields within 4x at 1024^2 and
2048^2).  All are measured in this process, interleaved repetition by
repetition in a rotating order (the median of each); ``--old FILE`` adds a former
``omplgrasp/fields.py`` (e.g. ``git show main:omplgrasp/fields.py >
/tmp/fields_old.py``) as a reference, and checks that it gives the same fields.

    python benchmarks/bench_fields.py [--repeat 9] [--old /tmp/fields_old.py]
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from omplgrasp.fields import border_and_focus_fields, border_field, focus_field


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


def medians_ms(fns: dict, repeat: int) -> dict:
    """Median milliseconds of each function, run in turn ``repeat`` times."""
    for fn in fns.values():
        fn()  # warm up (compiles on first use)
    times = {k: [] for k in fns}
    names = list(fns)
    for i in range(repeat):
        # each repetition in another order: none always follows the same one
        for k in names[i % len(names) :] + names[: i % len(names)]:
            t0 = time.perf_counter()
            fns[k]()
            times[k].append(time.perf_counter() - t0)
    return {k: 1e3 * statistics.median(v) for k, v in times.items()}


def load(path: str):
    # under its file's name: numba's cache of the file refers to the module by it
    name = Path(path).stem
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--old", metavar="FILE", help="a former omplgrasp/fields.py to measure alongside")
    ap.add_argument("--sizes", type=int, nargs="+", default=[256, 512, 1024, 2048])
    args = ap.parse_args()
    old = load(args.old) if args.old else None
    head = f"{'grid':>10} {'both ms':>8} {'1 thread':>8} {'cv2 L1':>7} {'both/cv2':>8} {'1thr/cv2':>8}"
    print(head + (f" {'old ms':>7} {'old/cv2':>7}" if old else ""))
    for n in args.sizes:
        print(row(n, args.repeat, old), flush=True)


def row(n: int, repeat: int, old) -> str:
    """The table's line of an n x n grid."""
    target, obstacles, focus = scene(n)
    src = (~(target | obstacles)).astype(np.uint8)
    fns = {
        "both": lambda: border_and_focus_fields(target, obstacles, focus),
        "one": lambda: (border_field(target, obstacles), focus_field(target, obstacles, focus)),
        "cv2": lambda: cv2.distanceTransform(src, cv2.DIST_L1, 3),
    }
    if old:
        fns["old"] = lambda: (old.border_field(target, obstacles), old.focus_field(target, obstacles, focus))
        for a, b in zip(fns["both"](), fns["old"]()):
            np.testing.assert_array_equal(a, b)
    ms = medians_ms(fns, repeat)
    ref = ms["cv2"]
    line = f"{n:>5}x{n:<4} {ms['both']:>8.2f} {ms['one']:>8.2f} {ref:>7.2f} "
    line += f"{ms['both'] / ref:>8.2f} {ms['one'] / ref:>8.2f}"
    if old:
        line += f" {ms['old']:>7.2f} {ms['old'] / ref:>7.2f}"
    return line


if __name__ == "__main__":
    main()
