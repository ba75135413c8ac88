"""Camera-rate re-planning: a warm :class:`omplgrasp.Replanner` against a fresh
:func:`omplgrasp.plan` per frame, on 512^2 scenes, first grasp only.

The scenes are the clutter scenes of ``scaling.py`` (512^2, 20 obstacles, the
default gripper) in four scenarios, each frame given to both as bitmaps (the
target's and the obstacles'), as a segmentation would give them:

``box``
    the target still; a 12-cell box slides 3 cells a frame, back and forth
    across the workspace between the start's corner and the target (most frames
    leave the last path free, some cut it);
``drift``
    the target drifts 1.5 cells and turns 0.5 degrees a frame (back and forth,
    12 frames each way), and a disc obstacle (radius 10) moves 3 cells a frame
    as the box does;
``noise``
    ``drift`` with segmentation noise: the target's boundary jitters by a cell
    or two from frame to frame (a blurred, noisy threshold of its bitmap);
``shape``
    ``drift`` whose target changes shape every 8th frame (its box grows or
    shrinks by a third along one side): those frames are no rigid motion
    (the carried grasp, re-checked exactly, may still hold: ``reshaped``).

The fresh plans get their configs parsed before the clock starts.  Both run
in this process, frame by frame in turn, so they share its load.  Every
returned path and grasp is checked again outside the clock against a collision
grid and grasp checker built from the frame's own bitmaps (the exact
swept-footprint test of the whole path; the best grasp stable and free).

Prints per scenario the re-plans per second of both and their ratio, how the
frames were served (``stats["replan"]``), the verified results, and where a
replanner frame's time goes (scene build, fields, collision grid, tracking
estimate, re-checks, repair, search, the rest: glue).  ``--before`` turns the
tracking and repair off (the Replanner as it was: every moved target a full plan).

    python benchmarks/replan.py [--frames 60] [--seeds 1,2,3] [--scenarios box,drift,noise,shape] [--before]
"""

from __future__ import annotations

import argparse
import copy
import functools
import statistics
import time

import cv2
import numpy as np

SIZE = 512
TARGET_RATE = 50.0
TARGET_RATIO = 4.0
PHASES = ("scene", "fields", "grid", "estimate", "checks", "records", "repair", "search")


