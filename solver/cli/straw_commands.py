"""The straw calibration subcommands: ``straw-test`` (one virtual test), ``calibrate``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from solver.errors import SimulationError

NAMES = ("straw-test", "calibrate")


def register(sub: argparse._SubParsersAction[Any]) -> None:
    p = sub.add_parser("straw-test", help="run one virtual calibration test of the straw")
    p.add_argument("test", choices=("bending", "shear", "repose"))
    p.add_argument("--fidelity", default="smoke", help="smoke, bench or study")
    p.add_argument("--params", type=Path, help="material parameter file (CSV, YAML, JSON)")
    p.add_argument("--time-step", type=float, help="integration step, s (checked)")
    p.add_argument("--supports", choices=("rollers", "pinned"), default="rollers",
                   help="bending only: grooved rollers (simply supported, the study's rig) or "
                   "pinned supports (axially restrained; see docs/calibration.md)")
    p.add_argument("--out", type=Path, help="run directory (default ./straw-test-TEST)")
    p.add_argument("--json", action="store_true", help="print the figures and curve as JSON")
    p.set_defaults(handler=_straw_test)

    p = sub.add_parser("calibrate",
                       help="fit bond stiffness/strength and surface energy to targets")
    p.add_argument("--targets", type=Path, required=True, help="YAML/JSON target values")
    p.add_argument("--fidelity", default="smoke", help="smoke, bench or study")
    p.add_argument("--params", type=Path, help="starting parameter file (default: study's)")
    p.add_argument("--time-step", type=float, help="integration step, s (checked)")
    p.add_argument("--out", type=Path, default=Path("calibrated_params.yaml"),
                   help="parameter file to write (YAML, accepted by --params)")
    p.add_argument("--work", type=Path, help="directory for the runs (default OUT.runs)")
    p.add_argument("--json", action="store_true", help="print the calibration report as JSON")
    p.set_defaults(handler=_calibrate)


def _params(path: Path | None) -> Any:
    from solver.dem.materials import DemParameters, load_parameters

    return load_parameters(path) if path else DemParameters()


def _print_json(doc: Any) -> None:
    json.dump(doc, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def _failed(err: SimulationError, as_json: bool) -> None:
    """A failed run is reported with its log tail; the caller re-raises (exit 2)."""
    if as_json:
        _print_json({"status": "failed", "reason": err.message, "log_tail": err.log_tail})
    if err.log_tail:
        sys.stderr.write(err.log_tail + "\n")


def _straw_test(args: argparse.Namespace) -> int:
    from solver.dem.calibration import fidelity_preset, run_test

    fidelity_preset(args.fidelity)  # an unknown name fails before anything is read
    params = _params(args.params)
    out = args.out or Path(f"straw-test-{args.test}")
    try:
        result = run_test(args.test, params, args.fidelity, out, time_step=args.time_step,
                          supports=args.supports)
    except SimulationError as err:
        _failed(err, args.json)
        raise
    doc = result.as_dict()
    if args.json:
        _print_json(doc)
        return 0
    for key, value in doc.items():
        if key in {"curve", "details", "files", "notes", "status"}:
            continue
        print(f"{key:34s} {value:.6g}" if isinstance(value, float) else f"{key:34s} {value}")
    for note in result.notes:
        print(f"note: {note}")
    print(f"files in {out}: " + ", ".join(result.files.values()))
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    from solver.dem.calibration import calibrate, fidelity_preset, load_targets, write_parameters

    fid = fidelity_preset(args.fidelity)
    targets = load_targets(args.targets)
    params = _params(args.params)
    work = args.work or args.out.with_name(args.out.name + ".runs")

    def log(message: str) -> None:
        if not args.json:
            print(message, flush=True)

    try:
        result = calibrate(params, targets, fid, work, time_step=args.time_step, log=log)
    except SimulationError as err:
        _failed(err, args.json)
        raise
    write_parameters(args.out, result, fid.name)
    doc = {"status": "completed", "fidelity": fid.name, "params_file": str(args.out),
           **result.as_dict()}
    if args.json:
        _print_json(doc)
    else:
        for name, ok in result.converged.items():
            how = ("not fitted, " if result.fitted.get(name, name) is None else "")
            print(f"{name:24s} {how}{'converged' if ok else 'NOT converged'}")
        print(f"wrote {args.out} ({doc['runs']} runs)")
    return 0 if all(result.converged.values()) else 1
