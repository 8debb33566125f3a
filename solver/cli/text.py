"""Plain-text rendering of the JSON contract, laid out as Design-Expert prints its tables."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any


def _fmt(v: Any, digits: int = 4) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else ""
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return ""
        if v != 0 and (abs(v) >= 1e6 or abs(v) < 1e-3):
            return f"{v:.{digits}e}"
        return f"{v:.{digits}f}"
    return str(v)


def _p(v: Any) -> str:
    if v is None:
        return ""
    return "< 0.0001" if v < 1e-4 else f"{v:.4f}"


def table(rows: Sequence[dict[str, Any]], columns: Sequence[tuple[str, str]]) -> str:
    """Rows of dicts as an aligned text table; ``columns`` are (key, heading)."""
    cells = [[h for _, h in columns]]
    for row in rows:
        cells.append([_p(row.get(k)) if k == "p" else _fmt(row.get(k)) for k, _ in columns])
    widths = [max(len(r[i]) for r in cells) for i in range(len(columns))]
    lines = []
    for n, r in enumerate(cells):
        lines.append(
            "  ".join(
                c.ljust(w) if i == 0 else c.rjust(w)
                for i, (c, w) in enumerate(zip(r, widths, strict=True))
            )
        )
        if n == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


_ANOVA_COLS = (
    ("source", "Source"),
    ("sum_sq", "Sum of Squares"),
    ("df", "df"),
    ("mean_sq", "Mean Square"),
    ("f", "F-value"),
    ("p", "p-value"),
)


def response_text(name: str, r: dict[str, Any]) -> str:
    missing = ", ".join(map(str, r.get("missing_runs") or [])) or "none"
    out = [
        f"== Response {name} ({r.get('unit') or '-'}) ==",
        f"runs used: {r.get('n_runs')}; missing: {missing}",
    ]
    model = r.get("model") or {}
    out.append(
        f"model: {model.get('order')} ({', '.join(model.get('terms') or [])}); "
        f"transform: {model.get('transform')}"
    )
    fs = r.get("fit_summary") or {}
    if fs.get("sequential"):
        out += [
            "",
            "Sequential model sum of squares",
            table(fs["sequential"], (*_ANOVA_COLS, ("aliased", "Aliased"))),
        ]
    if fs.get("model_summary"):
        out += [
            "",
            "Model summary statistics",
            table(
                fs["model_summary"],
                (
                    ("source", "Source"),
                    ("std_dev", "Std. Dev."),
                    ("r2", "R²"),
                    ("adj_r2", "Adjusted R²"),
                    ("pred_r2", "Predicted R²"),
                    ("press", "PRESS"),
                    ("aliased", "Aliased"),
                ),
            ),
        ]
    if fs.get("suggested"):
        out.append(f"suggested model: {fs['suggested']}")
    out += ["", "ANOVA (Type III partial sum of squares)", table(r.get("anova") or [], _ANOVA_COLS)]
    fit = r.get("fit") or {}
    out += [
        "",
        "  ".join(
            f"{k}={_fmt(fit.get(k))}"
            for k in (
                "std_dev",
                "mean",
                "cv_pct",
                "r2",
                "adj_r2",
                "pred_r2",
                "press",
                "adeq_precision",
            )
        ),
    ]
    out += [
        "",
        "Coefficients (coded)",
        table(
            r.get("coefficients") or [],
            (
                ("term", "Factor"),
                ("estimate", "Estimate"),
                ("se", "Std Error"),
                ("ci_low", "95% CI Low"),
                ("ci_high", "95% CI High"),
                ("vif", "VIF"),
            ),
        ),
    ]
    out += ["", f"coded:  {r.get('equation_coded', '')}", f"actual: {r.get('equation_actual', '')}"]
    blocks = r.get("block_effects") or []
    if blocks:
        shifts = ", ".join(f"{b['block']} {_fmt(b['effect'])}" for b in blocks)
        out.append(f"block effects (shift from the average block): {shifts}")
        out.append(f"r2 with blocks counted as explained: {_fmt(fit.get('r2_blocks_in_model'))}")
    for w in r.get("warnings") or []:
        out.append(f"warning [{w.get('code')}]: {w.get('message')}")
    return "\n".join(out)


def analysis_text(doc: dict[str, Any]) -> str:
    return "\n\n".join(response_text(n, r) for n, r in (doc.get("responses") or {}).items())


def optimum_text(opt: dict[str, Any], study: Any) -> str:
    units = {f.name: f.unit for f in study.factors}
    o = opt.get("optimum") or {}
    lines = ["", f"== Optimum ({opt.get('method')}) =="]
    for name, v in (o.get("factors") or {}).items():
        lines.append(f"{name} = {_fmt(v)} {units.get(name, '')}")
    for name, pred in (o.get("predictions") or {}).items():
        lines.append(
            f"{name}: {_fmt(pred.get('value'))}  95% PI [{_fmt(pred.get('pi_low'))}, "
            f"{_fmt(pred.get('pi_high'))}]  d={_fmt(pred.get('desirability'))}"
        )
    if o.get("desirability") is not None:
        lines.append(f"overall desirability D = {_fmt(o['desirability'])}")
    return "\n".join(lines)


def confirmation_text(doc: dict[str, Any]) -> str:
    lines = []
    for name, r in (doc.get("responses") or {}).items():
        line = (
            f"{name}: predicted {_fmt(r.get('value'))}, mean of {doc.get('m')} run(s) "
            f"expected in [{_fmt(r.get('pi_low'))}, {_fmt(r.get('pi_high'))}]"
        )
        if r.get("measured_mean") is not None:
            verdict = "inside" if r.get("inside") else "OUTSIDE"
            line += f"; measured mean {_fmt(r.get('measured_mean'))}: {verdict}"
        lines.append(line)
    return "\n".join(lines)
