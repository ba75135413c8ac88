"""Cost of the navigation function's parts against the grid size and the orientations.

A grid of debris (2 % of it occupied, 5-cell squares) and the benchmark suite's
middle gripper (fingers 30 x 6, palm 8, opening 50): the free-cell bitmap (FFT
correlations per orientation) and the wavefront (compiled BFS) from 50 seeds over
the whole space, for each grid size and ``K``, centre poses; the least wall time
of ``--repeats`` runs (the machine is shared); CPU seconds with ``--cpu``.

    python benchmarks/nav_cost.py [--sizes 128 256 512] [--orientations 36 72 144] [--cell 1]
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from omplgrasp.gripper import Gripper
from omplgrasp.navigation import free_cells


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="*", default=[128, 256, 512])
    ap.add_argument("--orientations", type=int, nargs="*", default=[36, 72, 144])
    ap.add_argument("--cell", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cpu", action="store_true", help="CPU seconds (process time), not wall")
    args = ap.parse_args()
    clock = time.process_time if args.cpu else time.perf_counter
    gripper = Gripper(30, 6, 8, 0, 50)
    free_cells(np.zeros((64, 64), bool), gripper, orientations=4).wave(np.array([0]), np.array([0]))  # warm
    print("| grid | K | cells | free cells s | wavefront s | total s |")
    print("|---|---|---|---|---|---|")
    for n in args.sizes:
        rng = np.random.default_rng(0)
        occ = cv2.dilate((rng.random((n, n)) < 0.0008).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
        for k in args.orientations:
            bitmap = wave = float("inf")
            for _ in range(args.repeats):
                t0 = clock()
                space = free_cells(occ, gripper, orientations=k, cell=args.cell, whole_cells=False)
                t1 = clock()
                seeds = np.flatnonzero(space.free.ravel())[:50]
                kept = space.wave(seeds, np.zeros(len(seeds), np.int64))  # kept, as the guide keeps it
                t2 = clock()
                del kept
                bitmap, wave = min(bitmap, t1 - t0), min(wave, t2 - t1)
            cells = f"{space.free.size / 1e6:.1f} M"
            print(f"| {n}² | {k} | {cells} | {bitmap:.3f} | {wave:.3f} | {bitmap + wave:.3f} |", flush=True)


if __name__ == "__main__":
    main()
