"""Render the paper's figures from the shipped configs into out/.

    python examples/paper_figures.py [--out out]

For each config: the result JSON and picture (path, grasps, contacts), and
for the first config of each scene a picture of the two fields.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ompl import util as ou

from omplgrasp import load_config, plan
from omplgrasp.io import atomic_write_bytes
from omplgrasp.model import Fields
from omplgrasp.problem import build_gripper, build_scene
from omplgrasp.render import render_fields, render_result, save_png

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = [
    "paper_fig2",
    "paper_fig3_over",
    "paper_fig3_far",
    "paper_fig3_other",
    "paper_fig4_coarse",
    "paper_fig4_fine",
    "rrtstar",
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "out"))
    args = ap.parse_args()
    out = Path(args.out)
    ou.setLogLevel(ou.LOG_ERROR)
    drawn_fields = set()
    for name in CONFIGS:
        cfg = load_config(ROOT / "configs" / f"{name}.yaml")
        result = plan(cfg)
        scene, gripper = build_scene(cfg), build_gripper(cfg)
        doc = result.to_dict()
        atomic_write_bytes(out / f"{name}.json", (json.dumps(doc, indent=2) + "\n").encode())
        tree = result.tree[:, :2] if result.tree is not None else None
        save_png(out / f"{name}.png", render_result(scene, gripper, doc, tree=tree))
        image = cfg.scene.image
        if image not in drawn_fields:
            drawn_fields.add(image)
            f = Fields.compute(scene, cfg.fields.connectivity)
            save_png(out / f"{name}_fields.png", render_fields(scene, f.border, f.focus))
        best = f"{result.grasps[0].focus_distance:g}" if result.grasps else "-"
        first = result.stats.get("first_grasp_s")
        first_s = f"{first:.3f} s" if first is not None else "-"
        print(
            f"{name:18} {result.status:15} grasps {len(result.grasps):2}  best focus distance {best:>4}  "
            f"first grasp {first_s}"
        )


if __name__ == "__main__":
    main()
