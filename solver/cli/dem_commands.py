"""The DEM subcommands: ``simulate`` one design point, ``run`` a whole study locally."""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from solver.errors import DemdoeError, InputError, SimulationError

if TYPE_CHECKING:
    from concurrent.futures import Future

NAMES = ("simulate", "run")


def register(sub: argparse._SubParsersAction[Any]) -> None:
    p = sub.add_parser("simulate", help="run one design point of the chopper model")
    p.add_argument("--rotor-speed", type=float, required=True, help="factor A, rpm")
    p.add_argument("--forward-speed", type=float, required=True, help="factor B, m/s")
    p.add_argument("--clearance", type=float, required=True, help="factor C, cm")
    p.add_argument("--fidelity", default="smoke", help="smoke, bench or study")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--params", type=Path, help="material parameter file (CSV, YAML, JSON)")
    p.add_argument("--spec", type=Path,
                   help="JSON/YAML with further run-specification fields (physics, feed, ...)")
    p.add_argument("--out", type=Path, required=True, help="run directory")
    p.add_argument("--json", action="store_true", help="print the responses as JSON")
    p.set_defaults(handler=_simulate)

    p = sub.add_parser("run", help="simulate every design point of a study, then analyse it")
    p.add_argument("study", type=Path)
    p.add_argument("--fidelity", help="override the study's simulation.fidelity")
    p.add_argument("--jobs", type=int, default=1, help="parallel simulations")
    p.add_argument("--out", type=Path, default=Path("demdoe-runs"), help="study directory")
    p.add_argument("--json", action="store_true", help="print the analysis as JSON")
    p.set_defaults(handler=_run)


def _load_mapping(path: Path) -> dict[str, Any]:
    import yaml

    from solver.textfiles import read_text

    text = read_text(path, "--spec")
    data = json.loads(text) if path.suffix.lower() == ".json" else yaml.safe_load(text)
    if not isinstance(data, dict):
        raise InputError("must be a mapping of run-specification fields", field="--spec")
    return data


def _simulate(args: argparse.Namespace) -> int:
    from solver.dem.model.spec import parse_spec
    from solver.dem.simulate import simulate

    data = _load_mapping(args.spec) if args.spec else {}
    data.update(rotor_speed_rpm=args.rotor_speed, forward_speed_m_s=args.forward_speed,
                clearance_cm=args.clearance, fidelity=args.fidelity, seed=args.seed)
    if args.params:
        data["params_file"] = str(args.params)
    spec = parse_spec(data)
    try:
        result = simulate(spec, args.out)
    except SimulationError as err:
        if args.json:
            json.dump({"status": "failed", "reason": err.message}, sys.stdout, indent=2)
            sys.stdout.write("\n")
        if err.log_tail:
            sys.stderr.write(err.log_tail + "\n")
        raise
    head = result.headline()
    if args.json:
        json.dump(head, sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
    else:
        for key, value in head.items():
            if key == "fragment_lengths_mm":
                value = f"{len(value)} fragments, longest {max(value, default=0):.1f} mm"
            print(f"{key:22s} {value}")
        print(f"{'result':22s} {result.run_dir / 'result.json'}")
    return 0


def _point(job: tuple[dict[str, Any], str]) -> dict[str, Any]:
    """One design point in a worker process: never raises for a failed simulation."""
    from solver.dem.model.spec import parse_spec
    from solver.dem.simulate import simulate

    data, run_dir = job
    try:
        result = simulate(parse_spec(data), Path(run_dir))
    except DemdoeError as err:
        return {"status": "failed", "reason": err.one_line()}
    return {"status": "completed", "responses": result.responses}


def _run(args: argparse.Namespace) -> int:
    from solver import pipeline
    from solver.backends.base import run_name
    from solver.backends.liggghts import run_seed
    from solver.cli import text
    from solver.cli.commands import write_report
    from solver.data.results import read_results
    from solver.dem.model.study_block import point_spec, simulation_block
    from solver.dem.simulate import load_result
    from solver.design import build_design
    from solver.study import load_study

    if args.jobs < 1:
        raise InputError("must be at least 1", field="--jobs")
    study = load_study(args.study)
    block = simulation_block(study, args.fidelity)
    design = build_design(study).in_run_order()
    out: Path = args.out
    rows: list[dict[str, Any]] = []
    todo: list[tuple[int, dict[str, Any], Path]] = []
    for i in range(design.n_runs):
        actual = {f.name: float(design.actual[i, j]) for j, f in enumerate(study.factors)}
        spec = point_spec(study, block, actual)
        # the run's own seed, as the service's LIGGGHTS backend gives it
        spec = spec.model_copy(update={"seed": run_seed(
            spec.seed, run_name(int(design.run_order[i])))})
        run_dir = out / "runs" / f"run{int(design.run_order[i]):03d}-{spec.key()}"
        rows.append({"run": int(design.run_order[i]), "block": int(design.block[i]),
                     "actual": actual, "dir": run_dir})
        done = load_result(run_dir)
        if done and done.get("status") == "completed" and done.get("key") == spec.key():
            rows[-1]["result"] = {"status": "completed", "responses": done["responses"]}
            continue
        todo.append((i, json.loads(spec.model_dump_json()), run_dir))
    n = design.n_runs
    sys.stderr.write(f"{study.name}: {n} runs, {n - len(todo)} already done, "
                     f"{len(todo)} to simulate at fidelity {block.fidelity} "
                     f"with {args.jobs} job(s)\n")
    from concurrent.futures import ProcessPoolExecutor, as_completed  # local: start-up

    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures: dict[Future[dict[str, Any]], int] = {
            pool.submit(_point, (data, str(d))): i for i, data, d in todo}
        for k, fut in enumerate(as_completed(futures), start=1):
            i = futures[fut]
            rows[i]["result"] = res = fut.result()
            what = res.get("reason") if res["status"] != "completed" else ", ".join(
                f"{o}={_num(res['responses'].get(o))}" for o in block.responses.values())
            sys.stderr.write(f"[{k}/{len(todo)}] run {rows[i]['run']}: {res['status']} "
                             f"{what}\n")
    table = out / "results.csv"
    _write_results(table, study, block, rows)
    sys.stderr.write(f"wrote {table}\n")
    results = read_results(table, study)
    analysis = pipeline.analyze(study, results)
    doc = pipeline.analysis_document(study, analysis)
    opt = pipeline.optimize(study, results, analysis)
    doc.update(opt)
    (out / "analysis.json").write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    write_report(out / "report.html", study, analysis, doc, opt, results)
    if args.json:
        json.dump(doc, sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(text.analysis_text(doc))
        print(text.optimum_text(opt, study))
    return 0


def _num(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _write_results(path: Path, study: Any, block: Any, rows: list[dict[str, Any]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    cols = ["run", "block", *(f.results_column for f in study.factors),
            *(r.results_column for r in study.responses), "status", "run_dir"]
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for row in sorted(rows, key=lambda r: r["run"]):
            res = row.get("result", {"status": "failed"})
            line: dict[str, Any] = {"run": row["run"], "block": row["block"],
                                    "status": res["status"],
                                    "run_dir": str(row["dir"])}
            for f in study.factors:
                line[f.results_column] = row["actual"][f.name]
            for r in study.responses:
                value = res.get("responses", {}).get(block.responses[r.name])
                line[r.results_column] = "" if value is None else value
            w.writerow(line)
