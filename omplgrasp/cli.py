"""The ``omplgrasp`` command line.

Exit codes: 0 a stable grasp was found, 1 none was found (the JSON is still
written, its ``status`` says why), 2 bad input or an output that cannot be
written (one line on stderr, no traceback), 130 / 143 interrupted by SIGINT /
SIGTERM (one line; no output replaced).  The outputs are checked before the
run and written as one transaction (:mod:`omplgrasp.io`).
"""

from __future__ import annotations

import argparse
import difflib
import functools
import json
import logging
import os
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path

from ompl import util as ou

from . import __version__
from .config import load_config, read_file, shown_value
from .errors import ConfigError, OmplgraspError
from .fieldmaps import render_navigation
from .io import (
    Interrupted,
    OutputError,
    catch_signals,
    check_outputs,
    encode_png,
    finish_signals,
    raise_if_signalled,
    reset_signals,
    write_outputs,
)
from .model import Fields
from .pick import plan_all
from .plan import plan
from .planners.potential_bfs import navigation_of
from .problem import build_gripper, build_problem, build_scene
from .resultdoc import check_result_doc
from .warmup import guided_config, warmup

#: Each command's examples, for its ``--help``; all of them for ``omplgrasp --help``.
EXAMPLES = {
    "plan": [
        "omplgrasp plan configs/paper_fig3_far.yaml --json out/result.json --png out/result.png",
        "omplgrasp plan configs/paper_fig3_far.yaml --set planner.name=rrtstar --json -",
        "omplgrasp plan configs/paper_fig3_far.yaml --all --json out/picks.json --png out/picks.png",
    ],
    "fields": ["omplgrasp fields configs/paper_fig2.yaml --png out/fields.png"],
    "render": ["omplgrasp render out/result.json --png out/again.png"],
    "benchmark": ["omplgrasp benchmark configs/bench_suite.yaml --runs 5 --out out/bench"],
}


def _examples(*commands: str) -> str:
    lines = [line for c in commands or EXAMPLES for line in EXAMPLES[c]]
    return "examples:\n" + "".join(f"  {line}\n" for line in lines)


log = logging.getLogger("omplgrasp")


class _StderrHandler(logging.Handler):
    """The ``omplgrasp`` logger's lines on the stderr of the moment (a test may swap it)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            # one write: a line never reaches a terminal in two pieces
            sys.stderr.write(f"omplgrasp: {self.format(record)}\n")
            sys.stderr.flush()
        except Exception:
            self.handleError(record)


_HANDLER = _StderrHandler()


def _reporter(args) -> Callable[[str], None]:
    """Set the ``omplgrasp`` logger's level for this run and return its ``info``.

    Progress and the summary are ``INFO`` lines: shown on a terminal, or
    anywhere with ``-v``; ``-vv`` adds ``DEBUG`` lines and OMPL's own log;
    ``-q`` leaves only warnings.
    """
    verbose = getattr(args, "verbose", 0) or 0
    if args.quiet:
        level = logging.WARNING
    elif verbose >= 2:
        level = logging.DEBUG
    elif verbose == 1 or sys.stderr.isatty():
        level = logging.INFO
    else:
        level = logging.WARNING
    if _HANDLER not in log.handlers:
        log.addHandler(_HANDLER)
    log.propagate = False
    log.setLevel(level)
    return log.info


class _Parser(argparse.ArgumentParser):
    """argparse with the project's one-line errors (exit code 2): the usage
    block stays with ``--help``."""

    def error(self, message: str):
        hint = ""
        if message.startswith("unrecognized arguments: "):
            known = [o for parser in self._parsers() for a in parser._actions for o in a.option_strings]
            for word in message.split(": ", 1)[1].split():
                near = difflib.get_close_matches(word.split("=")[0], known, n=1, cutoff=0.6)
                if word.startswith("-") and near:
                    hint = f" (did you mean {near[0]}?)"
                    break
        self.exit(2, f"omplgrasp: error: {message}{hint}; see '{self.prog} --help'\n")

    def _parsers(self) -> list[argparse.ArgumentParser]:
        """This parser and its subcommands' parsers."""
        subs = [a for a in self._actions if isinstance(a, argparse._SubParsersAction)]
        return [self, *(p for a in subs for p in a.choices.values())]


