import json
import re
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from omplgrasp.benchmark import (
    EXTRA_COLUMNS,
    PROGRESS_PROPERTIES,
    clutter_scene,
    format_scene_table,
    format_summary,
    load_suite,
    parse_log,
    run_clock,
    run_suite,
    scene_table,
    summarize,
    units_of,
)
from omplgrasp.benchmark.unit import progress_samples
from omplgrasp.config import parse_config
from omplgrasp.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


SCENES = ("pegs", "far")
KINDS = ("end_to_end", "approach")


#: the paper's planner in the benchmark logs: the shipped paper configs pin its potential
PAPER = "PotentialBestFirst[converge=4,potential=paper]"


def small_suite(tmp_path):
    """Two scenes, two planners, two runs per unit.  Both planners end their runs
    on their own (the paper's in about 1.6 s here, RRT-Connect at its first
    path); the time limit stays far above that, so a loaded machine (parallel
    jobs, other tests) does not cut a run short and change its grasp (6 s did,
    at a load of 7 on 2 cores)."""
    suite_file = tmp_path / "suite.yaml"
    suite_file.write_text(
        f"""
benchmark:
  planners: [potential_bfs, rrtconnect]
  runs: 2
  time_limit: 30.0
  experiments: [end_to_end, approach]
  scenes:
    - {{name: pegs, config: {ROOT / "configs" / "paper_fig3_over.yaml"}}}
    - {{name: far, config: {ROOT / "configs" / "paper_fig3_far.yaml"}}}
"""
    )
    return load_suite(suite_file)


def runs_of(db):
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    rows = con.execute(
        "SELECT experiments.name AS experiment, plannerConfigs.name AS planner, runs.* FROM runs "
        "JOIN experiments ON runs.experimentid = experiments.id "
        "JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id ORDER BY experiments.name, runs.id"
    ).fetchall()
    con.close()
    return [dict(r) for r in rows]


@pytest.fixture(scope="module")
def suite_run(tmp_path_factory):
    """The small suite's output folder and summary, two jobs at once (the serial
    and the Dask runs of its units are compared with it below)."""
    tmp = tmp_path_factory.mktemp("suite")
    suite = small_suite(tmp)
    summary = run_suite(suite, tmp / "out", jobs=2)
    return tmp / "out", summary


def test_suite_database_has_every_run_and_the_extra_columns(suite_run):
    out, summary = suite_run
    db = out / "benchmark.db"
    runs = runs_of(db)
    # per scene, end_to_end: 2 planners x 2 runs; approach: rrtconnect only (2 runs)
    assert len(runs) == 2 * 6
    cols = set(runs[0])
    assert set(EXTRA_COLUMNS) <= cols
    e2e = [r for r in runs if r["experiment"].endswith(".end_to_end")]
    assert len(e2e) == 8
    for r in e2e:
        assert r["grasp_found"] == 1 and r["grasp_stable"] == 1
        assert r["focus_distance"] is not None and r["time_to_first_grasp"] > 0
        assert r["validity_checks"] > 0
    approach = [r for r in runs if r["experiment"].endswith(".approach")]
    assert all(r["solved"] == 1 for r in approach) and len(approach) == 4
    assert all(r[k] is None for r in approach for k in QUALITY_COLUMNS)  # no grasp: NULL
    assert {r["planner"] for r in e2e} == {
        f"geometric_{PAPER}",
        "geometric_TwoPhase[RRTConnect]",
    }


