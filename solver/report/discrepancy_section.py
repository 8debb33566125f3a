"""The report's discrepancy section: the five steps of ``demdoe discrepancy`` as tables and
the gap before/after plot, rendered from the ``demdoe.discrepancy/1`` document alone (the
API renders it from stored JSON; nothing is recomputed here)."""

from __future__ import annotations

from collections.abc import Mapping
from datetime import datetime
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from solver import __version__
from solver.report import markup
from solver.report.formatting import fmt_num, fmt_p
from solver.report.header import header
from solver.report.page import contents, page
from solver.report.svg import mpl_text, render
from solver.study.schema import Study

ANCHOR = "discrepancy"
VERDICTS = {
    "named": "named: one explanation is clearly best",
    "ambiguous": "ambiguous: explanations the data cannot tell apart",
    "none": "none: nothing is named",
}
REASONS = {
    "no_disagreement": "simulation and measurement agree within noise",
    "no_candidate_explains": "no candidate explains the disagreement better than no effect",
    "unexplained_residual": "the best candidate leaves a significant residual: the library "
                            "lacks what is missing",
    "indistinguishable": "see the discriminating experiment",
    "clearly_best": "its strength was calibrated and the model re-run",
    "fails_heldout": "it explained the training settings, not the held-out ones",
    "no_simulator": "the study has no simulator to switch effects in; compared with its "
                    "results only",
}


def discrepancy_section(study: Study, doc: Mapping[str, Any]) -> str:
    """The section (an HTML fragment) for the study's report."""
    units = {r.name: r.unit for r in study.responses}
    parts = [_detected(doc, units), _verdict(doc), _candidates(doc), _experiment(doc),
             _calibrated(doc), _gap_table(doc, units), _gap_plots(doc, units)]
    return markup.section(ANCHOR, "Simulation against measurement (discrepancy)", parts)


def discrepancy_report_html(study: Study, doc: Mapping[str, Any],
                            generated: datetime | None = None) -> str:
    """A page holding only the discrepancy section (``demdoe discrepancy --report``)."""
    when = generated or datetime.now().astimezone()
    return page(f"{study.name}: demdoe discrepancy", header(study, when)
                + contents([(ANCHOR, "Simulation against measurement")]),
                [discrepancy_section(study, doc)],
                f"demdoe {__version__}. Residual = measured - simulated; uncertainties are "
                "one standard error.")


def _detected(doc: Mapping[str, Any], units: Mapping[str, str]) -> str:
    rows = []
    for name, d in (doc.get("detected") or {}).items():
        trend = d.get("trend") or {}
        rows.append([name, markup.num_cell(fmt_p(d.get("p")), "sig" if d["p"] < 0.05 else ""),
                     markup.num_cell(f"{fmt_num(d.get('magnitude'))} {units.get(name, '')}"),
                     markup.num_cell(f"{fmt_num(d.get('mean_residual'))} ± "
                                     f"{fmt_num(d.get('mean_residual_se'))}"),
                     markup.num_cell(f"{fmt_num(d.get('noise_sd'))} ({d.get('noise_source')})"),
                     markup.num_cell(fmt_num(d.get("seed_sd"))),
                     trend.get("text") or "too few settings for a trend"])
    return markup.block("1. Detect", [markup.table(
        ["Response", "p", "RMS residual", "Mean residual", "Noise SD", "Seed SD",
         "Trend over the factors"], rows,
        caption="Measured minus simulated at the measured settings")]) or ""


def _verdict(doc: Mapping[str, Any]) -> str:
    verdict = str(doc.get("verdict"))
    text = f"Verdict {VERDICTS.get(verdict, verdict)}"
    if doc.get("effect"):
        text += f": {doc['effect']}"
    if doc.get("ambiguous_between"):
        text += f": {', '.join(doc['ambiguous_between'])}"
    reason = REASONS.get(str(doc.get("reason")), str(doc.get("reason")))
    parts = [markup.para(f"{text} ({reason}).", "verdict")]
    un = doc.get("unexplained")
    if un:
        parts.append(markup.para(
            f"Best candidate {un['best_candidate']} leaves {fmt_num(un['rms_standardised'])} "
            f"noise units RMS (p {fmt_p(un['p_fit'])})."))
    return markup.block("2. Name", parts) or ""


