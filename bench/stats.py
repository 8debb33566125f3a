"""Benchmark of the statistics core.

Times, on the reference study's 17 published runs, each stage a user waits for (fit with
fit summary, ANOVA and diagnostics; desirability search; NSGA-II), the whole ``demdoe
analyze`` / ``demdoe optimize`` command as a user runs it (a new process: start-up and
imports included, wall and CPU time, beside the in-process time of the same work), and how
fit + ANOVA scale with the number of factors on Box-Behnken designs (k = 3..7) with a
synthetic quadratic response. Prints a table and writes JSON (default
bench/results/stats.json). The load average is recorded because on a shared machine wall
time follows it; CPU time much less.

    .venv/bin/python -m bench.stats [--repeat N] [--out FILE]
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from solver import pipeline
from solver.data import read_results
from solver.data.results import ResultsTable
from solver.design import build_design
from solver.study import load_study, study_from_mapping
from solver.study.schema import Study

ROOT = Path(__file__).resolve().parent.parent


def _time(fn: Callable[[], object], repeat: int) -> dict[str, float]:
    fn()  # warm-up: imports and caches are not what a user waits for twice
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return {"median_s": statistics.median(samples), "min_s": min(samples), "n": repeat}


def _with_optimizer(study: Study, method: str) -> Study:
    doc = study.model_dump(mode="json")
    doc["optimizer"]["method"] = method
    return study_from_mapping(doc)


def reference_stages(repeat: int) -> dict[str, dict[str, float]]:
    """Each stage through solver.pipeline, as the CLI and the worker run it."""
    study = load_study(ROOT / "examples" / "reference_study.yaml")
    table = read_results(ROOT / "examples" / "reference_bbd_results.csv", study)
    analysis = pipeline.analyze(study, table)
    nsga = _with_optimizer(study, "nsga2")
    return {
        "fit+anova+diagnostics (2 responses)": _time(
            lambda: pipeline.analyze(study, table), repeat
        ),
        "desirability multi-start": _time(
            lambda: pipeline.optimize(study, table, analysis), repeat
        ),
        "nsga2": _time(lambda: pipeline.optimize(nsga, table, analysis), max(1, repeat // 3)),
        "whole analysis (analyze+optimize)": _time(
            lambda: pipeline.analyze_and_optimize(study, table), repeat
        ),
    }


def command_times(repeat: int) -> dict[str, dict[str, float]]:
    """``demdoe analyze|optimize`` on the reference study in a fresh interpreter each time."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out: dict[str, dict[str, float]] = {}
    for command in ("analyze", "optimize"):
        argv = [sys.executable, "-m", "solver.cli.main", command,
                str(ROOT / "examples" / "reference_study.yaml"), "--results",
                str(ROOT / "examples" / "reference_bbd_results.csv"), "--json"]
        walls, cpus = [], []
        for _ in range(repeat):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL)
            walls.append(time.perf_counter() - t0)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        out[f"demdoe {command} (whole command)"] = {
            "median_s": statistics.median(walls), "min_s": min(walls),
            "cpu_median_s": statistics.median(cpus), "n": repeat,
        }
    return out


def _synthetic_bbd(k: int) -> tuple[Study, ResultsTable]:
    doc: dict[str, Any] = {
        "name": f"bbd-k{k}",
        "factors": [{"name": f"x{i}", "low": 0.0, "high": 1.0} for i in range(k)],
        "design": {"type": "box_behnken", "center_points": 5, "randomize": False},
        "responses": [{"name": "y"}],
        "model": {"order": "quadratic"},
    }
    study = study_from_mapping(doc)
    design = build_design(study)
    rng = np.random.default_rng(k)
    x = design.coded
    y = 10 + x.sum(axis=1) - (x**2).sum(axis=1) + 0.5 * x[:, 0] * x[:, 1]
    y = y + rng.normal(0, 0.2, len(y))
    table = ResultsTable(
        run_ids=[str(i + 1) for i in range(len(y))],
        actual=design.actual,
        coded=x,
        responses={"y": y},
    )
    return study, table


def scaling(repeat: int) -> list[dict[str, Any]]:
    rows = []
    for k in range(3, 8):
        study, table = _synthetic_bbd(k)
        t = _time(functools.partial(pipeline.analyze, study, table), repeat)
        rows.append({"k": k, "runs": len(table.run_ids), "terms": (k + 1) * (k + 2) // 2, **t})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bench.stats", description=__doc__)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "stats.json")
    args = ap.parse_args(argv)
    load_before = os.getloadavg()[0]
    commands = command_times(max(3, args.repeat // 2))
    stages = reference_stages(args.repeat)
    scale = scaling(args.repeat)
    print(f"{'reference study (17 runs)':45s} {'median s':>10s} {'min s':>10s}")
    for name, t in stages.items():
        print(f"{name:45s} {t['median_s']:10.4f} {t['min_s']:10.4f}")
    print(f"\n{'whole command, new process':45s} {'wall med s':>10s} {'wall min s':>10s} "
          f"{'CPU med s':>10s}")
    for name, t in commands.items():
        print(f"{name:45s} {t['median_s']:10.4f} {t['min_s']:10.4f} {t['cpu_median_s']:10.4f}")
    print(f"(in-process: analyze {stages['fit+anova+diagnostics (2 responses)']['median_s']:.4f}"
          f" s; load average {load_before:.2f} on {os.cpu_count()} CPUs)")
    target = stages["whole analysis (analyze+optimize)"]["median_s"]
    print(f"target: whole analysis < 1 s -> {'met' if target < 1 else 'NOT met'} ({target:.3f} s)")
    print(f"\n{'BBD k':>6s} {'runs':>6s} {'terms':>6s} {'fit+ANOVA median s':>20s}")
    for r in scale:
        print(f"{r['k']:6d} {r['runs']:6d} {r['terms']:6d} {r['median_s']:20.4f}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    doc = {
        "machine": platform.platform(),
        "python": platform.python_version(),
        "reference": stages,
        "commands": commands,
        "load_average_1min": load_before,
        "bbd_scaling": scale,
    }
    args.out.write_text(json.dumps(doc, indent=2))
    print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