def test_one_experiment_per_scene_and_kind_holds_every_planner(suite_run):
    """Planner Arena compares the planners of one experiment: its queries join the
    runs to their planner configurations within one experiment id."""
    out, _ = suite_run
    con = sqlite3.connect(out / "benchmark.db")
    experiments = con.execute("SELECT id, name, runcount FROM experiments ORDER BY id").fetchall()
    assert len(experiments) == len(SCENES) * len(KINDS)
    assert sorted(name for _, name, _ in experiments) == sorted(f"{s}.{k}" for s in SCENES for k in KINDS)
    for exp_id, name, runcount in experiments:
        seen = dict(
            con.execute(
                "SELECT plannerConfigs.name, COUNT(*) FROM plannerConfigs INNER JOIN runs "
                "ON plannerConfigs.id = runs.plannerid WHERE runs.experimentid = ? "
                "GROUP BY plannerConfigs.name",
                (exp_id,),
            ).fetchall()
        )
        wanted = (
            {f"geometric_{PAPER}", "geometric_TwoPhase[RRTConnect]"}
            if name.endswith(".end_to_end")
            else {"geometric_RRTConnect"}
        )
        assert set(seen) == wanted and set(seen.values()) == {runcount} == {2}, (name, seen)
    con.close()


def test_time_and_time_to_first_grasp_share_one_clock(suite_run):
    """Both from the start of planning, the fields inside both: time >= time to the first grasp."""
    out, _ = suite_run
    runs = runs_of(out / "benchmark.db")
    for r in runs:
        assert r["time"] == pytest.approx(r["solve_time"] + r["fields_time"], abs=1e-9)
        if r["experiment"].endswith(".end_to_end"):
            assert r["fields_time"] > 0
            assert r["fields_time"] < r["time_to_first_grasp"] <= r["time"], r
        else:
            assert r["fields_time"] == 0 and r["time_to_first_grasp"] is None


def test_progress_rows_of_every_end_to_end_planner(suite_run):
    """Sampled as OMPL samples progress properties (every 0.05 s of the run), on the
    runs' clock: no grasp before the time to the first one, at least one from then on."""
    out, _ = suite_run
    con = sqlite3.connect(out / "benchmark.db")
    con.row_factory = sqlite3.Row
    assert set(PROGRESS_PROPERTIES) <= {row[1] for row in con.execute("PRAGMA table_info(progress)")}
    runs = {r["id"]: r for r in runs_of(out / "benchmark.db")}
    rows: dict[int, list] = {}
    for row in con.execute("SELECT * FROM progress ORDER BY runid, time"):
        rows.setdefault(row["runid"], []).append(dict(row))
    con.close()
    e2e = {i for i, r in runs.items() if r["experiment"].endswith(".end_to_end")}
    # a run shorter than one sampling period (RRT-Connect's often is) has no sample
    sampled = {i for i in e2e if runs[i]["time"] >= 0.05}
    rrtstar = {i for i, r in runs.items() if "RRTstar" in r["planner"]}
    assert sampled <= set(rows) <= e2e | rrtstar
    for run_id in e2e:
        run, samples = runs[run_id], rows.get(run_id, [])
        times = [s["time"] for s in samples]
        assert times == [pytest.approx(0.05 * k) for k in range(1, len(times) + 1)]
        assert len(times) == int(run["time"] / 0.05 + 1e-9)
        found = [s["grasps_found"] for s in samples]
        assert found == sorted(found)
        for s in samples:
            assert (s["grasps_found"] > 0) == (s["time"] >= run["time_to_first_grasp"]), (run, s)
            assert (s["best_focus_distance"] is None) == (s["grasps_found"] == 0)
        best = [s["best_focus_distance"] for s in samples if s["grasps_found"]]
        assert best == sorted(best, reverse=True)
        if run["planner"].startswith("geometric_TwoPhase"):
            assert set(found) <= {0, 1}
    pbf = [rows[i][-1] for i in e2e if runs[i]["planner"] == f"geometric_{PAPER}"]
    assert max(s["grasps_found"] for s in pbf) > 1