def _verbosity(sp) -> None:
    sp.add_argument("-q", "--quiet", action="store_true", help="no progress or summary on stderr")
    sp.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=0,
        help="progress even when stderr is not a terminal; twice: debug lines and OMPL's own log",
    )


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="omplgrasp",
        description="Plan a collision-free motion of a parallel gripper to a stable grasp of a planar "
        "object (artificial grid fields, on OMPL).",
        epilog=_examples(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"omplgrasp {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    def common(sp):
        sp.add_argument("config", help="YAML config (keys: docs/CONFIGURATION.md)")
        sp.add_argument(
            "--set",
            dest="overrides",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="override one config key (dotted path, YAML value); repeatable",
        )
        _verbosity(sp)

    sp = sub.add_parser(
        "plan",
        help="plan a grasp",
        description="Plan a grasp.  Outputs named here (--json, --png, --moveit, --bag) replace the "
        "config's output section as a whole.",
        epilog=_examples("plan"),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    common(sp)
    sp.add_argument("--json", metavar="FILE", help="write the result JSON here ('-' for stdout)")
    sp.add_argument("--png", metavar="FILE", help="write a picture of the result here")
    sp.add_argument("--tree", action="store_true", help="draw the search tree in the picture")
    sp.add_argument(
        "--all",
        action="store_true",
        help="grasp every object of the scene in turn; --json writes an omplgrasp.pick/1 document "
        "and --png the pick order",
    )
    sp.add_argument(
        "--moveit", metavar="FILE", help="write the grasps as moveit_msgs/Grasp records (YAML) here"
    )
    sp.add_argument(
        "--bag",
        metavar="DIR",
        help="write the grasps as moveit_msgs/msg/Grasp messages in a new ROS 2 bag here "
        "(pip install omplgrasp[ros])",
    )
    sp.add_argument(
        "--target-id",
        metavar="ID",
        default="target",
        help="the target's collision object id in the MoveIt records' allowed_touch_objects "
        "(default: target)",
    )

    sp = sub.add_parser(
        "fields",
        help="picture of the border and focus fields",
        epilog=_examples("fields"),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    common(sp)
    sp.add_argument("--png", metavar="FILE", required=True, help="the PNG to write")
    sp.add_argument(
        "--navigation",
        action="store_true",
        help="draw slices of the navigation function (potential: navigation) instead: its values, "
        "the start's component and the goal cells",
    )

    sp = sub.add_parser(
        "render",
        help="picture of a result JSON",
        epilog=_examples("render"),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sp.add_argument("result", help="a result JSON written by 'omplgrasp plan'")
    sp.add_argument("--png", metavar="FILE", required=True, help="the PNG to write")
    sp.add_argument("--config", help="the config the result came from (default: the one it names)")
    _verbosity(sp)

    sp = sub.add_parser(
        "benchmark",
        help="benchmark planners with ompl.tools.Benchmark",
        epilog=_examples("benchmark"),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    common(sp)
    sp.add_argument("--planners", help="comma-separated planner names (default: the suite's)")
    sp.add_argument("--runs", type=int, help="runs per planner and scene")
    sp.add_argument("--time-limit", type=float, help="seconds per run")
    sp.add_argument("--out", default="out/benchmark", help="folder for logs, database, plots, report")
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
    return load_config(args.config, overrides=args.overrides)


def _seed_ompl(seed: int) -> None:
    ou.setLogLevel(ou.LOG_ERROR)
    if _seeded.cache_info().currsize == 0:
        _seeded(seed)


@functools.cache
def _seeded(seed: int) -> int:
    """Seed OMPL's generators once per process: OMPL takes a seed only before
    its first sampler exists (later ones are refused with an error line)."""
    ou.RNG.setSeed(max(1, int(seed)))
    return seed


def _png_option(args) -> str | None:
    """``--png``, refused when it is ``-``: pictures do not go to standard output."""
    if args.png == "-":
        raise OutputError("--png: '-' (standard output) is only for --json; give the picture a file name")
    return args.png


def _outputs(args, cfg) -> dict:
    """The run's outputs, by the name a message gives them.

    Outputs named on the command line replace the config's ``output`` section
    as a whole: ``--json`` alone writes no ``output.png`` of the config.
    """
    named = any(getattr(args, k, None) for k in ("json", "png", "moveit", "bag"))
    if named:
        out = {"--json": args.json, "--png": _png_option(args)}
    else:
        out = {"output.json": cfg.output.json, "output.png": cfg.output.png}
    if getattr(args, "moveit", None):
        out["--moveit"] = args.moveit
    return out


def _inputs(cfg) -> dict:
    """The files a run reads, by what they are (an output must be none of them)."""
    return {
        "the config file": cfg.path,
        "the scene.image file": cfg.scene.image,
        "the scene.target_mask file": cfg.scene.target_mask,
        "the scene.obstacle_mask file": cfg.scene.obstacle_mask,
    }


def _write(outputs: dict, inputs: dict, files: dict, say) -> None:
    """Check the outputs again (the disk may have changed since the run began) and write
    them as one transaction, the run's last act (:func:`omplgrasp.io.write_outputs`)."""
    check_outputs(outputs, inputs)
    labels = {path: label for label, path in outputs.items() if path}
    raise_if_signalled()
    write_outputs(files, labels=labels, final=True)
    for path in files:
        if path != "-":
            say(f"wrote {path}")


def cmd_plan(args) -> int:
    if args.all:
        return cmd_plan_all(args)
    if not args.target_id.strip():
        raise ConfigError("--target-id: '' must be the target's collision object id, a non-empty name")
    say = _reporter(args)
    cfg = _load(args)
    outputs, inputs = _outputs(args, cfg), _inputs(cfg)
    check_outputs(outputs, inputs)  # a bad output path costs nothing
    if args.bag:
        from .export import check_bag

        # rosbags installed, a new folder, no other output
        check_bag(args.bag, outputs, inputs, label="--bag")
    json_path, png_path = list(outputs.values())[:2]
    t0 = time.perf_counter()
    say(f"{cfg.path}: planner {cfg.planner.name}, time limit {cfg.planner.time_limit:g} s")
    result, doc = _run(plan, cfg, say)
    files = {}
    if json_path:
        files[json_path] = (json.dumps(doc, indent=2) + "\n").encode()
    if png_path:  # rendered before anything is written
        files[png_path] = _picture(cfg, doc, tree=args.tree or cfg.output.tree, result=result)
    if args.moveit:
        from .export import moveit_yaml

        files[args.moveit] = moveit_yaml(doc, target_id=args.target_id).encode()
    from .export import bag_output

    # the bag first, removed again if the files fail
    with bag_output(doc, args.bag, target_id=args.target_id, label="--bag"):
        _write(outputs, inputs, files, say)
    best = result.grasps[0].focus_distance if result.grasps else None
    quality = result.grasps[0].quality if result.grasps else None
    say(
        f"{result.planner}: {result.status}, {len(result.grasps)} stable grasp(s)"
        + (f", best focus distance {best:g} cells" if best is not None else "")
        + (f", epsilon {quality.epsilon:.3g}" if quality is not None else "")
        + (f", robust {quality.robust:.3g}" if quality is not None and quality.robust is not None else "")
        + f", {time.perf_counter() - t0:.2f} s"
        + (f" ({result.reason})" if result.reason else "")
    )
    return 0 if result.solved else 1


def _run(run: Callable, cfg, say) -> tuple:
    """``run(cfg, progress=say)`` (:func:`omplgrasp.plan` or :func:`omplgrasp.plan_all`)
    with OMPL seeded and the kernels loaded first, and its result document."""
    _seed_ompl(cfg.planner.seed)
    # the run would: a signal numba swallows while it loads the kernels is seen here
    warmup(guided_config(cfg))
    raise_if_signalled()
    result = run(cfg, progress=say)
    raise_if_signalled()
    doc = result.to_dict()
    doc["config"] = str(Path(cfg.path).resolve()) if cfg.path else None
    return result, doc


def cmd_plan_all(args) -> int:
    """``plan --all``: every object in turn (:func:`omplgrasp.pick.plan_all`); 0 when every
    object was picked, else 1.  It writes ``--json`` and ``--png`` only: the config's
    ``output`` section names the files of one plan."""
    from .render import render_picks

    for option in ("tree", "moveit", "bag"):
        if getattr(args, option, None):
            raise ConfigError(f"--{option}: is for one plan, not for --all; leave it out")
    say = _reporter(args)
    cfg = _load(args)
    outputs, inputs = {"--json": args.json, "--png": _png_option(args)}, _inputs(cfg)
    check_outputs(outputs, inputs)  # a bad output path costs nothing
    say(f"{cfg.path}: every object in turn; planner {cfg.planner.name}, {cfg.planner.time_limit:g} s a plan")
    result, doc = _run(plan_all, cfg, say)
    files = {}
    if args.json:
        files[args.json] = (json.dumps(doc, indent=2) + "\n").encode()
    if args.png:
        files[args.png] = encode_png(render_picks(build_scene(cfg), build_gripper(cfg), doc))
    _write(outputs, inputs, files, say)
    return 0 if result.complete else 1


def _picture(cfg, doc, *, tree=False, result=None) -> bytes:
    """The PNG file of a result over its scene (the plan's own, when ``result`` keeps its model)."""
    from .render import render_result

    model = getattr(result, "model", None)
    scene = model.scene if model is not None else build_scene(cfg)
    shape = (doc.get("scene") or {}).get("shape")
    if shape is not None and shape != list(scene.shape):
        raise ConfigError(
            f"render: the result's grid (scene.shape {shape!r}) is not the config's "
            f"{list(scene.shape)}; pass the config the result came from (--config)"
        )
    gripper = model.gripper if model is not None else build_gripper(cfg)
    tree_xy = None
    if tree and result is not None and getattr(result, "tree", None) is not None:
        tree_xy = result.tree[:, :2]
    return encode_png(render_result(scene, gripper, doc, tree=tree_xy))


def cmd_fields(args) -> int:
    from .render import render_fields

    say = _reporter(args)
    cfg = _load(args)
    outputs, inputs = {"--png": _png_option(args)}, _inputs(cfg)
    check_outputs(outputs, inputs)
    if getattr(args, "navigation", False):
        return _navigation_picture(args, cfg, outputs, inputs, say)
    scene = build_scene(cfg)
    f = Fields.compute(scene, cfg.fields.connectivity)
    png = encode_png(render_fields(scene, f.border, f.focus))
    _write(outputs, inputs, {args.png: png}, lambda _msg: None)
    say(f"fields in {f.time_s * 1e3:.1f} ms; wrote {args.png}")
    return 0


def _navigation_picture(args, cfg, outputs, inputs, say) -> int:
    """``fields --navigation``: slices of the navigation function of the config's problem."""
    t0 = time.perf_counter()
    problem = build_problem(cfg)
    params = cfg.planner.params if cfg.planner.name == "potential_bfs" else {}
    nav = navigation_of(problem, params)
    png = encode_png(render_navigation(problem.scene, nav, problem.start))
    _write(outputs, inputs, {args.png: png}, lambda _msg: None)
    best = nav.best_reachable(problem.start)
    reach = (
        "no goal joined to the start" if best is None else f"best reachable grasp at focus distance {best:g}"
    )
    say(f"navigation function in {time.perf_counter() - t0:.2f} s ({nav.covered}); {reach}; wrote {args.png}")
    return 0


#: A result JSON larger than this is refused before it is read.
MAX_RESULT_BYTES = 200_000_000


def cmd_render(args) -> int:
    say = _reporter(args)
    _png_option(args)
    name = args.result
    data = read_file(name, MAX_RESULT_BYTES, "render", too_big="not a result JSON")
    try:
        doc = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise ConfigError(f"render: {name!r} is not a result JSON ({exc.__class__.__name__})") from None
    if not isinstance(doc, dict) or doc.get("schema") != "omplgrasp.result/1":
        raise ConfigError(f"render: {name!r} is not an omplgrasp.result/1 document")
    config = args.config or doc.get("config")
    if not config:
        raise ConfigError("render: the result names no config; pass --config CONFIG")
    if not isinstance(config, str):
        raise ConfigError(
            f"render: the result's config {shown_value(config)} is not a path; pass --config CONFIG"
        )
    check_result_doc(name, doc)
    cfg = load_config(config)
    outputs, inputs = {"--png": args.png}, {"the result JSON": name, **_inputs(cfg)}
    check_outputs(outputs, inputs)
    _write(outputs, inputs, {args.png: _picture(cfg, doc)}, say)
    return 0


def cmd_benchmark(args) -> int:
    from .benchmark import run_benchmark_cli

    return run_benchmark_cli(args, _reporter(args))


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns its exit code (see the module's docstring).

    A signal caught by the handlers of :func:`entry` wins over whatever
    exception it became on its way up (or over none, if a library swallowed
    it): the code is then 130 (SIGINT) or 143 (SIGTERM).
    """
    reset_signals()
    try:
        args = _parser().parse_args(argv)
        if args.command is None:
            print(
                "omplgrasp: error: give a command: plan, fields, render or benchmark; see 'omplgrasp --help'",
                file=sys.stderr,
            )
            return 2
        handlers = {"plan": cmd_plan, "fields": cmd_fields, "render": cmd_render, "benchmark": cmd_benchmark}
        code = handlers[args.command](args)
        raise_if_signalled()
        finish_signals()
    except BaseException as exc:
        return _failed(exc)
    return code


def _failed(exc: BaseException) -> int:
    """The exit code and the one stderr line of a run that raised ``exc``; re-raises a bug."""
    signum = finish_signals()  # from here on, a signal changes nothing
    if signum is None and isinstance(exc, Interrupted):
        signum = exc.signum
    if signum is None and isinstance(exc, KeyboardInterrupt):
        signum = signal.SIGINT
    if signum is not None:
        print(f"omplgrasp: {'terminated' if signum == signal.SIGTERM else 'interrupted'}", file=sys.stderr)
        return 128 + signum
    if isinstance(exc, OmplgraspError):
        print(f"omplgrasp: error: {exc}", file=sys.stderr)
        return 2
    if isinstance(exc, SystemExit):  # argparse: --help, --version, or its one-line error
        return exc.code if isinstance(exc.code, int) else 2
    raise exc


def entry() -> None:
    """Console-script entry: run, then leave without the wheel's exit-time
    "nanobind: leaked ..." lines (OMPL objects still alive at interpreter exit).

    SIGINT and SIGTERM get their handlers first thing (:func:`omplgrasp.io.catch_signals`),
    so that either one, at any moment of the run, ends it with 130 or 143 and one line.
    """
    catch_signals()
    try:
        code = main()
    except Interrupted as exc:  # landed outside main's own handling
        code = _failed(exc)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # stdout on a full device or a closed pipe: already reported
            pass
    os._exit(code)


if __name__ == "__main__":
    entry()
