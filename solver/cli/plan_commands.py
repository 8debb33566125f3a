"""``demdoe plan STUDY``: how long a study's runs take on given resources, and whether the
study fits a deadline, from the measured cost model (solver/dem/cost.py).

Resources are nodes of ``--cores`` CPUs each; a run uses its own MPI ranks (its spec's or
its fidelity's cores) on one node, so a node holds ``cores // ranks`` runs at once. Runs are
placed longest first on the slot that frees first (what a queue of identical workers does
with them), which gives the study's wall time.
"""

from __future__ import annotations

import argparse
import datetime as dt
import heapq
import json
import os
import sys
from pathlib import Path
from typing import Any

from solver.errors import InputError

NAMES = ("plan",)


def register(sub: argparse._SubParsersAction[Any]) -> None:
    p = sub.add_parser("plan", help="predicted wall time of a study's runs on given resources")
    p.add_argument("study", type=Path)
    p.add_argument("--cores", type=int, default=os.cpu_count() or 1, help="CPUs per node")
    p.add_argument("--nodes", type=int, default=1)
    p.add_argument("--deadline", help="HH:MM (UTC), the next such time from now")
    p.add_argument("--fidelity", help="override the study's simulation.fidelity")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=_plan)


def parse_deadline(text: str, now: dt.datetime) -> dt.datetime:
    """The next ``HH:MM`` (UTC) after ``now``; InputError naming --deadline otherwise."""
    try:
        t = dt.datetime.strptime(text, "%H:%M").time()
    except ValueError:
        raise InputError(f"{text!r} is not a time of day", field="--deadline",
                         hint="HH:MM, e.g. 07:00") from None
    when = dt.datetime.combine(now.date(), t, tzinfo=dt.UTC)
    return when if when > now else when + dt.timedelta(days=1)


def schedule(walls: list[float], slots: int) -> float:
    """Makespan of runs placed longest first on the earliest free of ``slots`` slots."""
    free = [0.0] * max(1, slots)
    for w in sorted(walls, reverse=True):
        heapq.heapreplace(free, free[0] + w)
    return max(free)


def plan_study(study_path: Path, *, cores: int, nodes: int, fidelity: str | None = None,
               model_path: Path | None = None) -> dict[str, Any]:
    """Every run's estimate and the study's wall time on ``nodes`` x ``cores``."""
    from solver.dem.cost import estimate, load_model
    from solver.dem.model.study_block import point_spec, simulation_block
    from solver.design import build_design
    from solver.study import load_study

    if cores < 1:
        raise InputError("must be at least 1", field="--cores")
    if nodes < 1:
        raise InputError("must be at least 1", field="--nodes")
    model = load_model(model_path)
    study = load_study(study_path)
    block = simulation_block(study, fidelity)
    design = build_design(study).in_run_order()
    runs: list[dict[str, Any]] = []
    for i in range(design.n_runs):
        actual = {f.name: float(design.actual[i, j]) for j, f in enumerate(study.factors)}
        e = estimate(point_spec(study, block, actual), model)
        if e.ranks > cores:
            raise InputError(f"a run needs {e.ranks} cores (its MPI ranks) and a node has "
                             f"{cores}", field="--cores",
                             hint=f"--cores {e.ranks} or more, or a smaller simulation.run.cores")
        runs.append({"run": int(design.run_order[i]), "factors": actual, "ranks": e.ranks,
                     "particle_steps": e.particle_steps, "wall_s": e.wall_s,
                     "core_hours": e.core_hours, "rate_measured_at": e.rate_fidelity,
                     "scaling_measured_at": e.scaling_fidelity})
    per_node = min(cores // r["ranks"] for r in runs)
    slots = per_node * nodes
    wall = schedule([r["wall_s"] for r in runs], slots)
    return {"study": study.name, "fidelity": block.fidelity, "cores_per_node": cores,
            "nodes": nodes, "concurrent_runs": slots, "runs": runs, "study_wall_s": wall,
            "core_hours": sum(r["core_hours"] for r in runs),
            "model": model.as_dict()}


def _hms(seconds: float) -> str:
    s = round(seconds)
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


def _plan(args: argparse.Namespace) -> int:
    now = dt.datetime.now(dt.UTC)
    deadline = parse_deadline(args.deadline, now) if args.deadline else None
    doc = plan_study(args.study, cores=args.cores, nodes=args.nodes, fidelity=args.fidelity)
    finish = now + dt.timedelta(seconds=doc["study_wall_s"])
    if deadline is not None:
        doc["deadline"] = deadline.isoformat()
        doc["finishes"] = finish.isoformat()
        doc["fits"] = finish <= deadline
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        extrapolated = {r["rate_measured_at"] for r in doc["runs"]} - {doc["fidelity"]}
        print(f"{doc['study']}: {len(doc['runs'])} runs at fidelity {doc['fidelity']}, "
              f"{doc['nodes']} node(s) x {doc['cores_per_node']} cores, "
              f"{doc['concurrent_runs']} run(s) at once")
        print(f"{'run':>4} {'ranks':>5} {'wall':>10} {'core-h':>8}")
        for r in sorted(doc["runs"], key=lambda r: r["run"]):
            print(f"{r['run']:>4} {r['ranks']:>5} {_hms(r['wall_s']):>10} "
                  f"{r['core_hours']:>8.2f}")
        print(f"study: {_hms(doc['study_wall_s'])} wall, {doc['core_hours']:.1f} core-hours")
        if extrapolated:
            print(f"note: no rate measured at {doc['fidelity']}; used the rate of "
                  f"{', '.join(sorted(extrapolated))} (python -m bench.scale measures)")
        scaled = {str(r["scaling_measured_at"]) for r in doc["runs"] if r["ranks"] > 1}
        if scaled - {doc["fidelity"]}:
            print(f"note: no 1- against 2-rank runs measured at {doc['fidelity']}; the "
                  f"speedup of its multi-rank runs uses the serial share measured at "
                  f"{', '.join(sorted(scaled)).replace('None', 'no fidelity (none gained)')}, "
                  f"and past 2 ranks it is extrapolated")
        elif any(r["ranks"] > 2 for r in doc["runs"]):
            print(f"note: 1 and 2 ranks were measured at {doc['fidelity']}; the speedup on "
                  f"{max(r['ranks'] for r in doc['runs'])} ranks is Amdahl's law carried "
                  f"past them (S(N) = N / (1 + a (N - 1)))")
        print(f"cost model: {doc['model']['source']}")
        if deadline is not None:
            print(f"finishes {finish:%Y-%m-%d %H:%M} UTC; deadline {deadline:%Y-%m-%d %H:%M} "
                  f"UTC: {'fits' if doc['fits'] else 'does not fit'}")
    if deadline is not None and not doc["fits"]:
        need = doc["study_wall_s"] / max((deadline - now).total_seconds(), 1.0)
        sys.stderr.write(f"demdoe plan: error: --deadline: the study needs "
                         f"{_hms(doc['study_wall_s'])} and only "
                         f"{_hms((deadline - now).total_seconds())} are left (about "
                         f"{need:.1f}x the resources)\n")
        return 2
    return 0