def test_the_paper_planners_search_tree_is_in_graph_states(suite_run):
    """The wheel cannot call a Python getPlannerData; the tree's size fills OMPL's columns."""
    out, _ = suite_run
    for r in runs_of(out / "benchmark.db"):
        if r["planner"] == f"geometric_{PAPER}":
            assert r["graph_states"] > 1 and r["graph_motions"] == r["graph_states"] - 1
        elif r["planner"].startswith("geometric_TwoPhase"):
            assert r["graph_states"] == 0


def test_merged_logs_read_back_as_written(suite_run):
    """One OMPL log per experiment, every planner's specs in its setup text."""
    out, _ = suite_run
    logs = sorted((out / "logs").glob("*.log"))
    assert [p.name for p in logs] == sorted(f"{s}.{k}.log" for s in SCENES for k in KINDS)
    text = (out / "logs" / "pegs.end_to_end.log").read_text()
    log = parse_log(text)
    assert log.text() == text
    assert log.experiment == "pegs.end_to_end" and log.runs_per_planner == "2"
    assert [p.name for p in log.planners] == [
        f"geometric_{PAPER}",
        "geometric_TwoPhase[RRTConnect]",
    ]
    assert log.setup.count("Properties of benchmarked planners:") == 1
    assert f"Planner {PAPER} specs" in log.setup and "Planner TwoPhase[RRTConnect] specs" in log.setup


def test_run_clock_and_progress_samples():
    clock = run_clock(0.25, 1.0, 0.5)
    assert clock == {"time": 1.25, "time_to_first_grasp": 0.75, "solve_time": 1.0, "fields_time": 0.25}
    assert run_clock(0.25, 1.0, None)["time_to_first_grasp"] is None
    history = [(0.05, 1, 9.0, 2.0), (0.3, 2, 4.0, 1.0)]
    samples = progress_samples(history, 0.1, 0.52, 0.1)
    assert [s["time"] for s in samples] == [0.1, 0.2, 0.3, 0.4, 0.5]
    assert [s["grasps_found"] for s in samples] == [0, 1, 1, 2, 2]
    assert [s["best_focus_distance"] for s in samples] == [None, 9.0, 9.0, 4.0, 4.0]
    assert [s["best_overlap"] for s in samples] == [None, 2.0, 2.0, 1.0, 1.0]


QUALITY_COLUMNS = ("overlap", "epsilon", "robust", "force_closure")


def test_best_grasp_quality_columns_without_friction(suite_run):
    """The peg configs have no gripper.friction: no force closure, epsilon 0, robust a fraction."""
    out, _ = suite_run
    e2e = [r for r in runs_of(out / "benchmark.db") if r["experiment"].endswith(".end_to_end")]
    assert len(e2e) == 8
    for r in e2e:
        assert r["overlap"] >= 1.0  # a stable grasp overlaps by min_overlap at least
        assert r["epsilon"] == 0.0 and r["force_closure"] == 0
        assert 0.0 <= r["robust"] <= 1.0


def test_summary_plots_and_logs(suite_run):
    out, summary = suite_run
    rows = {(r["experiment"], r["planner"]): r for r in summary["rows"]}
    assert rows[("end_to_end", PAPER)]["success_pct"] == 100.0
    assert rows[("approach", "RRTConnect")]["median_path_length"] > 0
    text = format_summary(summary)
    assert "PotentialBestFirst" in text and "success" in text
    head = text.splitlines()[0].split()
    assert head[-3:] == ["epsilon", "robust", "overlap"]
    pbf = rows[("end_to_end", PAPER)]
    assert pbf["median_epsilon"] == 0.0 and 0.0 <= pbf["median_robust"] <= 1.0 and pbf["median_overlap"] > 0
    line = next(ln for ln in text.splitlines() if ln.startswith("end_to_end  PotentialBestFirst"))
    assert line.split()[-3:] == ["0.0000", f"{pbf['median_robust']:.2f}", f"{pbf['median_overlap']:.1f}"]
    approach = rows[("approach", "RRTConnect")]
    assert approach["median_epsilon"] is None and approach["median_robust"] is None
    assert next(ln for ln in text.splitlines() if ln.startswith("approach")).split()[-3:] == ["-", "-", "-"]
    written = json.loads((out / "summary.json").read_text())
    assert {"median_epsilon", "median_robust", "median_overlap"} <= set(written["rows"][0])
    scenes = format_scene_table(scene_table(out / "benchmark.db"))
    assert "best grasp: median epsilon / median robust / median overlap" in scenes
    assert re.search(r"^pegs +0\.0000 / [01]\.\d\d / \d+\.\d", scenes, re.M), scenes
    for name in ("end_to_end_time_to_first_grasp.png", "end_to_end_success.png", "approach_time.png"):
        assert (out / name).stat().st_size > 5000


