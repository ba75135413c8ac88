"""OMPL benchmark logs: read the log of one unit, merge the units of an experiment, write it.

Planner Arena compares the planners of one experiment, so every planner's
runs on one problem (a scene and an experiment kind) go into one log, as
``ompl.tools.Benchmark`` writes it when it runs several planners: the
experiment's header once (its setup text listing every planner's specs, the
time spent summed), then one block per planner.  The wheel's
``ompl_benchmark_statistics`` reads the merged log into one experiment.

The format (OMPL's ``Benchmark::saveResultsToStream``, read by
``ompl_benchmark_statistics``): header lines; the setup and the CPU
information between ``<<<|`` and ``|>>>``; the seed, limits, run count, total
time and enum types; then per planner its name, common properties, run
property names with types, one line of ``"; "``-terminated values per run,
optional progress properties and samples, and ``.``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["PlannerBlock", "BenchmarkLog", "parse_log", "merge_logs"]

_SPECS = "Properties of benchmarked planners:"


@dataclass
class PlannerBlock:
    """One planner's part of a log."""

    name: str
    common: list[str]
    properties: list[str]  # "name TYPE"
    runs: list[list[str]]
    progress_properties: list[str] = field(default_factory=list)
    progress: list[list[list[str]]] = field(default_factory=list)  # per run, per sample, values

    def columns(self) -> list[str]:
        """The run properties' column names in the database (spaces become ``_``)."""
        return ["_".join(p.split()[:-1]) for p in self.properties]

    def set_runs(self, values: list[dict], types: dict[str, str]) -> None:
        """Set run properties (column name -> value, per run): a property of that
        column is replaced, another is added with its type from ``types`` (default REAL)."""
        if len(values) != len(self.runs):
            raise ValueError(f"{self.name}: {len(values)} runs of extra properties for {len(self.runs)} runs")
        for name in dict.fromkeys(k for v in values for k in v):
            if name not in self.columns():
                self.properties.append(f"{name} {types.get(name, 'REAL')}")
                for run in self.runs:
                    run.append("")
        cols = {c: i for i, c in enumerate(self.columns())}
        for run, extra in zip(self.runs, values):
            for name, value in extra.items():
                run[cols[name]] = _text(value)

    def set_progress(self, samples: list[list[dict]], types: dict[str, str]) -> None:
        """Set the progress properties (``types``, in order) and each run's samples."""
        if len(samples) != len(self.runs):
            raise ValueError(f"{self.name}: progress of {len(samples)} runs for {len(self.runs)} runs")
        self.progress_properties = [f"{name} {kind}" for name, kind in types.items()]
        self.progress = [[[_text(s.get(name)) for name in types] for s in run] for run in samples]

    def lines(self) -> list[str]:
        """The block's lines as the log writes them, ``.`` last."""
        out = [self.name, f"{len(self.common)} common properties", *self.common]
        out += [f"{len(self.properties)} properties for each run", *self.properties]
        out += [f"{len(self.runs)} runs", *("".join(f"{v}; " for v in run) for run in self.runs)]
        if self.progress_properties:
            out += [f"{len(self.progress_properties)} progress properties for each run"]
            out += [*self.progress_properties, f"{len(self.progress)} runs"]
            out += ["".join("".join(f"{v}," for v in s) + ";" for s in run) for run in self.progress]
        return [*out, "."]


@dataclass
class BenchmarkLog:
    """One experiment's log: the header lines around the setup text, and the planners."""

    version: str
    experiment: str
    properties: list[str]
    host: str
    date: str
    setup: str
    cpuinfo: str | None
    seed: str
    time_limit: str
    memory_limit: str
    runs_per_planner: str
    total_time: float
    enums: list[str]
    planners: list[PlannerBlock]

    def text(self) -> str:
        """The log as OMPL writes it (:func:`parse_log` reads it back)."""
        out = [self.version, f"Experiment {self.experiment}", f"{len(self.properties)} experiment properties"]
        out += [*self.properties, f"Running on {self.host}", f"Starting at {self.date}"]
        out += ["<<<|", self.setup.rstrip("\n"), "|>>>"]
        if self.cpuinfo is not None:
            out += ["<<<|", self.cpuinfo.rstrip("\n"), "|>>>"]
        out += [
            f"{self.seed} is the random seed",
            f"{self.time_limit} seconds per run",
            f"{self.memory_limit} MB per run",
            f"{self.runs_per_planner} runs per planner",
            f"{self.total_time:g} seconds spent to collect the data",
            f"{len(self.enums)} enum type{'s' if len(self.enums) != 1 else ''}",
            *self.enums,
            f"{len(self.planners)} planners",
        ]
        for p in self.planners:
            out += p.lines()
        return "\n".join(out) + "\n"


