"""The report's opening: what was studied, with which design, when, by which version.

A report outlives the study file it came from (it is mailed, printed, archived), so it
restates the factors with their ranges and units, the responses with their goals, and the
design, as Design-Expert's Design Summary does.
"""

from __future__ import annotations

import statistics
from collections.abc import Mapping
from datetime import datetime
from typing import Any

from solver import __version__
from solver.report import markup
from solver.report.access import get_mapping, get_number, get_rows, get_text, mapping
from solver.report.formatting import fmt_actual, fmt_num
from solver.report.markup import num_cell, text_cell
from solver.study.schema import DesignType, Study

DESIGN_NAMES = {
    DesignType.central_composite: "Central composite",
    DesignType.box_behnken: "Box-Behnken",
    DesignType.full_factorial: "Full factorial",
    DesignType.none: "none declared (the runs as the results table gives them)",
}


def header(study: Study, generated: datetime) -> str:
    desc = study.description.strip()
    meta = (f"Generated {generated.strftime('%Y-%m-%d %H:%M %Z').strip()} by demdoe "
            f"{__version__}.")
    return (
        f"<header>{markup.heading(1, study.name)}"
        f"{markup.para(desc, 'description') if desc else ''}"
        f"{markup.para(meta, 'meta')}</header>"
    )


def design_summary(study: Study, analysis: Mapping[str, Any]) -> str:
    return markup.section("design", "Design summary", [
        markup.para(design_line(study, analysis)),
        factors_table(study),
        responses_table(study, analysis),
    ])


def _runs(analysis: Mapping[str, Any]) -> int | None:
    counts = []
    for doc in _response_docs(analysis).values():
        n = get_number(mapping(doc), "n_runs")
        if n is not None:
            counts.append(int(n))
    return max(counts) if counts else None


def _response_docs(analysis: Mapping[str, Any]) -> Mapping[str, Any]:
    return get_mapping(analysis, "responses") or {}


def design_line(study: Study, analysis: Mapping[str, Any]) -> str:
    d = study.design
    bits = [f"Design: {DESIGN_NAMES.get(d.type, str(d.type.value))}"]
    if d.type is DesignType.central_composite:
        alpha = d.alpha if isinstance(d.alpha, float) else d.alpha.value
        bits.append(f"{d.placement.value.replace('_', '-')}, alpha {alpha}")
    if d.type is DesignType.full_factorial:
        bits.append(f"{d.levels} levels")
    bits.append(f"{len(study.factors)} factors")
    runs = _runs(analysis)
    if runs is not None:
        bits.append(f"{runs} runs analysed")
    if d.center_points is not None:
        bits.append(f"{d.center_points} centre points")
    if d.blocks > 1:
        bits.append(f"{d.blocks} blocks")
    if d.replicates > 1:
        bits.append(f"{d.replicates} replicates")
    if d.is_standard:
        bits.append(f"randomised run order (seed {d.seed})" if d.randomize
                    else "standard run order")
    return ", ".join(bits) + "."


def factors_table(study: Study) -> str:
    body = [
        [text_cell(sym), text_cell(f.name), text_cell(f.unit), num_cell(fmt_actual(f.low)),
         num_cell(fmt_actual(f.high)), num_cell(fmt_actual(f.center))]
        for f, sym in zip(study.factors, study.symbols(), strict=True)
    ]
    return markup.table(
        ("Factor", "Name", "Units", "Low (-1)", "High (+1)", "Centre (0)"), body,
        caption="Factors",
    )


def responses_table(study: Study, analysis: Mapping[str, Any]) -> str:
    docs = _response_docs(analysis)
    body = []
    for n, r in enumerate(study.responses, start=1):
        doc = mapping(docs.get(r.name))
        actual = [v for v in (get_number(row, "actual") for row in get_rows(doc, "diagnostics"))
                  if v is not None]
        model = get_mapping(doc, "model")
        lo, hi = (min(actual), max(actual)) if actual else (None, None)
        ratio = hi / lo if lo is not None and hi is not None and lo > 0 else None
        body.append([
            text_cell(f"R{n}"), text_cell(r.name), text_cell(r.unit),
            text_cell(r.goal.value.replace("_", " ")),
            num_cell(fmt_actual(get_number(doc, "n_runs"))),
            num_cell(fmt_num(lo)), num_cell(fmt_num(hi)),
            num_cell(fmt_num(statistics.fmean(actual) if actual else None)),
            num_cell(fmt_num(statistics.stdev(actual) if len(actual) > 1 else None)),
            num_cell(fmt_num(ratio)),
            text_cell(get_text(model, "transform") or ""),
            text_cell(get_text(model, "order") or ""),
        ])
    return markup.table(
        ("Response", "Name", "Units", "Goal", "Observations", "Minimum", "Maximum", "Mean",
         "Std. Dev.", "Ratio", "Transform", "Model"), body, caption="Responses",
    )