def frames(seed: int, n: int, scenario: str) -> tuple[dict, list[tuple[np.ndarray, np.ndarray]]]:
    """The raw config and ``n`` frames ``(target, obstacles)`` of a scenario (module docstring)."""
    from omplgrasp.benchmark import clutter_scene
    from omplgrasp.config import parse_config
    from omplgrasp.problem import build_scene

    raw = clutter_scene(seed, 20, size=SIZE)
    raw["planner"] = {"name": "potential_bfs", "time_limit": 5.0, "seed": seed, "stop": "first"}
    scene = build_scene(parse_config(raw))
    target0, still = scene.target.astype(np.uint8), scene.obstacles
    cy, cx = (float(v) for v in np.argwhere(target0).mean(axis=0))
    rng = np.random.default_rng(seed)
    row, lo, hi = int(0.3 * SIZE), 60, SIZE - 72
    span = hi - lo
    out = []
    for k in range(n):
        t = (3 * k) % (2 * span)
        x = lo + (t if t <= span else 2 * span - t)
        obstacles = still.copy()
        if scenario == "box":
            target = target0 > 0
            obstacles[row : row + 12, x : x + 12] = True
        else:
            s = k % 24 if k % 24 <= 12 else 24 - k % 24  # frames out from the first pose, 12 each way
            m = cv2.getRotationMatrix2D((cx, cy), 0.5 * s, 1.0)
            m[:, 2] += 1.5 * s * np.array([0.8, 0.6])
            src = target0
            if scenario == "shape" and k % 8 == 4:
                src = _reshaped(target0, k // 8)
            target = cv2.warpAffine(src, m, (SIZE, SIZE), flags=cv2.INTER_NEAREST) > 0
            if scenario == "noise":
                target = _jitter(target, rng)
            cv2.circle(obstacles.view(np.uint8), (x + 6, row + 6), 10, 1, -1)
        out.append((target, obstacles & ~target))
    return raw, out


def _jitter(target: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A noisy segmentation of ``target``: its boundary moved a cell or two, at random, smoothly."""
    noise = cv2.GaussianBlur(rng.standard_normal(target.shape).astype(np.float32), (0, 0), 3.0)
    noise *= 0.2 / max(float(noise.std()), 1e-6)
    soft = cv2.GaussianBlur(target.astype(np.float32), (0, 0), 1.0)
    out = (soft + noise) > 0.5
    n, labels, stats, _ = cv2.connectedComponentsWithStats(out.view(np.uint8), connectivity=4)
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA])) if n > 1 else out


def _reshaped(target: np.ndarray, k: int) -> np.ndarray:
    """``target`` grown (even ``k``) or cut (odd ``k``) by a third along its long side."""
    pts = cv2.findNonZero(target)
    (cx, cy), (w, h), angle = cv2.minAreaRect(pts)
    f = 4 / 3 if k % 2 == 0 else 2 / 3
    rect = ((cx, cy), (w * f, h) if w >= h else (w, h * f), angle)
    out = np.zeros_like(target)
    cv2.fillPoly(out, [np.round(cv2.boxPoints(rect)).astype(np.int32)], 1)
    return out


def valid_in_frame(target, obstacles, gripper, res) -> bool:
    """The result checked on a grid of the frame's own bitmaps: its whole path by the
    exact swept-footprint test, its best grasp stable and free, at the path's end."""
    from omplgrasp.collision import GridCollider
    from omplgrasp.grasp import GraspChecker
    from omplgrasp.plan import same_q
    from omplgrasp.scene import Scene

    if not res.solved:
        return False
    scene = Scene.from_masks(target, obstacles)
    collider = GridCollider(scene, gripper)
    path, q = res.path, res.grasps[0].q
    if not (collider.is_free(path[0]) and collider.path_free(path) < 0):
        return False
    check = GraspChecker(scene, gripper, collider=collider).check(q)
    return bool(check.stable and collider.is_free(q) and same_q(path[-1], q))


class Phases:
    """Seconds a replanner frame spends in each phase (:data:`PHASES`), by wrapping
    the functions :mod:`omplgrasp.replan` calls."""

    def __init__(self) -> None:
        self.now = dict.fromkeys(PHASES, 0.0)
        self.inner: list[float] = []

    def install(self) -> None:
        import omplgrasp.replan as rp
        from omplgrasp.grasp import GraspChecker

        for name, phase in (
            ("estimate_motion", "estimate"),
            ("regrasp", "checks"),
            ("pre_grasp", "checks"),
            ("verify_path", "checks"),
            ("route", "repair"),
            ("_served", "records"),
            ("run_problem", "search"),
        ):
            setattr(rp, name, self._timed(getattr(rp, name), phase))
        rp.Replanner._frame_scene = self._timed(rp.Replanner._frame_scene, "scene")
        GraspChecker.updated = self._timed(GraspChecker.updated, "grid")
        real_on, real_fields = rp.problem_on, rp.Fields

        @functools.wraps(real_on)
        def problem_on(*a, **k):
            t0 = time.perf_counter()
            p = real_on(*a, **k)
            total, fields = time.perf_counter() - t0, p.fields.time_s
            self.now["fields"] += fields
            self.now["grid"] += total - fields  # the collision grid, the checker and the OMPL set-up
            return p

        class Fields:
            compute = staticmethod(self._timed(real_fields.compute, "fields"))

        rp.problem_on, rp.Fields = problem_on, Fields

    def _timed(self, fn, phase):
        """``fn`` timed into ``phase``, less the time of the timed calls it makes."""
        inner = self.inner

        @functools.wraps(fn)
        def timed(*a, **k):
            inner.append(0.0)
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                total = time.perf_counter() - t0
                self.now[phase] += total - inner.pop()
                if inner:
                    inner[-1] += total

        return timed

    def take(self) -> dict:
        out, self.now = self.now, dict.fromkeys(PHASES, 0.0)
        return out


def before() -> None:
    """The Replanner without tracking and repair: a moved target or a cut path is a full plan."""
    import omplgrasp.replan as rp

    rp.Replanner._track = lambda self, *a: (None, None)
    rp.Replanner._carry = lambda self, *a: "path_blocked"


def run(seed: int, n: int, scenario: str, phases: Phases) -> list[dict]:
    from omplgrasp import Replanner, plan
    from omplgrasp.config import parse_config
    from omplgrasp.problem import build_gripper

    raw, seq = frames(seed, n, scenario)
    colds = []
    for target, obstacles in seq:
        r = copy.deepcopy(raw)
        r["scene"] = {"target_mask": target, "obstacle_mask": obstacles}
        colds.append(parse_config(r))
    gripper = build_gripper(colds[0])  # for the checks outside the clock
    warm = Replanner(colds[0])
    warm.plan()  # the first frame: a full plan inside the replanner, not counted
    plan(colds[0])  # the same for the fresh side's caches
    phases.take()
    rows = []
    for k in range(1, n):
        target, obstacles = seq[k]
        t0 = time.perf_counter()
        res = warm.plan(target=target, obstacles=obstacles)
        t1 = time.perf_counter()
        cold = plan(colds[k])
        t2 = time.perf_counter()
        rows.append(
            {
                "warm_s": t1 - t0,
                "cold_s": t2 - t1,
                "code": res.stats["replan"],
                "searched": res.stats["replan"] not in ("reused", "tracked", "repaired", "reshaped"),
                "warm_ok": valid_in_frame(target, obstacles, gripper, res),
                "warm_solved": res.solved,
                "cold_solved": cold.solved,
                "phases": phases.take(),
            }
        )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=60, help="frames per scene (the first is not counted)")
    ap.add_argument("--seeds", default="1,2,3", help="clutter scenes")
    ap.add_argument("--scenarios", default="box,drift,noise,shape")
    ap.add_argument(
        "--before", action="store_true", help="tracking and repair off (the Replanner before them)"
    )
    args = ap.parse_args()

    from ompl import util as ou

    from omplgrasp.warmup import warmup

    ou.setLogLevel(ou.LOG_ERROR)
    warmup()
    if args.before:
        before()
    phases = Phases()
    phases.install()
    seeds = [int(s) for s in args.seeds.split(",")]
    print(
        f"{SIZE}^2 clutter scenes (20 obstacles), {args.frames - 1} frames each, seeds {args.seeds}, "
        f"planner.stop: first{'; tracking and repair OFF' if args.before else ''}"
    )
    print(
        f"{'scenario':>8} {'warm /s':>8} {'fresh /s':>8} {'ratio':>6} {'warm ms':>8} {'p90 ms':>7} "
        f"{'fresh ms':>8} {'served':>7} {'searched':>9} {'warm ok':>8} {'fresh ok':>8}"
    )
    results = {}
    for scenario in args.scenarios.split(","):
        rows = [r for seed in seeds for r in run(seed, args.frames, scenario, phases)]
        results[scenario] = rows
        line(scenario, rows)
    for scenario, rows in results.items():
        codes: dict[str, int] = {}
        for r in rows:
            codes[r["code"]] = codes.get(r["code"], 0) + 1
        print(
            f"{scenario}: frames by stats['replan']: "
            + ", ".join(f"{k} {v}" for k, v in sorted(codes.items()))
        )
    print("where a replanner frame's time goes (mean ms a frame; glue = the rest of Replanner.plan):")
    print(f"{'scenario':>8} " + " ".join(f"{p:>8}" for p in PHASES) + f" {'glue':>8} {'total':>8}")
    for scenario, rows in results.items():
        mean = {p: 1e3 * statistics.mean(r["phases"][p] for r in rows) for p in PHASES}
        total = 1e3 * statistics.mean(r["warm_s"] for r in rows)
        glue = total - sum(mean.values())
        print(
            f"{scenario:>8} " + " ".join(f"{mean[p]:>8.2f}" for p in PHASES) + f" {glue:>8.2f} {total:>8.2f}"
        )
    moving = [r for s, rows in results.items() if s != "box" for r in rows]
    if moving:
        rate = len(moving) / sum(r["warm_s"] for r in moving)
        ratio = sum(r["cold_s"] for r in moving) / sum(r["warm_s"] for r in moving)
        print(
            f"moving targets: {rate:.1f} re-plans/s (target {TARGET_RATE:g}: "
            f"{'met' if rate >= TARGET_RATE else f'missed by {TARGET_RATE - rate:.1f}/s'}), "
            f"{ratio:.2f}x a fresh plan() (target {TARGET_RATIO:g}x: "
            f"{'met' if ratio >= TARGET_RATIO else 'missed'}); "
            f"verified in their own frames: {sum(r['warm_ok'] for r in moving)}/{len(moving)}"
        )


def line(name: str, rows: list[dict]) -> None:
    warm = [r["warm_s"] for r in rows]
    cold = [r["cold_s"] for r in rows]
    n = len(rows)
    searched = sum(r["searched"] for r in rows)
    p90 = 1e3 * float(np.quantile(warm, 0.9))
    print(
        f"{name:>8} {n / sum(warm):>8.1f} {n / sum(cold):>8.1f} {sum(cold) / sum(warm):>6.2f} "
        f"{1e3 * statistics.mean(warm):>8.1f} {p90:>7.1f} {1e3 * statistics.mean(cold):>8.1f} "
        f"{n - searched:>7} {searched:>9} {sum(r['warm_ok'] for r in rows):>4}/{n:<3} "
        f"{sum(r['cold_solved'] for r in rows):>4}/{n:<3}"
    )


if __name__ == "__main__":
    main()