def _text(value) -> str:
    """A value as the log writes it: booleans as 0/1, no value (None, NaN) as nothing."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return str(int(value))
    return repr(value) if isinstance(value, float) else str(value)


class _Lines:
    def __init__(self, text: str):
        self.lines = text.splitlines()
        self.i = 0

    def next(self) -> str:
        if self.i >= len(self.lines):
            raise ValueError("OMPL benchmark log: ends early")
        self.i += 1
        return self.lines[self.i - 1]

    def peek(self) -> str:
        return self.lines[self.i] if self.i < len(self.lines) else ""

    def count(self) -> int:
        """The number that starts the next line (``N planners``, ``N runs``, ...)."""
        return int(self.next().split()[0])

    def value(self, suffix: str) -> str:
        """The first word of the next line, which must end with ``suffix``."""
        line = self.next()
        if not line.endswith(suffix):
            raise ValueError(f"OMPL benchmark log: expected '... {suffix}', found {line!r}")
        return line.split()[0]

    def block(self) -> str:
        if self.next() != "<<<|":
            raise ValueError("OMPL benchmark log: expected '<<<|'")
        body = []
        while (line := self.next()) != "|>>>":
            body.append(line)
        return "\n".join(body)


def parse_log(text: str) -> BenchmarkLog:
    """Read an OMPL benchmark log (the format ``ompl.tools.Benchmark`` saves)."""
    r = _Lines(text)
    version = r.next()
    experiment = r.next().removeprefix("Experiment ")
    properties = [r.next() for _ in range(r.count())]
    host = r.next().removeprefix("Running on ")
    date = r.next().removeprefix("Starting at ")
    setup = r.block()
    cpuinfo = r.block() if r.peek() == "<<<|" else None
    head = {
        "seed": r.value("is the random seed"),
        "time_limit": r.value("seconds per run"),
        "memory_limit": r.value("MB per run"),
        "runs_per_planner": r.value("runs per planner"),
        "total_time": float(r.value("seconds spent to collect the data")),
    }
    enums = [r.next() for _ in range(r.count())]
    planners = []
    for _ in range(r.count()):
        name = r.next()
        common = [r.next() for _ in range(r.count())]
        props = [r.next() for _ in range(r.count())]
        runs = [r.next().split("; ")[:-1] for _ in range(r.count())]
        block = PlannerBlock(name, common, props, runs)
        if r.peek().strip() != ".":
            block.progress_properties = [r.next() for _ in range(r.count())]
            block.progress = [[s.split(",")[:-1] for s in r.next().split(";")[:-1]] for _ in range(r.count())]
        if r.next().strip() != ".":
            raise ValueError(f"OMPL benchmark log: planner {name!r} does not end with '.'")
        planners.append(block)
    return BenchmarkLog(
        version, experiment, properties, host, date, setup, cpuinfo, enums=enums, planners=planners, **head
    )


def merge_logs(experiment: str, logs: list[BenchmarkLog]) -> BenchmarkLog:
    """One experiment of the planners of ``logs`` (the units of one problem).

    The header is the first log's (the units share the seed, the limits, the
    run count and the problem), its setup text lists every planner's specs,
    the time spent is the units' sum and the planners are the units' blocks
    in order.  Experiment properties are the first log's; give each unit the
    same ones.
    """
    if not logs:
        raise ValueError(f"{experiment}: no logs to merge")
    first = logs[0]
    for log in logs[1:]:
        for key in ("seed", "time_limit", "memory_limit", "runs_per_planner"):
            if getattr(log, key) != getattr(first, key):
                raise ValueError(
                    f"{experiment}: the units differ in {key} ({getattr(first, key)} and {getattr(log, key)})"
                )
    problem = first.setup.split(_SPECS)[0].rstrip("\n")
    specs = "\n".join(log.setup.split(_SPECS, 1)[-1].strip("\n") for log in logs)
    return BenchmarkLog(
        version=first.version,
        experiment=experiment,
        properties=list(first.properties),
        host=first.host,
        date=first.date,
        setup=f"{problem}\n{_SPECS}\n{specs}",
        cpuinfo=first.cpuinfo,
        seed=first.seed,
        time_limit=first.time_limit,
        memory_limit=first.memory_limit,
        runs_per_planner=first.runs_per_planner,
        total_time=sum(log.total_time for log in logs),
        enums=list(first.enums),
        planners=[p for log in logs for p in log.planners],
    )
