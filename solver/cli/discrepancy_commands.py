"""``demdoe discrepancy``: does the simulation agree with measurement, and if not, what is it
missing? (solver/discrepancy, docs/discrepancy.md)"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from solver.discrepancy.search import DEFAULT_SEARCH, SEARCHES
from solver.errors import InputError

NAMES = ("discrepancy",)


def register(sub: argparse._SubParsersAction[Any]) -> None:
    p = sub.add_parser("discrepancy",
                       help="compare simulation with measured data, name the missing effect")
    p.add_argument("study", type=Path)
    p.add_argument("--measured", type=Path, required=True,
                   help="measured CSV: factor and response names, optional trial/replicate")
    p.add_argument("--results", type=Path,
                   help="the study's simulated results CSV: detection against their fitted "
                   "surface too (alone, when the study has no simulator)")
    p.add_argument("--effects", help="candidate effects, comma-separated (default: all)")
    p.add_argument("--noise", help="stated measurement SD per response: NAME=SD,...")
    p.add_argument("--fidelity", help="DEM fidelity preset for the simulations")
    p.add_argument("--seeds", type=int, default=2, help="seeds per simulated setting")
    p.add_argument("--holdout", type=int,
                   help="measured settings held out of naming and calibration "
                   "(default: a third when there are six or more)")
    p.add_argument("--calibration", choices=SEARCHES, default=DEFAULT_SEARCH,
                   help="step 3's strength search: batched = a grid then its parabola's "
                   "vertex (two rounds of simulations), brent = a bounded Brent search, one "
                   "simulation a step (default: %(default)s)")
    p.add_argument("--jobs", type=int, default=1, help="parallel simulations")
    p.add_argument("--out", type=Path, required=True, help="directory for the results")
    p.add_argument("--json", action="store_true", help="print demdoe.discrepancy/1 JSON")
    p.add_argument("--report", type=Path, help="also write the HTML report section")
    p.set_defaults(handler=_discrepancy)


def parse_noise(text: str | None) -> dict[str, float] | None:
    if not text:
        return None
    out: dict[str, float] = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        try:
            if not sep:
                raise ValueError
            out[name.strip()] = float(value)
        except ValueError:
            raise InputError(f"expected RESPONSE=SD, got {item!r}", field="--noise") from None
    return out


def cli_field(field: str | None) -> str | None:
    """The core's field names (``effects``, ``noise.R1``) as the options that set them."""
    if not field or field.startswith(("measured", "simulation", "results", "--")):
        return field
    head, _, rest = field.partition(".")
    return f"--{head} {rest}".strip()


def _discrepancy(args: argparse.Namespace) -> int:
    from solver.data.results import read_results
    from solver.discrepancy import Options, investigate, read_measured
    from solver.discrepancy.noise import measurement_noise
    from solver.discrepancy.simulators import effect_simulator
    from solver.discrepancy.surface import detect_against_results, detect_only
    from solver.study import load_study

    study = load_study(args.study)
    effects = [e.strip() for e in args.effects.split(",")] if args.effects else None
    out: Path = args.out
    options = Options(effects=effects, seeds=args.seeds, holdout=args.holdout,
                      noise=parse_noise(args.noise), calibration=args.calibration)
    try:
        measured = read_measured(args.measured, study)
        table = read_results(args.results, study) if args.results else None
        try:
            sim = effect_simulator(study, fidelity=args.fidelity, jobs=args.jobs,
                                   work=out / "runs")
        except InputError as err:
            if table is None or not (err.field or "").startswith("simulation"):
                raise
            sim = None  # nothing to switch effects in: step 1 against the results
        if sim is None:
            assert table is not None
            doc = detect_only(study, measured, table,
                              measurement_noise(measured, options.noise))
        else:
            doc = investigate(study, measured, sim, options)
        if table is not None and sim is not None:
            doc["detected_vs_results"] = detect_against_results(
                study, measured, table, measurement_noise(measured, options.noise))
    except InputError as err:
        err.field = cli_field(err.field)
        raise
    out.mkdir(parents=True, exist_ok=True)
    (out / "discrepancy.json").write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n",
                                          encoding="utf-8")
    if args.report:
        from solver.report.discrepancy_section import discrepancy_report_html

        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(discrepancy_report_html(study, doc), encoding="utf-8")
        sys.stderr.write(f"wrote report {args.report}\n")
    if args.json:
        json.dump(doc, sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(summary_text(doc))
    return 0


def summary_text(doc: dict[str, Any]) -> str:
    """The investigation in a few lines for the terminal."""
    lines = []
    for name, d in doc["detected"].items():
        trend = (d.get("trend") or {}).get("text", "no trend (too few settings)")
        lines.append(f"{name}: p {d['p']:.3g}, RMS residual {d['magnitude']:.3g}; {trend}")
    what = doc["effect"] or ", ".join(doc.get("ambiguous_between") or []) or "-"
    lines.append(f"verdict: {doc['verdict']} ({doc['reason']}): {what}")
    for c in doc["candidates"][:3]:
        lines.append(f"  {c['name']:28s} delta BIC {c['delta_bic']:8.2f}  weight "
                     f"{c['weight']:.3f}")
    if doc.get("discriminating_experiment"):
        exp = doc["discriminating_experiment"]
        lines.append(f"discriminating experiment: {exp['settings']} "
                     f"({exp['separation_sd']:.2g} noise SDs)")
    for k, v in doc["calibrated"].items():
        lines.append(f"calibrated {k} = {v:.4g}")
    for name, b in doc["gap_before"].items():
        a = (doc.get("gap_after") or {}).get(name)
        after = f" -> {a['rmse']:.3g} +- {a['rmse_se']:.2g}" if a else ""
        lines.append(f"gap {name} ({doc['gap_on']}): RMSE {b['rmse']:.3g} +- "
                     f"{b['rmse_se']:.2g}{after}")
    return "\n".join(lines)