def test_report_has_a_row_per_scene_and_planner_and_links_its_plots(suite_run):
    out, _ = suite_run
    text = (out / "report.md").read_text()
    assert "time >= time_to_first_grasp" in text
    for scene in SCENES:
        for planner in (PAPER, "TwoPhase[RRTConnect]", "RRTConnect"):
            assert re.search(rf"^\| {scene} \| {re.escape(planner)} \| 2/2 \(100%\) \|", text, re.M), text
    row = re.search(rf"^\| pegs \| {re.escape(PAPER)} \| .*$", text, re.M).group(0)
    assert re.search(r"\| \d\.\d{3} \[\d\.\d{3}, \d\.\d{3}\] \|", row)  # median [IQR]
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(links) >= 5 and all((out / link).stat().st_size > 5000 for link in links)
    assert "[benchmark.db](benchmark.db)" in text


DETERMINISTIC = (
    "experiment",
    "planner",
    "solved",
    "solution_length",
    "grasp_found",
    "focus_distance",
    *QUALITY_COLUMNS,
)


@pytest.fixture(scope="module")
def with_friction(tmp_path_factory):
    """One run of the paper's planner on the pegs with gripper.friction set by the suite."""
    tmp = tmp_path_factory.mktemp("friction")
    suite_file = tmp / "suite.yaml"
    config = ROOT / "configs" / "paper_fig3_over.yaml"
    suite_file.write_text(
        f"""
benchmark:
  planners: [potential_bfs]
  runs: 1
  time_limit: 6.0
  experiments: [end_to_end]
  seed: 3
  scenes:
    - {{name: pegs_mu, config: {config}, set: {{gripper.friction: 0.5}}}}
"""
    )
    suite = load_suite(suite_file)
    summary = run_suite(suite, tmp / "out")
    return suite, tmp / "out", summary


def test_best_grasp_quality_with_friction(with_friction):
    suite, out, summary = with_friction
    (r,) = runs_of(out / "benchmark.db")
    assert r["grasp_stable"] == 1
    assert r["epsilon"] > 0 and r["force_closure"] == 1
    assert 0.0 <= r["robust"] <= 1.0 and r["overlap"] > 0
    (row,) = summary["rows"]
    assert row["median_epsilon"] == pytest.approx(r["epsilon"])
    assert row["median_robust"] == pytest.approx(r["robust"])
    assert row["median_overlap"] == pytest.approx(r["overlap"])
    assert f"{r['epsilon']:.4f}" in format_summary(summary)


def test_best_grasp_quality_is_what_plan_reports(with_friction):
    """The benchmark measures its run's best grasp as plan() does with planner.seed = the run's seed."""
    from omplgrasp import plan

    suite, out, _ = with_friction
    (r,) = runs_of(out / "benchmark.db")
    raw = json.loads(json.dumps(suite["scenes"][0]["raw"]))
    raw["planner"].update(name="potential_bfs", seed=3, time_limit=6.0)
    best = plan(parse_config(raw)).grasps[0]
    assert best.focus_distance == pytest.approx(r["focus_distance"])
    assert best.overlap == pytest.approx(r["overlap"])
    assert best.quality.friction == 0.5
    assert best.quality.epsilon == pytest.approx(r["epsilon"])
    assert best.quality.robust == pytest.approx(r["robust"])
    assert best.quality.force_closure == bool(r["force_closure"])


