"""The ``omplgrasp`` command line.

Exit codes: 0 a stable grasp was found, 1 none was found (the JSON is still
written, its ``status`` says why), 2 bad input (one line on stderr, no
traceback).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import sys
import time
from pathlib import Path

from . import __version__
from .errors import OmplgraspError

EXAMPLES = """examples:
  omplgrasp plan configs/paper_fig3_far.yaml --json out/result.json --png out/result.png
  omplgrasp plan configs/paper_fig3_far.yaml --set planner.name=rrtstar --json -
  omplgrasp fields configs/paper_fig2.yaml --png out/fields.png
  omplgrasp render out/result.json --png out/again.png
  omplgrasp benchmark configs/bench_suite.yaml --runs 5 --out out/bench
"""


class _Reporter:
    """Progress and summary lines on stderr, only for a terminal and without --quiet."""

    def __init__(self, quiet: bool):
        self.on = not quiet and sys.stderr.isatty()

    def __call__(self, msg: str) -> None:
        if self.on:
            print(f"omplgrasp: {msg}", file=sys.stderr, flush=True)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="omplgrasp",
        description="Plan a collision-free motion of a parallel gripper to a stable grasp of a planar "
        "object (artificial grid fields, on OMPL).",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"omplgrasp {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    def common(sp):
        sp.add_argument("config", help="YAML config (see README: Config reference)")
        sp.add_argument(
            "--set",
            dest="overrides",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="override one config key (dotted path, YAML value); repeatable",
        )
        sp.add_argument("--quiet", action="store_true", help="no progress or summary on stderr")

    sp = sub.add_parser(
        "plan", help="plan a grasp", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    common(sp)
    sp.add_argument("--json", metavar="FILE", help="write the result JSON here ('-' for stdout)")
    sp.add_argument("--png", metavar="FILE", help="write a picture of the result here")
    sp.add_argument("--tree", action="store_true", help="draw the search tree in the picture")

    sp = sub.add_parser("fields", help="picture of the border and focus fields")
    common(sp)
    sp.add_argument("--png", metavar="FILE", required=True, help="the PNG to write")

    sp = sub.add_parser("render", help="picture of a result JSON")
    sp.add_argument("result", help="a result JSON written by 'omplgrasp plan'")
    sp.add_argument("--png", metavar="FILE", required=True, help="the PNG to write")
    sp.add_argument("--config", help="the config the result came from (default: the one it names)")
    sp.add_argument("--quiet", action="store_true")

    sp = sub.add_parser("benchmark", help="benchmark planners with ompl.tools.Benchmark")
    common(sp)
    sp.add_argument("--planners", help="comma-separated planner names (default: the suite's)")
    sp.add_argument("--runs", type=int, help="runs per planner and scene")
    sp.add_argument("--time-limit", type=float, help="seconds per run")
    sp.add_argument("--out", default="out/benchmark", help="folder for the log, database and plots")
    sp.add_argument("--jobs", type=int, default=1, help="parallel processes (local executor)")
    sp.add_argument(
        "--executor",
        choices=["local", "dask"],
        default="local",
        help="run units in local processes or on a Dask distributed cluster",
    )
    sp.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address (default: a local cluster)")
    return p


def _load(args):
    from .config import load_config

    return load_config(args.config, overrides=args.overrides)


def _seed_ompl(seed: int) -> None:
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_ERROR)
    if _seeded.cache_info().currsize == 0:
        _seeded(seed)


@functools.cache
def _seeded(seed: int) -> int:
    """Seed OMPL's generators once per process: OMPL takes a seed only before
    its first sampler exists (later ones are refused with an error line)."""
    from ompl import util as ou

    ou.RNG.setSeed(max(1, int(seed)))
    return seed


def cmd_plan(args) -> int:
    from .io import atomic_write_bytes
    from .plan import plan

    say = _Reporter(args.quiet)
    cfg = _load(args)
    _seed_ompl(cfg.planner.seed)
    json_path = args.json or cfg.output.json
    png_path = args.png or cfg.output.png
    t0 = time.perf_counter()
    say(f"{cfg.path}: planner {cfg.planner.name}, time limit {cfg.planner.time_limit:g} s")
    result = plan(cfg, progress=say)
    doc = result.to_dict()
    doc["config"] = str(Path(cfg.path).resolve()) if cfg.path else None
    text = json.dumps(doc, indent=2) + "\n"
    if json_path == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
    elif json_path:
        atomic_write_bytes(json_path, text.encode())
        say(f"wrote {json_path}")
    if png_path:
        _render_result(cfg, doc, png_path, tree=args.tree or cfg.output.tree, result=result)
        say(f"wrote {png_path}")
    best = result.grasps[0].focus_distance if result.grasps else None
    say(
        f"{result.planner}: {result.status}, {len(result.grasps)} stable grasp(s)"
        + (f", best focus distance {best:g} cells" if best is not None else "")
        + f", {time.perf_counter() - t0:.2f} s"
        + (f" ({result.reason})" if result.reason else "")
    )
    return 0 if result.solved else 1


def _render_result(cfg, doc, png_path, *, tree=False, result=None):
    from .problem import build_gripper, build_scene
    from .render import render_result, save_png

    scene = build_scene(cfg)
    gripper = build_gripper(cfg)
    tree_xy = None
    if tree and result is not None and getattr(result, "tree", None) is not None:
        tree_xy = result.tree[:, :2]
    save_png(png_path, render_result(scene, gripper, doc, tree=tree_xy))


def cmd_fields(args) -> int:
    from .problem import Fields, build_scene
    from .render import render_fields, save_png

    say = _Reporter(args.quiet)
    cfg = _load(args)
    scene = build_scene(cfg)
    f = Fields.compute(scene, cfg.fields.connectivity)
    save_png(args.png, render_fields(scene, f.border, f.focus))
    say(f"fields in {f.time_s * 1e3:.1f} ms; wrote {args.png}")
    return 0


def cmd_render(args) -> int:
    from .config import load_config
    from .errors import ConfigError

    say = _Reporter(args.quiet)
    try:
        doc = json.loads(Path(args.result).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"render: {args.result!r} does not exist") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(
            f"render: {args.result!r} is not a result JSON ({exc.__class__.__name__})"
        ) from None
    if not isinstance(doc, dict) or doc.get("schema") != "omplgrasp.result/1":
        raise ConfigError(f"render: {args.result!r} is not an omplgrasp.result/1 document")
    config = args.config or doc.get("config")
    if not config:
        raise ConfigError("render: the result names no config; pass --config CONFIG")
    cfg = load_config(config)
    _render_result(cfg, doc, args.png)
    say(f"wrote {args.png}")
    return 0


def cmd_benchmark(args) -> int:
    from .benchmark import run_benchmark_cli

    return run_benchmark_cli(args, _Reporter(args.quiet))


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.command is None:
        _parser().print_help(sys.stderr)
        return 2
    handlers = {"plan": cmd_plan, "fields": cmd_fields, "render": cmd_render, "benchmark": cmd_benchmark}
    try:
        code = handlers[args.command](args)
    except OmplgraspError as exc:
        print(f"omplgrasp: error: {exc}", file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        print("omplgrasp: interrupted", file=sys.stderr)
        code = 130
    return code


def entry() -> None:
    """Console-script entry: run, then leave without the wheel's exit-time
    "nanobind: leaked ..." lines (OMPL objects still alive at interpreter exit)."""
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    entry()