def _candidates(doc: Mapping[str, Any]) -> str | None:
    cands = doc.get("candidates") or []
    if not cands:
        return None
    rows = [[c["name"], c["kind"], _strength(c["strength"]), markup.num_cell(fmt_num(c["score"])),
             markup.num_cell(fmt_num(c["delta_bic"])), markup.num_cell(fmt_num(c["weight"])),
             markup.num_cell(fmt_p(c["p_fit"])), "yes" if c["absorbed_by_existing"] else ""]
            for c in cands[:12]]
    return markup.table(["Candidate", "Kind", "Strength", "BIC", "ΔBIC", "Weight", "p (fit)",
                         "Absorbed by existing"], rows,
                        caption="Candidates, best first (ΔBIC > 6: strong evidence)")


def _strength(value: Any) -> str:
    if isinstance(value, Mapping):
        return ", ".join(f"{k} {fmt_num(v)}" for k, v in value.items())
    return fmt_num(value)


def _experiment(doc: Mapping[str, Any]) -> str | None:
    exp = doc.get("discriminating_experiment")
    if not exp:
        return None
    where = ", ".join(f"{k} = {fmt_num(v)}" for k, v in exp["settings"].items())
    return markup.para(
        f"Discriminating experiment: measure at {where}, where {exp['between'][0]} and "
        f"{exp['between'][1]} differ by {fmt_num(exp['separation_sd'])} noise SDs.")


def _calibrated(doc: Mapping[str, Any]) -> str | None:
    cal = doc.get("calibrated") or {}
    if not cal:
        return None
    rows = [[k, markup.num_cell(fmt_num(v))] for k, v in cal.items()]
    return markup.block("3. Add", [markup.table(["Parameter", "Calibrated value"], rows)])


def _gap_table(doc: Mapping[str, Any], units: Mapping[str, str]) -> str:
    before, after = doc.get("gap_before") or {}, doc.get("gap_after") or {}
    rows = []
    for name, b in before.items():
        a = after.get(name)
        rows.append([name, markup.num_cell(f"{fmt_num(b['rmse'])} ± {fmt_num(b['rmse_se'])}"),
                     markup.num_cell(f"{fmt_num(a['rmse'])} ± {fmt_num(a['rmse_se'])}"
                                     if a else "not re-run"),
                     markup.num_cell(fmt_num(b["noise_floor"])), units.get(name, "")])
    where = "held-out" if doc.get("gap_on") == "heldout" else "training (none held out)"
    return markup.block("4-5. Re-run and the gap", [markup.table(
        ["Response", "RMSE before", "RMSE after", "Noise floor", "Unit"], rows,
        caption=f"Gap on the {where} settings"), _shrink(doc)]) or ""


def _shrink(doc: Mapping[str, Any]) -> str | None:
    """The systematic gap after / before with its interval: the RMSEs hold the noise, which
    no effect removes, so the goal (at most half) is judged on this ratio."""
    g = doc.get("gap_standardised")
    if not g:
        return None
    iv = g.get("shrink_interval") or {}
    high = "unbounded (the gap before is not shown beyond noise)" if iv.get(
        "high") is None else fmt_num(iv["high"])
    ratio = "none (no systematic gap before)" if g.get("shrink") is None else fmt_num(
        g["shrink"])
    return markup.para(
        f"Systematic gap (in noise units) after / before: {ratio}; "
        f"{round(100 * iv.get('level', 0.95))} % interval {fmt_num(iv.get('low', 0.0))} to "
        f"{high}.")


def _gap_plots(doc: Mapping[str, Any], units: Mapping[str, str]) -> str | None:
    before, after = doc.get("gap_before") or {}, doc.get("gap_after") or {}
    figs = []
    for name, b in before.items():
        a = after.get(name)

        def draw(fig: Figure, b: Mapping[str, Any] = b, a: Any = a, name: str = name) -> None:
            ax = fig.add_subplot(1, 1, 1)
            x = np.arange(1, len(b["points"]) + 1)
            ax.axhline(0.0, color="#1d232b", lw=0.8)
            ax.errorbar(x - 0.08, [p["residual"] for p in b["points"]],
                        yerr=[1.96 * p["se"] for p in b["points"]], fmt="o", color="#a4161a",
                        ms=4, capsize=2, label="before")
            if a:
                ax.errorbar(x + 0.08, [p["residual"] for p in a["points"]],
                            yerr=[1.96 * p["se"] for p in a["points"]], fmt="s",
                            color="#0b6b2e", ms=4, capsize=2, label="after")
            ax.set_xticks(x)
            ax.set_xlabel("measured setting")
            ax.set_ylabel(mpl_text(f"measured - simulated {name} [{units.get(name, '')}]"))
            ax.set_title(mpl_text(f"Gap in {name}, 95 % bars"))
            ax.legend(loc="best")

        figs.append(markup.figure(render(f"gap before and after, {name}", draw), "gap",
                                  f"{name}: residual per setting before (red) and after "
                                  "(green) the named effect"))
    return markup.plot_grid(figs)
