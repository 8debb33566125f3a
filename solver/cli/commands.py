"""The core subcommands: design, analyze, optimize, confirm, validate."""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path
from typing import Any

from solver.cli import text
from solver.errors import InputError

NAMES = ("validate", "design", "analyze", "optimize", "confirm")


def register(sub: argparse._SubParsersAction[Any]) -> None:
    p = sub.add_parser("validate", help="check a study document and say what is wrong")
    p.add_argument("study", type=Path)
    p.set_defaults(handler=_validate)

    p = sub.add_parser("design", help="write the run sheet of a study (CSV)")
    p.add_argument("study", type=Path)
    p.add_argument("--out", type=Path, help="CSV path (default: print to stdout)")
    p.add_argument("--json", action="store_true", help="print the design and its quality as JSON")
    p.set_defaults(handler=_design)

    for name, helptext in (
        ("analyze", "fit response surfaces with ANOVA and diagnostics"),
        ("optimize", "analyse, then find the best factor settings"),
    ):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("study", type=Path)
        p.add_argument("--results", type=Path, required=True, help="results CSV, one row a run")
        p.add_argument("--json", action="store_true", help="print the JSON contract")
        p.add_argument("--report", type=Path, help="also write the self-contained HTML report")
        p.set_defaults(handler=_analyze if name == "analyze" else _optimize)

    p = sub.add_parser("confirm", help="intervals for confirmation runs at an operating point")
    p.add_argument("study", type=Path)
    p.add_argument("--results", type=Path, required=True)
    p.add_argument(
        "--at",
        action="append",
        default=[],
        metavar="FACTOR=VALUE",
        help="operating point in actual units, one per factor",
    )
    p.add_argument("--runs", type=int, default=1, help="planned confirmation runs (m)")
    p.add_argument("--measured", type=Path, help="CSV with the confirmation runs' responses")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=_confirm)


def _print_json(doc: Any) -> None:
    json.dump(doc, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def _validate(args: argparse.Namespace) -> int:
    from solver.study import load_study

    study = load_study(args.study)
    print(
        f"{args.study}: ok ({len(study.factors)} factors, {len(study.responses)} responses, "
        f"{study.design.type.value})"
    )
    return 0


def _design(args: argparse.Namespace) -> int:
    from solver.design import build_design, runsheet_rows, study_design_quality, write_runsheet
    from solver.study import load_study

    study = load_study(args.study)
    design = build_design(study)
    if args.json:
        order, quality = study_design_quality(study, design.coded)
        _print_json(
            {
                "study": study.name,
                "runs": runsheet_rows(design, study),
                "alpha": design.alpha,
                "notes": list(design.notes),
                "quality": {"model": order, **quality.to_dict()},
            }
        )
    elif args.out:
        write_runsheet(design, study, args.out)
        print(f"wrote {len(design.coded)} runs to {args.out}")
    else:
        rows = runsheet_rows(design, study)
        writer = csv.DictWriter(sys.stdout, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return 0


def _load(args: argparse.Namespace) -> tuple[Any, Any]:
    from solver.data import read_results
    from solver.study import load_study

    study = load_study(args.study)
    return study, read_results(args.results, study)


def _analyze(args: argparse.Namespace) -> int:
    from solver import pipeline

    study, table = _load(args)
    analysis = pipeline.analyze(study, table)
    doc = pipeline.analysis_document(study, analysis)
    if args.report:
        write_report(args.report, study, analysis, doc, None, table)
    if args.json:
        _print_json(doc)
    else:
        print(text.analysis_text(doc))
    return 0


def _optimize(args: argparse.Namespace) -> int:
    from solver import pipeline

    study, table = _load(args)
    analysis = pipeline.analyze(study, table)
    doc = pipeline.analysis_document(study, analysis)
    opt = pipeline.optimize(study, table, analysis)
    doc.update(opt)
    if args.report:
        write_report(args.report, study, analysis, doc, opt, table)
    if args.json:
        _print_json(doc)
    else:
        print(text.analysis_text(doc))
        print(text.optimum_text(opt, study))
    return 0


def write_report(
    path: Path, study: Any, analysis: Any, doc: dict[str, Any], opt: Any, table: Any
) -> None:
    from solver import pipeline

    pipeline.write_report(path, study, table, analysis, doc, opt)
    sys.stderr.write(f"wrote report {path}\n")


def _parse_point(items: list[str], study: Any) -> dict[str, float]:
    point: dict[str, float] = {}
    names = [f.name for f in study.factors]
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or name not in names:
            raise InputError(
                f"expected FACTOR=VALUE with FACTOR one of {names}, got {item!r}", field="--at"
            )
        try:
            point[name] = float(value)
        except ValueError:
            raise InputError(f"{value!r} is not a number", field=f"--at {name}") from None
    missing = [n for n in names if n not in point]
    if missing:
        raise InputError(f"no value for {missing}", field="--at")
    return point


def _read_measured(path: Path, study: Any) -> dict[str, list[float]]:
    from solver.data.columns import find_column
    from solver.data.results import parse_number
    from solver.textfiles import csv_table, read_text

    header, rows = csv_table(read_text(path, "--measured"), "--measured")
    out: dict[str, list[float]] = {}
    for r in study.responses:
        col = find_column(header, r.results_column, field="--measured")
        if col is None:
            continue
        vals = [
            parse_number(row[col], i + 2, col, allow_missing=True)
            for i, row in enumerate(rows)
        ]
        out[r.name] = [v for v in vals if not math.isnan(v)]
    if not out:
        raise InputError(f"no response column found in {path.name}", field="--measured")
    return out


def _confirm(args: argparse.Namespace) -> int:
    from solver import pipeline
    from solver.optimize import confirm

    study, table = _load(args)
    if args.runs < 1:
        raise InputError("must be at least 1", field="--runs")
    point = _parse_point(args.at, study)
    measured = _read_measured(args.measured, study) if args.measured else None
    analysis = pipeline.analyze(study, table)
    doc = confirm(study, analysis.models(), point, args.runs, measured=measured)
    if args.json:
        _print_json(doc)
    else:
        print(text.confirmation_text(doc))
    return 0
