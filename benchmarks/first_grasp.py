"""Warm first grasp: a new 512^2 cluttered problem planned in a process whose
kernels are loaded, from the call of :func:`omplgrasp.plan` to its result.

The scenes are the clutter scenes of ``scaling.py`` and ``replan.py`` (512^2,
20 obstacles, the default gripper, ``planner.stop: first``), one per seed,
given as polygons and as bitmaps (the polygons rasterised, as a segmentation
would give them; the configs are parsed before the clock starts).  Each
checkout (this one and, with ``--ref CHECKOUT``, another one: a ``git
worktree`` of an older revision) plans in a worker process of its own, warmed
up (:func:`omplgrasp.warmup.warmup` and one plan unmeasured); the workers plan
the same problem in turn, alternating which goes first, so that they share
the machine's load.

Prints per checkout the median and p90 of the wall time (and of the CPU time:
the machine is shared), the load average, where a plan's time goes (mean ms a
plan, each stage less the timed stages it calls: the scene, the gripper's
derived data, the fields, the clearance transform, the rest of the collision
grid and stability test, the up-front tests and the lattices (enumeration),
the search, the closings called from Python, the tree path's shortcut, the
re-checks of the grasps and paths, the quality measures, the result's
records, glue: the rest), the cost per pose of the batched footprint test
(:meth:`~omplgrasp.collision.GridCollider.codes`) and of the finger closing
(:meth:`~omplgrasp.grasp.GraspChecker.close_many`), the ratios new / ref, and
whether both checkouts returned the same results (status, path and grasps,
bit for bit).

    python benchmarks/first_grasp.py [--seeds 1-10] [--repeats 3] [--kinds polygons,bitmaps] [--ref CHECKOUT]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from replan import Phases

ROOT = Path(__file__).resolve().parents[1]
SIZE = 512
TARGET_MS = 20.0
STAGES = (
    "scene",
    "gripper",
    "fields",
    "clearance",
    "grid",
    "enumeration",
    "search",
    "closings",
    "shortcut",
    "re-checks",
    "quality",
    "records",
)
#: (module, attribute path, stage) of the functions timed into each stage; a name a
#: checkout lacks is skipped
TIMED = (
    ("omplgrasp.problem", "build_scene", "scene"),
    ("omplgrasp.problem", "build_gripper", "gripper"),
    ("omplgrasp.gripper", "Gripper._memo", "gripper"),
    ("omplgrasp.model", "Fields.compute", "fields"),
    ("omplgrasp.raster", "clearance", "clearance"),
    ("omplgrasp.collision", "GridCollider.__init__", "grid"),
    ("omplgrasp.grasp", "GraspChecker.__init__", "grid"),
    ("omplgrasp.model", "graspable_contour", "enumeration"),
    ("omplgrasp.plan", "diagnose", "enumeration"),
    ("omplgrasp.planners.potential_bfs", "PotentialBestFirst.solve", "search"),
    ("omplgrasp.grasp", "GraspChecker.close_many", "closings"),
    ("omplgrasp.grasp", "GraspChecker.close", "closings"),
    ("omplgrasp.motion", "shortcut", "shortcut"),
    ("omplgrasp.plan", "_path_to", "re-checks"),
    ("omplgrasp.plan", "pre_grasp", "re-checks"),
    ("omplgrasp.plan", "verify_path", "re-checks"),
    ("omplgrasp.grasp", "GraspChecker.check", "re-checks"),
    ("omplgrasp.collision", "GridCollider.is_free", "re-checks"),
    ("omplgrasp.plan", "QualityModel.configured", "quality"),
    ("omplgrasp.plan", "QualityModel.measure", "quality"),
    ("omplgrasp.plan", "make_grasp", "records"),
)


def parse_seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


# -- the worker: one checkout, warm ---------------------------------------------------
class Stages(Phases):
    """Seconds spent in each stage, each timed function less the timed calls it makes
    (``replan.py``'s timer, on the stages of :data:`TIMED`)."""

    def __init__(self) -> None:
        super().__init__()
        self.now = dict.fromkeys(STAGES, 0.0)

    def install(self) -> None:
        import importlib

        for module, name, stage in TIMED:
            owner = importlib.import_module(module)
            *path, attr = name.split(".")
            for part in path:
                owner = getattr(owner, part, None)
            if owner is None or not hasattr(owner, attr):
                continue
            raw = owner.__dict__.get(attr) if isinstance(owner, type) else getattr(owner, attr)
            if isinstance(raw, classmethod):
                setattr(owner, attr, classmethod(self._timed(raw.__func__, stage)))
            elif isinstance(raw, staticmethod):
                setattr(owner, attr, staticmethod(self._timed(raw.__func__, stage)))
            else:
                setattr(owner, attr, self._timed(getattr(owner, attr), stage))

    def take(self) -> dict:
        out, self.now = self.now, dict.fromkeys(STAGES, 0.0)
        return out


def raw_scene(seed: int) -> dict:
    from omplgrasp.benchmark import clutter_scene

    raw = clutter_scene(seed, 20, size=SIZE)
    raw["planner"] = {"name": "potential_bfs", "time_limit": 10.0, "seed": seed, "stop": "first"}
    return raw


def config(seed: int, kind: str):
    from omplgrasp.config import parse_config

    raw = raw_scene(seed)
    if kind == "bitmaps":
        from omplgrasp.problem import build_scene

        scene = build_scene(parse_config(raw))
        raw["scene"] = {"target_mask": scene.target.copy(), "obstacle_mask": scene.obstacles.copy()}
    return parse_config(raw)


def digest(res) -> str:
    """A fingerprint of a result: status, path and grasps, bit for bit."""
    h = hashlib.sha1(str(res.status).encode())
    if res.path is not None:
        h.update(np.ascontiguousarray(res.path, np.float64).tobytes())
    for g in res.grasps:
        h.update(np.asarray(g.q, np.float64).tobytes())
        h.update(repr((g.overlap, g.focus_distance, g.quality)).encode())
    return h.hexdigest()[:12]


def per_pose(cfg, n: int = 20_000) -> dict:
    """ns a pose of the batched footprint test (uniform poses, and poses over the target)
    and of the finger closing (open poses over the target)."""
    from omplgrasp.problem import build_problem

    p = build_problem(cfg)
    h, w = p.scene.shape
    rng = np.random.default_rng(0)
    g = p.gripper
    uniform = np.column_stack(
        [
            rng.uniform(0, w - 1, n),
            rng.uniform(0, h - 1, n),
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(g.min_opening, g.max_opening, n),
        ]
    )
    ty, tx = np.nonzero(p.scene.target)
    pick = rng.integers(0, len(tx), n)
    over = np.column_stack(
        [
            tx[pick] + rng.uniform(-2, 2, n),
            ty[pick] + rng.uniform(-2, 2, n),
            rng.uniform(-np.pi, np.pi, n),
            np.full(n, float(g.max_opening)),
        ]
    )

    def ns(fn, qs):
        fn(qs[:100])
        best = min(_clock(fn, qs) for _ in range(5))
        return 1e9 * best / len(qs)

    return {
        "codes_uniform_ns": ns(p.collider.codes, uniform),
        "codes_target_ns": ns(p.collider.codes, over),
        "close_ns": ns(p.checker.close_many, over[: n // 4]),
    }


def _clock(fn, qs) -> float:
    t0 = time.perf_counter()
    fn(qs)
    return time.perf_counter() - t0


def worker() -> None:
    """Plan the problems asked on stdin (``seed kind`` lines), answer JSON lines."""
    from ompl import util as ou

    from omplgrasp.plan import plan
    from omplgrasp.warmup import warmup

    ou.setLogLevel(ou.LOG_ERROR)
    warmup()
    stages = Stages()
    stages.install()
    cfgs: dict = {}
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        words = line.split()
        if not words:
            continue
        if words[0] == "pose":
            print(json.dumps(per_pose(config(int(words[1]), "polygons"))), flush=True)
            continue
        seed, kind = int(words[0]), words[1]
        key = (seed, kind)
        if key not in cfgs:
            cfgs[key] = config(seed, kind)
        stages.take()
        c0, t0 = time.process_time(), time.perf_counter()
        res = plan(cfgs[key])
        t1, c1 = time.perf_counter(), time.process_time()
        print(
            json.dumps(
                {
                    "wall": t1 - t0,
                    "cpu": c1 - c0,
                    "stages": stages.take(),
                    "status": str(res.status),
                    "expansions": res.stats.get("expansions"),
                    "digest": digest(res),
                }
            ),
            flush=True,
        )


# -- the driver ----------------------------------------------------------------------
class Worker:
    def __init__(self, tree: Path) -> None:
        env = {**os.environ, "PYTHONPATH": str(tree)}
        self.tree = tree
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--worker"],
            cwd=tree,
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        assert json.loads(self.proc.stdout.readline())["ready"]

    def ask(self, line: str) -> dict:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        answer = self.proc.stdout.readline()
        if not answer:
            sys.exit(f"first_grasp: the worker of {self.tree} ended")
        return json.loads(answer)

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def quantile(values, q: float) -> float:
    return float(np.quantile(np.asarray(values, float), q))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="1-10", help="clutter scenes, e.g. 1-10 or 1,3,5")
    ap.add_argument("--repeats", type=int, default=3, help="plans of each problem (medians over all)")
    ap.add_argument("--kinds", default="polygons,bitmaps")
    ap.add_argument("--ref", type=Path, help="another checkout to measure in the same run")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker()
        return
    seeds, kinds = parse_seeds(args.seeds), args.kinds.split(",")
    trees = [("new", ROOT)] + ([("ref", args.ref.resolve())] if args.ref else [])
    workers = {name: Worker(tree) for name, tree in trees}
    for w in workers.values():  # unmeasured: the first plan of each kind of scene
        for kind in kinds:
            w.ask(f"{seeds[0]} {kind}")
    rows: dict = {name: {kind: [] for kind in kinds} for name in workers}
    loads = [os.getloadavg()[0]]
    order = list(workers)
    for _ in range(args.repeats):
        for seed in seeds:
            for kind in kinds:
                order.reverse()
                for name in order:
                    r = workers[name].ask(f"{seed} {kind}")
                    r["seed"] = seed
                    rows[name][kind].append(r)
        loads.append(os.getloadavg()[0])
    poses = {name: w.ask(f"pose {seeds[0]}") for name, w in workers.items()}
    for w in workers.values():
        w.close()

    print(
        f"warm first grasp, {SIZE}^2 clutter scenes (20 obstacles, default gripper, stop: first), "
        f"seeds {args.seeds}, {args.repeats} plans each; load average {min(loads):.2f}-{max(loads):.2f}"
    )
    print(
        f"{'checkout':>8} {'kind':>9} {'median ms':>9} {'p90 ms':>7} {'cpu med':>7} {'cpu p90':>7} "
        f"{'solved':>7}"
    )
    for name in workers:
        for kind in kinds:
            rs = rows[name][kind]
            wall, cpu = [1e3 * r["wall"] for r in rs], [1e3 * r["cpu"] for r in rs]
            solved = sum(r["status"] == "exact_solution" for r in rs)
            print(
                f"{name:>8} {kind:>9} {statistics.median(wall):>9.1f} {quantile(wall, 0.9):>7.1f} "
                f"{statistics.median(cpu):>7.1f} {quantile(cpu, 0.9):>7.1f} {solved:>3}/{len(rs):<3}"
            )
    print("where a plan's time goes (mean ms a plan, wall; glue = the rest of plan()):")
    print(
        f"{'checkout':>8} {'kind':>9} "
        + " ".join(f"{s[:9]:>9}" for s in STAGES)
        + f" {'glue':>9} {'total':>9}"
    )
    for name in workers:
        for kind in kinds:
            rs = rows[name][kind]
            mean = {s: 1e3 * statistics.mean(r["stages"][s] for r in rs) for s in STAGES}
            total = 1e3 * statistics.mean(r["wall"] for r in rs)
            print(
                f"{name:>8} {kind:>9} "
                + " ".join(f"{mean[s]:>9.2f}" for s in STAGES)
                + f" {total - sum(mean.values()):>9.2f} {total:>9.2f}"
            )
    print(f"cost per pose (ns; seed {seeds[0]}, minimum of 5):")
    for name, p in poses.items():
        print(f"{name:>8} " + ", ".join(f"{k} {v:.0f}" for k, v in p.items()))
    medians = {
        name: statistics.median(1e3 * r["wall"] for kind in kinds for r in rows[name][kind])
        for name in workers
    }
    if "ref" in workers:
        for kind in kinds:
            new = statistics.median(r["wall"] for r in rows["new"][kind])
            ref = statistics.median(r["wall"] for r in rows["ref"][kind])
            ncpu = statistics.median(r["cpu"] for r in rows["new"][kind])
            rcpu = statistics.median(r["cpu"] for r in rows["ref"][kind])
            print(f"{kind}: new / ref median wall {new / ref:.2f}, cpu {ncpu / rcpu:.2f}")
        for key in poses["new"]:
            print(f"{key}: new / ref {poses['new'][key] / poses['ref'][key]:.2f}")
        same = all(
            a["digest"] == b["digest"] for kind in kinds for a, b in zip(rows["new"][kind], rows["ref"][kind])
        )
        print(f"results identical to ref (status, path, grasps): {'yes' if same else 'NO'}")
    new = medians["new"]
    verdict = "met" if new <= TARGET_MS else f"missed by {new - TARGET_MS:.1f} ms"
    print(f"target: median at most {TARGET_MS:g} ms: {verdict} ({new:.1f} ms, every kind)")


if __name__ == "__main__":
    main()