def test_a_database_without_the_quality_columns_still_summarizes(suite_run, tmp_path):
    """A database of an older version (no quality columns): '-' in the tables."""
    out, _ = suite_run
    db = tmp_path / "old.db"
    shutil.copy(out / "benchmark.db", db)
    con = sqlite3.connect(db)
    for name in QUALITY_COLUMNS:
        con.execute(f"ALTER TABLE runs DROP COLUMN {name}")
    con.commit()
    con.close()
    assert not set(QUALITY_COLUMNS) & set(runs_of(db)[0])
    summary = summarize(db)
    assert all(r["median_epsilon"] is None and r["median_robust"] is None for r in summary["rows"])
    assert all(r["median_overlap"] is None for r in summary["rows"])
    assert "epsilon" in format_summary(summary)
    assert "- / - / -" in format_scene_table(scene_table(db))


def one_scene_suite(tmp_path):
    """Of :func:`small_suite`, RRT-Connect on the far scene: two small units (end to end
    and approach), each a unit :func:`suite_run` runs, whose runs draw on OMPL's random
    numbers (seeded once per process)."""
    suite = small_suite(tmp_path)
    suite["scenes"] = [s for s in suite["scenes"] if s["name"] == "far"]
    suite["planners"] = ["rrtconnect"]
    return suite


def rows_of(db, scene=None):
    rows = runs_of(db)
    return [
        {k: r[k] for k in DETERMINISTIC} for r in rows if scene is None or r["experiment"].startswith(scene)
    ]


def test_the_one_scene_suite_is_units_of_the_small_suite(tmp_path):
    small, one = units_of(small_suite(tmp_path)), units_of(one_scene_suite(tmp_path))
    assert len(one) == 2 and all(u in small for u in one)


def test_serial_runs_give_the_parallel_results(suite_run, tmp_path):
    out, _ = suite_run
    run_suite(one_scene_suite(tmp_path), tmp_path / "serial", jobs=1)
    a = [r for r in rows_of(out / "benchmark.db", "far.") if "RRTConnect" in r["planner"]]
    assert len(a) == 4 and a == rows_of(tmp_path / "serial" / "benchmark.db")


def test_dask_executor_on_a_local_cluster_gives_the_same_results(suite_run, tmp_path):
    pytest.importorskip("dask.distributed")
    from dask.distributed import LocalCluster

    out, _ = suite_run
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        run_suite(one_scene_suite(tmp_path), tmp_path / "dask", executor="dask", scheduler=address)
    a = [r for r in rows_of(out / "benchmark.db", "far.") if "RRTConnect" in r["planner"]]
    assert len(a) == 4 and a == rows_of(tmp_path / "dask" / "benchmark.db")


def test_shipped_suite_loads_with_at_least_eight_scenes():
    suite = load_suite(ROOT / "configs" / "bench_suite.yaml")
    assert len(suite["scenes"]) >= 8
    assert suite["planners"][0] == "potential_bfs"
    for scene in suite["scenes"]:
        parse_config(scene["raw"])  # every scene is a valid config


def test_a_single_config_is_a_one_scene_suite():
    config = ROOT / "configs" / "paper_fig3_far.yaml"
    suite = load_suite(config, planners=["rrtconnect"], runs=3, time_limit=1)
    assert [s["name"] for s in suite["scenes"]] == ["paper_fig3_far"]
    assert suite["planners"] == ["rrtconnect"] and suite["runs"] == 3 and suite["time_limit"] == 1.0


