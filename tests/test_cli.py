"""The ``omplgrasp`` command line: exit codes, outputs, errors, progress.

Most tests call :func:`omplgrasp.cli.main` in the test process (the compiled
kernels load once); the few that must see the real process (exit code, the
whole stderr, the console entry's clean exit) run ``python -m omplgrasp``.
Every output goes to ``tmp_path``; shipped configs name outputs in the repo,
so each run here passes ``--json``/``--png`` or sets ``output.png=null``.
"""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from support import SMALL_GRIPPER, run_cli, write_yaml

import omplgrasp
from omplgrasp.cli import main
from omplgrasp.config import load_config

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs"
FIG3_OVER = CONFIGS / "paper_fig3_over.yaml"
NO_PNG = ["--set", "output.png=null"]
ONE_GRASP = ["--set", "planner.params={max_grasps: 1}"]

SHIPPED = sorted(p for p in CONFIGS.glob("*.yaml") if not any(word in p.stem for word in ("bench", "suite")))
POTENTIAL = [
    p
    for p in SHIPPED
    if (yaml.safe_load(p.read_text()) or {}).get("planner", {}).get("name") in (None, "potential_bfs")
]


# -- helpers --------------------------------------------------
def ring_config(tmp_path: Path, **planner) -> Path:
    """A 21x21 target enclosed by a closed square ring obstacle: no grasp is reachable."""
    return write_yaml(
        tmp_path / "ring.yaml",
        {
            "scene": {
                "polygons": {
                    "shape": [160, 160],
                    "target": [[70, 70], [90, 70], [90, 90], [70, 90]],
                    "obstacles": [
                        "POLYGON ((50 50, 110 50, 110 110, 50 110, 50 50), "
                        "(55 55, 105 55, 105 105, 55 105, 55 55))"
                    ],
                }
            },
            "gripper": SMALL_GRIPPER,
            "start": [25, 25, 0.0, 40],
            "planner": {"name": "potential_bfs", "time_limit": 1.0, **planner},
        },
    )


def collision_config(tmp_path: Path) -> Path:
    """The start lies on an obstacle."""
    return write_yaml(
        tmp_path / "collide.yaml",
        {
            "scene": {
                "polygons": {
                    "shape": [160, 160],
                    "target": [[70, 70], [90, 70], [90, 90], [70, 90]],
                    "obstacles": [[[20, 20], [50, 20], [50, 50], [20, 50]]],
                }
            },
            "gripper": SMALL_GRIPPER,
            "start": [35, 35, 0.0, 40],
            "planner": {"time_limit": 1.0},
        },
    )


def unknown_key_config(tmp_path: Path) -> Path:
    raw = yaml.safe_load(FIG3_OVER.read_text())
    raw["scene"]["image"] = str((CONFIGS / raw["scene"]["image"]).resolve())
    raw.pop("output", None)
    raw["planer"] = raw.pop("planner")
    return write_yaml(tmp_path / "typo.yaml", raw)


