"""Before and after, in the same run: the shipped configs planned by a
reference revision and by the working tree, in alternating fresh processes.

For each config and run: status, number of grasps, best focus distance,
time to the first grasp and whole planning time (from the result JSON), and
whether the two revisions return the same grasps and path.  Medians and the
ratio new / reference are printed as a Markdown table.

    python benchmarks/versus.py --ref HEAD~3 [--runs 3] [--configs paper_fig2 rrtstar]

The reference is checked out with ``git worktree`` into a temporary folder
and imported from there (``PYTHONPATH``); its compiled kernels are built by
a first, unmeasured run.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the shipped configs (the suite file is a benchmark, not a config)
CONFIGS = sorted(p.stem for p in (ROOT / "configs").glob("*.yaml") if p.stem != "bench_suite")


def plan(tree: Path, config: str, out: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    cmd = [sys.executable, "-m", "omplgrasp", "plan", str(tree / "configs" / f"{config}.yaml")]
    subprocess.run([*cmd, "--json", str(out), "--quiet"], env=env, cwd=tree, check=False)
    return json.loads(out.read_text())


def summary(doc: dict) -> dict:
    grasps = doc["grasps"]
    return {
        "status": doc["status"],
        "grasps": len(grasps),
        "best": grasps[0]["focus_distance"] if grasps else None,
        "first": doc["stats"].get("first_grasp_s"),
        "time": doc["stats"]["time_s"],
        "key": ([g["q"] for g in grasps], doc["path"]),
    }


def median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", required=True, help="git revision to compare against")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--configs", nargs="*", default=CONFIGS)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="omplgrasp-versus-"))
    ref = tmp / "ref"
    subprocess.run(
        ["git", "worktree", "add", "--detach", str(ref), args.ref], cwd=ROOT, check=True, capture_output=True
    )
    try:
        trees = {"ref": ref, "new": ROOT}
        for tree in trees.values():  # compile and cache the kernels, unmeasured
            plan(tree, args.configs[0], tmp / "warm.json")
        rows = []
        for config in args.configs:
            got = {name: [] for name in trees}
            for run in range(args.runs):
                for name, tree in trees.items():
                    got[name].append(summary(plan(tree, config, tmp / f"{name}-{run}.json")))
            r, n = got["ref"], got["new"]
            same = all(a["key"] == b["key"] for a, b in zip(r, n))
            fr, fn = median(x["first"] for x in r), median(x["first"] for x in n)
            tr, tn = median(x["time"] for x in r), median(x["time"] for x in n)
            rows.append(
                f"| {config} | {r[0]['status']} / {n[0]['status']} | {r[0]['grasps']} / {n[0]['grasps']} "
                f"| {r[0]['best']} / {n[0]['best']} | {_f(fr)} / {_f(fn)} | {_ratio(fn, fr)} "
                f"| {_f(tr)} / {_f(tn)} | {'yes' if same else 'no'} |"
            )
        print(f"reference {args.ref} against the working tree, {args.runs} run(s) each, medians\n")
        print("| config | status | grasps | best focus distance | first grasp s | ratio | time s | same |")
        print("|---|---|---|---|---|---|---|---|")
        print("\n".join(rows))
    finally:
        subprocess.run(
            ["git", "worktree", "remove", "--force", str(ref)], cwd=ROOT, check=False, capture_output=True
        )
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


def _f(x):
    return "-" if x is None else f"{x:.3f}"


def _ratio(new, ref):
    return "-" if not new or not ref else f"{new / ref:.2f}"


if __name__ == "__main__":
    raise SystemExit(main())