def test_only_ompl_planners_have_approach_units():
    """The paper's planner finds its grasps; an antipodal pipeline's approach is its OMPL planner's."""
    config = ROOT / "configs" / "paper_fig3_far.yaml"
    suite = load_suite(config, planners=["potential_bfs", "antipodal_rrtconnect", "rrtconnect"], runs=1)
    assert [(u["experiment"], u["planner"]) for u in units_of(suite)] == [
        ("end_to_end", "potential_bfs"),
        ("end_to_end", "antipodal_rrtconnect"),
        ("end_to_end", "rrtconnect"),
        ("approach", "rrtconnect"),
    ]


def test_clutter_scenes_are_seeded_and_grow_denser():
    a, b = clutter_scene(3, 40), clutter_scene(3, 40)
    assert a == b
    sparse, dense = clutter_scene(1, 10), clutter_scene(1, 40)
    assert len(sparse["scene"]["polygons"]["obstacles"]) == 10
    assert len(dense["scene"]["polygons"]["obstacles"]) == 40


def test_bad_suite(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("benchmark: {planners: [prm], scenes: [{clutter: {}}]}\n")
    with pytest.raises(ConfigError, match="benchmark.planners: 'prm' is not a planner"):
        load_suite(f)
    f.write_text("benchmark: {scenes: []}\n")
    with pytest.raises(ConfigError, match="benchmark.scenes"):
        load_suite(f)
    f.write_text("benchmark: {scenes: [{clutter: {}}], runz: 3}\n")
    with pytest.raises(ConfigError, match="benchmark.runz"):
        load_suite(f)


WRONG_TYPES = {
    # the suite's benchmark mapping: (key the message starts with, words it must contain)
    "{scenes: [{config: 5}]}": ("benchmark.scenes[0].config", ["5 must be a non-empty string"]),
    "{scenes: [{config: [a]}]}": ("benchmark.scenes[0].config", ["['a'] must be"]),
    "{scenes: [{config: paper_fig2.yaml, set: [1]}]}": ("benchmark.scenes[0].set", ["must be a mapping"]),
    "{scenes: [{config: paper_fig2.yaml, set: {1: 2}}]}": ("benchmark.scenes[0].set", ["the key 1"]),
    "{experiments: 5, scenes: [{clutter: {}}]}": ("benchmark.experiments", ["5 must be a list"]),
    "{experiments: end_to_end, scenes: [{clutter: {}}]}": (
        "benchmark.experiments",
        ["'end_to_end' must be a list", "write [end_to_end]"],
    ),
    "{experiments: [end_to_end, 7], scenes: [{clutter: {}}]}": ("benchmark.experiments[1]", ["7 must be"]),
    "{planners: rrtconnect, scenes: [{clutter: {}}]}": ("benchmark.planners", ["must be a list"]),
    "{planners: [[rrt]], scenes: [{clutter: {}}]}": ("benchmark.planners[0]", ["['rrt'] must be a string"]),
    "{scenes: [{name: 5, clutter: {}}]}": ("benchmark.scenes[0].name", ["5 must be"]),
    "{scenes: [{clutter: 5}]}": ("benchmark.scenes[0].clutter", ["mapping"]),
    "{scenes: [{clutter: {seed: x}}]}": ("benchmark.scenes[0].clutter.seed", ["'x' must be a whole number"]),
    "{scenes: [{coins: {start: 5}}]}": ("benchmark.scenes[0].coins.start", ["[x, y, theta, d]"]),
    "{scenes: [5]}": ("benchmark.scenes[0]", ["mapping"]),
    "{scenes: {a: 1}}": ("benchmark.scenes", ["list"]),
    "{runs: [1], scenes: [{clutter: {}}]}": ("benchmark.runs", ["[1] must be a whole number"]),
}


@pytest.mark.parametrize("text", sorted(WRONG_TYPES))
def test_suite_values_of_the_wrong_type_are_one_line(tmp_path, capsys, text):
    from omplgrasp.cli import main

    key, words = WRONG_TYPES[text]
    shutil.copy(ROOT / "configs" / "paper_fig2.yaml", tmp_path)
    (tmp_path / "s.yaml").write_text(f"benchmark: {text}\n")
    with pytest.raises(ConfigError, match="^" + re.escape(key) + ": "):
        load_suite(tmp_path / "s.yaml")
    out = tmp_path / "out"
    assert main(["benchmark", str(tmp_path / "s.yaml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith(f"omplgrasp: error: {key}: "), err
    assert all(w in err for w in words), err
    assert not out.exists()


def test_an_unreachable_scheduler_is_one_line_before_anything_is_written(tmp_path, capsys, monkeypatch):
    pytest.importorskip("dask.distributed")
    from omplgrasp.benchmark import run
    from omplgrasp.cli import main

    monkeypatch.setattr(run, "SCHEDULER_TIMEOUT_S", 0.5)  # Dask's own wait was 30 s, then OSError
    out = tmp_path / "out"
    args = ["--out", str(out), "--executor", "dask", "--scheduler", "tcp://127.0.0.1:1", "--runs", "1"]
    assert main(["benchmark", str(ROOT / "configs" / "paper_fig2.yaml"), *args]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1, err
    assert err.startswith(
        "omplgrasp: error: --scheduler: cannot reach a Dask scheduler at 'tcp://127.0.0.1:1'"
    )
    assert not out.exists()


@pytest.mark.parametrize(
    ("kw", "words"),
    [
        ({"runs": 0}, "--runs: 0"),
        ({"runs": -2}, "--runs: -2"),
        ({"time_limit": 0.0}, "--time-limit: 0"),
        ({"time_limit": float("nan")}, "--time-limit: nan"),
        ({"time_limit": 1e10}, "--time-limit"),
    ],
)
def test_non_positive_or_non_finite_runs_and_limits_are_errors(kw, words):
    """Zero runs or a zero limit is an error, not the suite's defaults."""
    with pytest.raises(ConfigError, match=re.escape(words)):
        load_suite(ROOT / "configs" / "paper_fig2.yaml", **kw)


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("--runs", "0"),
        ("--runs", "-1"),
        ("--time-limit", "0"),
        ("--time-limit", "-0.5"),
        ("--time-limit", "nan"),
        ("--time-limit", "inf"),
        ("--jobs", "0"),
        ("--jobs", "-2"),
        ("--planners", ""),
        ("--planners", "rrtconnect,rrtconnect"),
    ],
)
def test_non_positive_counts_and_limits_on_the_command_line_are_one_line_errors(
    tmp_path, capsys, option, value
):
    """Exit code 2, one line naming the option and the value, nothing run or written."""
    from omplgrasp.cli import main

    out = tmp_path / "out"
    code = main(
        ["benchmark", str(ROOT / "configs" / "paper_fig3_over.yaml"), "--out", str(out), option, value]
    )
    err = capsys.readouterr().err.splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith(f"omplgrasp: error: {option}: ") and (value.split(",")[0] or "''") in err[0], err
    assert not out.exists()


def test_the_wheel_still_aborts_when_ompl_calls_a_python_getPlannerData(tmp_path):
    """What docs/BENCHMARKS.md says: a Python ``ob.Planner`` cannot override
    ``getPlannerData`` (the process aborts when OMPL's Benchmark calls it, before
    the override runs), so the paper's planner's tree goes to ``graph_states``
    through ``search_tree()``.  When this fails, the wheel has been fixed."""
    script = tmp_path / "planner_data.py"
    script.write_text(
        """
from ompl import base as ob, geometric as og, tools as ot, util as ou
ou.setLogLevel(ou.LOG_ERROR)
space = ob.RealVectorStateSpace(2)
bounds = ob.RealVectorBounds(2)
bounds.setLow(0)
bounds.setHigh(1)
space.setBounds(bounds)
ss = og.SimpleSetup(space)
ss.setStateValidityChecker(lambda s: True)
a, b = space.allocState(), space.allocState()
a[0] = a[1] = 0.1
b[0] = b[1] = 0.9
ss.setStartAndGoalStates(a, b, 0.05)

class Tiny(ob.Planner):
    def __init__(self, si):
        super().__init__(si, "Tiny")
        self.si_ = si
    def solve(self, ptc):
        self.getPlannerInputStates().nextStart()
        path = og.PathGeometric(self.si_, [a, b])
        self.getProblemDefinition().addSolutionPath(path, False, 0.0, self.getName())
        return ob.PlannerStatus(ob.PlannerStatus.EXACT_SOLUTION)
    def getPlannerData(self, data):
        print("override called", flush=True)

bench = ot.Benchmark(ss, "tiny")
bench.addPlannerAllocator(lambda si: Tiny(si))
request = ot.Request(maxTime=1.0, maxMem=1000.0, runCount=1, displayProgress=False, saveConsoleOutput=False)
bench.benchmark(request)
print("benchmark done", flush=True)
"""
    )
    proc = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert proc.returncode != 0 and "benchmark done" not in proc.stdout, proc.stdout
    assert "override called" not in proc.stdout


@pytest.mark.parametrize(
    ("out", "extra", "words"),
    [
        ("f.txt", [], "is not a folder"),
        ("f.txt/sub", [], "cannot make the folder"),
        ("o", ["--jobs", "0"], "--jobs: 0"),
    ],
)
def test_bad_benchmark_outputs_are_one_line_errors(tmp_path, capsys, out, extra, words):
    from omplgrasp.cli import main

    (tmp_path / "f.txt").write_text("kept")
    code = main(
        ["benchmark", str(ROOT / "configs" / "paper_fig3_over.yaml"), "--out", str(tmp_path / out), *extra]
    )
    err = capsys.readouterr().err.splitlines()
    assert code == 2 and len(err) == 1 and words in err[0], err
    assert (tmp_path / "f.txt").read_text() == "kept"


@pytest.mark.parametrize(
    ("scenes", "words"),
    [
        ('[{name: "../../victim", config: %s}]', "benchmark.scenes[0].name"),
        ('[{name: "a/b", config: %s}]', "benchmark.scenes[0].name"),
        ('[{name: "", config: %s}]', "benchmark.scenes[0].name"),
        ("[{name: a, config: %s}, {name: a, clutter: {}}]", "used twice"),
        ("[{name: a, config: %s, clutter: {}}]", "exactly one of"),
        ("[{name: a, clutter: {seed: -1}}]", "clutter.seed"),
        ("[{name: a, clutter: {obstacles: 1.5}}]", "clutter.obstacles"),
        ("[{name: a, coins: {bogus: 1}}]", "coins.bogus: unknown key"),
        ("[{name: a, clutter: {}, bogus: 1}]", "scenes[0].bogus"),
    ],
)
def test_suite_scenes_are_checked_before_anything_is_written(tmp_path, scenes, words):
    """A scene's name names its log files: nothing that leaves --out, nothing twice."""
    victim = tmp_path / "victim.end_to_end.potential_bfs.log"
    victim.write_text("kept")
    suite = tmp_path / "suite.yaml"
    cfg = ROOT / "configs" / "paper_fig3_over.yaml"
    suite.write_text("benchmark:\n  scenes: " + (scenes % cfg if "%s" in scenes else scenes) + "\n")
    with pytest.raises(ConfigError, match=re.escape(words)):
        load_suite(suite)
    assert victim.read_text() == "kept"


def test_an_empty_planner_list_is_an_error(tmp_path):
    suite = tmp_path / "suite.yaml"
    suite.write_text("benchmark: {planners: [], scenes: [{clutter: {}}]}\n")
    with pytest.raises(ConfigError, match="benchmark.planners: empty"):
        load_suite(suite)