def read_png(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert img is not None, f"{path} does not decode as an image"
    return img


def distinct_colours(img: np.ndarray) -> int:
    flat = img.reshape(-1, img.shape[-1]).astype(np.int64)
    return len(np.unique((flat[:, 0] << 16) | (flat[:, 1] << 8) | flat[:, 2]))


def one_error_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("omplgrasp: error: ")
    return lines[0][len("omplgrasp: error: ") :]


run_process = run_cli


# -- plan: the paper's Fig. 3 "over the peg" --------------------------------------------------
@pytest.fixture(scope="module")
def fig3_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig3")
    json_path, png_path = out / "result.json", out / "result.png"
    code = main(["plan", str(FIG3_OVER), "--json", str(json_path), "--png", str(png_path), "--quiet"])
    return code, json_path, png_path


def test_plan_finds_a_stable_grasp(fig3_run):
    code, json_path, _ = fig3_run
    assert code == 0
    doc = json.loads(json_path.read_text())
    assert doc["schema"] == "omplgrasp.result/1"
    assert doc["status"] == "exact_solution"
    assert doc["grasps"], "no grasp in the result"
    best = doc["grasps"][0]
    assert best["stable"] is True
    assert all(g["stable"] is True for g in doc["grasps"])
    assert len(best["q"]) == 4
    assert best["q"] == pytest.approx(doc["path"][-1])
    cfg = load_config(FIG3_OVER)
    assert doc["start"] == pytest.approx(list(cfg.start))
    assert doc["path"][0] == pytest.approx(doc["start"])
    assert doc["config"] == str(FIG3_OVER.resolve())
    assert doc["scene"]["shape"] == [320, 320]
    assert "reason" not in doc


def test_plan_writes_a_picture(fig3_run):
    _, _, png_path = fig3_run
    img = read_png(png_path)
    h, w = img.shape[:2]
    assert h >= 320 and w >= 320  # the grid is upscaled, never shrunk
    assert distinct_colours(img) >= 50


def test_plan_leaves_no_temporary_files(fig3_run):
    _, json_path, _ = fig3_run
    assert sorted(p.name for p in json_path.parent.iterdir()) == ["result.json", "result.png"]


# -- plan: no grasp --------------------------------------------------
def test_plan_exit_1_when_no_grasp_is_reachable(tmp_path, capsys):
    cfg = ring_config(tmp_path)
    json_path = tmp_path / "out" / "ring.json"
    code = main(["plan", str(cfg), "--json", str(json_path), "--quiet"])
    assert code == 1
    assert capsys.readouterr().err == ""
    doc = json.loads(json_path.read_text())
    assert doc["schema"] == "omplgrasp.result/1"
    assert doc["status"] != "exact_solution"
    assert doc["status"] in ("timeout", "exhausted", "infeasible")
    assert isinstance(doc.get("reason"), str) and doc["reason"]
    assert doc["grasps"] == []
    assert doc["stats"]["first_grasp_s"] is None


# -- bad input: exit 2 --------------------------------------------------
def test_missing_config_exit_2(tmp_path, capsys):
    missing = tmp_path / "nope.yaml"
    assert main(["plan", str(missing), "--json", str(tmp_path / "r.json"), "--quiet"]) == 2
    msg = one_error_line(capsys.readouterr().err)
    assert msg.startswith("config: ") and "nope.yaml" in msg
    assert not (tmp_path / "r.json").exists()


def test_unknown_key_exit_2(tmp_path, capsys):
    cfg = unknown_key_config(tmp_path)
    assert main(["plan", str(cfg), "--json", str(tmp_path / "r.json"), "--quiet"]) == 2
    msg = one_error_line(capsys.readouterr().err)
    assert "planer: unknown key; did you mean 'planner'?" in msg
    assert not (tmp_path / "r.json").exists()


def test_bad_set_exit_2(tmp_path, capsys):
    code = main(
        ["plan", str(FIG3_OVER), "--set", "gripper.max_opening=-3", "--json", str(tmp_path / "r.json")]
    )
    assert code == 2
    msg = one_error_line(capsys.readouterr().err)
    assert "gripper.max_opening: -3" in msg


def test_start_in_collision_exit_2(tmp_path, capsys):
    cfg = collision_config(tmp_path)
    assert main(["plan", str(cfg), "--json", str(tmp_path / "r.json"), "--quiet"]) == 2
    msg = one_error_line(capsys.readouterr().err)
    assert msg.startswith("start: [35, 35, 0, 40]")
    assert "obstacle" in msg
    assert not (tmp_path / "r.json").exists()


@pytest.mark.parametrize("case", ["missing", "unknown-key", "start-in-collision"])
def test_bad_input_in_a_real_process(tmp_path, case):
    cfg = {
        "missing": lambda: tmp_path / "nope.yaml",
        "unknown-key": lambda: unknown_key_config(tmp_path),
        "start-in-collision": lambda: collision_config(tmp_path),
    }[case]()
    proc = run_process("plan", str(cfg), "--json", str(tmp_path / "r.json"), cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    msg = one_error_line(proc.stderr)
    assert {"missing": "config: ", "unknown-key": "planer: ", "start-in-collision": "start: "}[case] in msg
    assert "nanobind: leaked" not in proc.stderr
    assert proc.stdout == ""
    assert not (tmp_path / "r.json").exists()


# -- output safety --------------------------------------------------
@pytest.mark.parametrize("case", ["unknown-key", "start-in-collision", "bad-set"])
def test_failed_run_keeps_existing_outputs(tmp_path, capsys, case):
    out = tmp_path / "out"
    out.mkdir()
    json_path, png_path = out / "result.json", out / "result.png"
    json_path.write_text('{"keep": "me"}\n')
    png_path.write_bytes(b"not really a png")
    if case == "unknown-key":
        args = [str(unknown_key_config(tmp_path))]
    elif case == "start-in-collision":
        args = [str(collision_config(tmp_path))]
    else:
        args = [str(ring_config(tmp_path)), "--set", "start=[25, 25, 0]"]
    code = main(["plan", *args, "--json", str(json_path), "--png", str(png_path), "--quiet"])
    assert code == 2
    one_error_line(capsys.readouterr().err)
    assert json_path.read_text() == '{"keep": "me"}\n'
    assert png_path.read_bytes() == b"not really a png"
    assert sorted(p.name for p in out.iterdir()) == ["result.json", "result.png"]


def test_exit_1_replaces_an_existing_json(tmp_path):
    json_path = tmp_path / "result.json"
    json_path.write_text('{"old": true}\n')
    assert (
        main(["plan", str(ring_config(tmp_path, time_limit=0.3)), "--json", str(json_path), "--quiet"]) == 1
    )
    doc = json.loads(json_path.read_text())
    assert doc["schema"] == "omplgrasp.result/1" and "old" not in doc


# -- fields and render --------------------------------------------------
def test_fields_writes_a_picture(tmp_path, capsys):
    png = tmp_path / "fields.png"
    assert main(["fields", str(CONFIGS / "paper_fig2.yaml"), "--png", str(png), "--quiet"]) == 0
    assert capsys.readouterr().err == ""
    img = read_png(png)
    assert img.shape[0] >= 240 and img.shape[1] >= 2 * 240  # two panels side by side
    assert distinct_colours(img) >= 50


def test_fields_bad_config_exit_2(tmp_path, capsys):
    png = tmp_path / "fields.png"
    assert main(["fields", str(unknown_key_config(tmp_path)), "--png", str(png)]) == 2
    assert "planer" in one_error_line(capsys.readouterr().err)
    assert not png.exists()


def test_render_rerenders_a_result(fig3_run, tmp_path, capsys):
    _, json_path, png_path = fig3_run
    again = tmp_path / "again.png"
    assert main(["render", str(json_path), "--png", str(again), "--quiet"]) == 0
    assert capsys.readouterr().err == ""
    img, original = read_png(again), read_png(png_path)
    assert img.shape == original.shape
    assert distinct_colours(img) >= 50
    assert np.array_equal(img, original)  # same scene, same result: the same picture


def test_render_with_explicit_config(fig3_run, tmp_path):
    _, json_path, _ = fig3_run
    doc = json.loads(json_path.read_text())
    del doc["config"]
    nameless = tmp_path / "nameless.json"
    nameless.write_text(json.dumps(doc))
    png = tmp_path / "r.png"
    assert main(["render", str(nameless), "--png", str(png), "--config", str(FIG3_OVER), "--quiet"]) == 0
    assert distinct_colours(read_png(png)) >= 50


def test_render_result_without_config_exit_2(fig3_run, tmp_path, capsys):
    _, json_path, _ = fig3_run
    doc = json.loads(json_path.read_text())
    del doc["config"]
    nameless = tmp_path / "nameless.json"
    nameless.write_text(json.dumps(doc))
    assert main(["render", str(nameless), "--png", str(tmp_path / "r.png")]) == 2
    assert "--config" in one_error_line(capsys.readouterr().err)
    assert not (tmp_path / "r.png").exists()


@pytest.mark.parametrize(
    "text",
    ['{"schema": "something.else/1", "grasps": []}', "[1, 2, 3]", "this is not JSON", None],
    ids=["other-schema", "list", "not-json", "missing"],
)
def test_render_refuses_a_non_result(tmp_path, capsys, text):
    path = tmp_path / "thing.json"
    if text is not None:
        path.write_text(text)
    png = tmp_path / "r.png"
    assert main(["render", str(path), "--png", str(png)]) == 2
    msg = one_error_line(capsys.readouterr().err)
    assert msg.startswith("render: ") and "thing.json" in msg
    assert not png.exists()


# -- shipped configs --------------------------------------------------
def test_there_are_shipped_configs():
    assert len(SHIPPED) >= 5
    assert FIG3_OVER in POTENTIAL


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_config_loads(path):
    from omplgrasp.problem import build_problem

    cfg = load_config(path)
    assert cfg.start is not None
    assert cfg.scene.image is None or Path(cfg.scene.image).is_file()
    problem = build_problem(cfg)  # the start is a free configuration on the grid
    assert problem.start == pytest.approx(cfg.start)
    assert problem.scene.target.any()


@pytest.mark.parametrize("path", POTENTIAL, ids=lambda p: p.stem)
def test_shipped_potential_config_finds_a_stable_grasp(path, tmp_path, capsys):
    json_path = tmp_path / "result.json"
    # the config's own time limit; the first grasp is enough here
    argv = [
        "plan",
        str(path),
        "--set",
        "planner.params.max_grasps=1",
        *NO_PNG,
        "--json",
        str(json_path),
        "--quiet",
    ]
    assert main(argv) == 0
    assert capsys.readouterr().err == ""
    doc = json.loads(json_path.read_text())
    assert doc["status"] == "exact_solution"
    assert doc["grasps"] and doc["grasps"][0]["stable"] is True
    assert doc["grasps"][0]["q"] == pytest.approx(doc["path"][-1])
    assert doc["path"][0] == pytest.approx(doc["start"])
    assert list(tmp_path.iterdir()) == [json_path]


# -- progress and summary --------------------------------------------------
class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _quick_plan(tmp_path: Path, *extra: str) -> int:
    return main(["plan", str(FIG3_OVER), *ONE_GRASP, *NO_PNG, "--json", str(tmp_path / "r.json"), *extra])


def test_quiet_plan_prints_nothing(tmp_path, capsys):
    assert _quick_plan(tmp_path, "--quiet") == 0
    captured = capsys.readouterr()
    assert captured.err == ""
    assert captured.out == ""


def test_stderr_not_a_terminal_means_quiet(tmp_path, capsys):
    assert _quick_plan(tmp_path) == 0
    assert capsys.readouterr().err == ""


def test_terminal_gets_progress_and_summary(tmp_path, monkeypatch):
    term = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", term)
    assert _quick_plan(tmp_path) == 0
    lines = term.getvalue().splitlines()
    assert lines, "no progress on a terminal"
    assert all(line.startswith("omplgrasp: ") for line in lines)
    assert "exact_solution" in lines[-1]  # the summary comes last
    assert any(str(tmp_path / "r.json") in line for line in lines)


def test_terminal_with_quiet_prints_nothing(tmp_path, monkeypatch):
    term = FakeTerminal()
    monkeypatch.setattr(sys, "stderr", term)
    assert _quick_plan(tmp_path, "--quiet") == 0
    assert term.getvalue() == ""


def test_second_in_process_plan_is_quiet_too(tmp_path, capfd):
    assert _quick_plan(tmp_path, "--quiet") == 0
    capfd.readouterr()
    assert _quick_plan(tmp_path, "--quiet") == 0
    assert capfd.readouterr().err == ""


# -- the real process --------------------------------------------------
def test_json_to_stdout_in_a_real_process(tmp_path):
    proc = run_process("plan", str(FIG3_OVER), *ONE_GRASP, *NO_PNG, "--json", "-", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["schema"] == "omplgrasp.result/1"
    assert doc["status"] == "exact_solution"
    assert "nanobind: leaked" not in proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr == ""  # stderr is a pipe: quiet
    assert list(tmp_path.iterdir()) == []


def test_version():
    proc = run_process("--version", cwd=REPO)
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"omplgrasp {omplgrasp.__version__}"


def test_help_shows_examples():
    proc = run_process("--help", cwd=REPO)
    assert proc.returncode == 0
    assert "examples" in proc.stdout
    assert "omplgrasp plan " in proc.stdout
    for command in ("plan", "fields", "render", "benchmark"):
        assert command in proc.stdout


def test_no_command_exit_2(capsys):
    assert main([]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "give a command" in err[0] and "--help" in err[0]


@pytest.mark.parametrize(
    "argv",
    [
        ["plan"],
        ["plan", "x.yaml", "--bogus"],
        ["bogus"],
        ["render", "r.json"],
        ["benchmark", "x", "--runs", "a"],
    ],
)
def test_argument_errors_are_one_line(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("omplgrasp: error: ") and "--help" in err[0], err


def test_verbose_shows_progress_in_a_pipe_and_twice_the_debug_lines(tmp_path, capsys):
    assert _quick_plan(tmp_path, "-v") == 0
    lines = capsys.readouterr().err.splitlines()
    assert any("planning with" in line for line in lines) and "exact_solution" in lines[-1]
    assert not any("problem built in" in line for line in lines)  # a debug line
    assert _quick_plan(tmp_path, "-vv") == 0
    lines = capsys.readouterr().err.splitlines()
    assert any("problem built in" in line for line in lines) and any("stats: " in line for line in lines)
    assert _quick_plan(tmp_path, "-q") == 0
    assert capsys.readouterr().err == ""


def test_library_progress_goes_to_the_omplgrasp_logger(caplog):
    import logging

    from support import BOX_CONFIG

    with caplog.at_level(logging.INFO, logger="omplgrasp"):
        assert omplgrasp.plan(BOX_CONFIG).solved
    assert any(r.name.startswith("omplgrasp") and "planning with" in r.getMessage() for r in caplog.records)


def test_command_line_outputs_replace_the_config_output_section(tmp_path, capsys):
    raw = yaml.safe_load(FIG3_OVER.read_text())
    raw["scene"]["image"] = str((CONFIGS / raw["scene"]["image"]).resolve())
    raw["output"] = {"json": "own.json", "png": "own.png"}
    path = write_yaml(tmp_path / "c.yaml", raw)
    assert main(["plan", str(path), *ONE_GRASP, "--json", str(tmp_path / "r.json")]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.yaml", "r.json"]
    assert main(["plan", str(path), *ONE_GRASP]) == 0  # without options, the config's own outputs
    assert {"own.json", "own.png"} <= {p.name for p in tmp_path.iterdir()}


@pytest.mark.parametrize("typo, option", [("--jsn", "--json"), ("--pgn", "--png"), ("--quite", "--quiet")])
def test_mistyped_option_gets_a_suggestion(capsys, typo, option):
    assert main(["plan", "x.yaml", typo, "f"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and f"(did you mean {option}?)" in err[0], err


def test_each_command_help_shows_only_its_examples():
    proc = run_process("render", "--help", cwd=REPO)
    assert proc.returncode == 0
    assert "omplgrasp render out/result.json" in proc.stdout and "omplgrasp plan " not in proc.stdout
