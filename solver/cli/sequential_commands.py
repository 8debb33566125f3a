"""Sequential response-surface commands: curvature, augment, steepest.

They take a study and the results of the runs made so far and say what to run next: the
curvature test on the centre points, the runs that complete a CCD, fold a fraction over or
augment any runs D-optimally, and the path of steepest ascent with a new box on it.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path
from typing import Any

import yaml

from solver.errors import InputError

NAMES = ("curvature", "augment", "steepest")
AUGMENT_KINDS = ("ccd", "foldover", "d-optimal")


def register(sub: argparse._SubParsersAction[Any]) -> None:
    p = sub.add_parser("curvature", help="curvature test on a factorial's centre points")
    p.add_argument("study", type=Path)
    p.add_argument("--results", type=Path, required=True)
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=_curvature)

    p = sub.add_parser("augment", help="runs to add: complete a CCD, fold over, D-optimal")
    p.add_argument("study", type=Path)
    p.add_argument("--results", type=Path, required=True, help="results of the runs made")
    p.add_argument("--to", required=True, choices=AUGMENT_KINDS)
    p.add_argument("--runs", type=int, help="d-optimal: number of new runs")
    p.add_argument("--model", default="quadratic", help="d-optimal: linear, 2fi, quadratic")
    p.add_argument("--factor", help="foldover: switch only this factor's sign")
    p.add_argument("--alpha", default="orthogonal",
                   help="ccd: orthogonal (blocking), rotatable, face or a number")
    p.add_argument("--axial-center-points", type=int,
                   help="ccd: centre points in the axial block (default: as many as made)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", type=Path, help="write the combined run sheet (CSV)")
    p.add_argument("--study-out", type=Path, help="write the study describing the runs (YAML)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=_augment)

    p = sub.add_parser("steepest", help="path of steepest ascent/descent and a new box")
    p.add_argument("study", type=Path)
    p.add_argument("--results", type=Path, required=True)
    p.add_argument("--response", help="default: the first response to maximise or minimise")
    p.add_argument("--step", type=float, default=1.0,
                   help="coded step of the factor with the largest effect")
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--path-results", type=Path,
                   help="CSV of runs made along the path: the best becomes the new centre")
    p.add_argument("--centre-at", type=int, help="centre the new box on this step of the path")
    p.add_argument("--study-out", type=Path, help="write the new box's study (YAML)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=_steepest)


def _print_json(doc: Any) -> None:
    json.dump(doc, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def _load(args: argparse.Namespace) -> tuple[Any, Any]:
    from solver.data import read_results
    from solver.study import load_study

    study = load_study(args.study)
    return study, read_results(args.results, study)


def _curvature(args: argparse.Namespace) -> int:
    from solver.design.curvature import curvature_test

    study, table = _load(args)
    tests = [
        curvature_test(table.coded, table.responses[r.name], blocks=table.blocks,
                       response=r.name)
        for r in study.responses
    ]
    if args.json:
        _print_json({"study": study.name, "curvature": [t.to_dict() for t in tests]})
        return 0
    print(f"{'response':<20} {'ybar_F':>10} {'ybar_C':>10} {'SS':>10} {'F':>9} {'df_pe':>5} "
          f"{'p':>8}")
    for t in tests:
        print(f"{t.response:<20} {t.mean_factorial:>10.4f} {t.mean_center:>10.4f} "
              f"{t.sum_sq:>10.4g} {t.f:>9.4g} {t.pure_error_df:>5d} {t.p:>8.4f}"
              f"{'  curvature' if t.significant() else ''}")
    return 0


def _augment(args: argparse.Namespace) -> int:
    from solver.design.ccd_completion import complete_to_ccd
    from solver.design.d_optimal import d_optimal_augment
    from solver.design.foldover import fold_over
    from solver.design.runsheet import runsheet_columns

    study, table = _load(args)
    if args.to == "ccd":
        aug = complete_to_ccd(study, table, alpha=_alpha_arg(args.alpha),
                              axial_center_points=args.axial_center_points)
    elif args.to == "foldover":
        aug = fold_over(study, table, factor=args.factor)
    else:
        if args.runs is None:
            raise InputError("d-optimal augmentation needs the number of new runs",
                             field="--runs")
        aug = d_optimal_augment(study, table, runs=args.runs, model=args.model, seed=args.seed)
    rows = aug.rows(table, args.seed)
    if args.out:
        cols = runsheet_columns(aug.study)
        with args.out.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=cols)
            writer.writeheader()
            writer.writerows(rows)
    if args.study_out:
        doc = aug.study.model_dump(mode="json", exclude_unset=True)
        args.study_out.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    if args.json:
        _print_json({"study": study.name, "augmentation": aug.to_dict()})
        return 0
    for note in aug.notes:
        print(note)
    q0, q1 = aug.quality_before, aug.quality_after
    before = "n/a" if q0 is None else f"{q0.d_efficiency:.1f} %"
    print(f"{aug.model} model: D-efficiency {before} -> {q1.d_efficiency:.1f} %, "
          f"G-efficiency {_pct(q1.g_efficiency)}, runs {len(aug.existing)} -> {q1.n_runs}")
    for w in q1.warnings:
        print(f"warning: {w}")
    if args.out:
        print(f"wrote {len(rows)} runs ({len(aug.added)} new) to {args.out}")
    return 0


def _pct(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.1f} %"


def _alpha_arg(text: str) -> str | float:
    try:
        value = float(text)
    except ValueError:
        return text
    if not 0 < value <= 10:
        raise InputError(f"alpha must be in (0, 10], got {text}", field="--alpha")
    return value


def _best_on_path(path: Path, study: Any, response: str, ascent: bool) -> dict[str, float]:
    from solver.data.results import parse_number

    if not path.is_file():
        raise InputError(f"no such file: {path}", field="--path-results")
    with path.open(newline="", encoding="utf-8-sig") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
        header = list(reader.fieldnames or [])
    resp = next(r for r in study.responses if r.name == response)
    needed = [f.results_column for f in study.factors] + [resp.results_column]
    absent = [c for c in needed if c not in header]
    if absent:
        raise InputError(f"missing column(s) {absent}", field="--path-results")
    best: tuple[float, dict[str, float]] | None = None
    for i, row in enumerate(rows):
        y = parse_number(row[resp.results_column], i + 2, resp.results_column,
                         allow_missing=True)
        if y != y:  # NaN: not run yet
            continue
        point = {f.name: parse_number(row[f.results_column], i + 2, f.results_column,
                                      allow_missing=False) for f in study.factors}
        score = y if ascent else -y
        if best is None or score > best[0]:
            best = (score, point)
    if best is None:
        raise InputError("no run along the path has a value", field="--path-results")
    return best[1]


def _steepest(args: argparse.Namespace) -> int:
    from solver.design.steepest import new_box, steepest_path

    study, table = _load(args)
    path = steepest_path(study, table, response=args.response, step=args.step,
                         steps=args.steps)
    doc: dict[str, Any] = {"study": study.name, **path.to_dict()}
    centre: dict[str, float] | None = None
    if args.path_results and args.centre_at is not None:
        raise InputError("give --path-results or --centre-at, not both", field="--centre-at")
    if args.path_results:
        centre = _best_on_path(args.path_results, study, path.response, path.ascent)
    elif args.centre_at is not None:
        if not 0 <= args.centre_at < len(path.actual):
            raise InputError(f"the path has steps 0 to {len(path.actual) - 1}",
                             field="--centre-at")
        centre = dict(zip(path.factors, path.actual[args.centre_at].tolist(), strict=True))
    if centre is not None:
        box = new_box(study, centre)
        doc["new_box"] = {"centre": centre, "factors": box["factors"]}
        if args.study_out:
            args.study_out.write_text(yaml.safe_dump(box, sort_keys=False), encoding="utf-8")
    elif args.study_out:
        raise InputError("--study-out needs --path-results or --centre-at",
                         field="--study-out")
    if args.json:
        _print_json(doc)
        return 0
    kind = "ascent" if path.ascent else "descent"
    print(f"steepest {kind} for {path.response}; step in coded units: "
          + ", ".join(f"{n} {v:+.4g}" for n, v in zip(path.factors, path.step_coded,
                                                       strict=True)))
    print("step  " + "  ".join(f"{n:>14}" for n in path.factors) + f"  {'predicted':>10}")
    for i, (a, p) in enumerate(zip(path.actual, path.predicted, strict=True)):
        print(f"{i:>4}  " + "  ".join(f"{v:>14.6g}" for v in a) + f"  {p:>10.4f}")
    if centre is not None:
        print("new box: " + ", ".join(f"{f['name']} {f['low']:.6g}..{f['high']:.6g}"
                                      for f in doc["new_box"]["factors"]))
    return 0
