"""From a study and its results to the full response-surface analysis of each response.

The order of decisions is Design-Expert's: transform (explicit, or Box-Cox's recommendation
when ``transform: auto``), then the model order (the fit summary's suggestion when
``order: auto``), then the optional backward reduction, then everything reported about the
final model. Runs without a value are left out and named; the fit goes ahead as long as the
model is estimable, and fewer runs than coefficients is a :class:`ModelError`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from solver.data.results import ResultsTable
from solver.design.coding import to_actual
from solver.errors import DemdoeError, InputError, ModelError
from solver.rsm.anova import AnovaRow, FitStatistics, anova_rows, fit_statistics
from solver.rsm.boxcox import BoxCox, box_cox
from solver.rsm.canonical import Canonical, canonical_analysis
from solver.rsm.coefficients import CoefficientRow, coefficient_table
from solver.rsm.diagnostics import Diagnostics, diagnostics
from solver.rsm.equation import Polynomial, format_equation, monomial_label, to_actual_units
from solver.rsm.fit import TermFit, design_matrix, fit_terms
from solver.rsm.fit_summary import FitSummary, fit_summary
from solver.rsm.jsonable import num, plain, rows_as_dicts
from solver.rsm.linalg import independent_columns
from solver.rsm.model import FittedModel
from solver.rsm.notices import AnalysisWarning, model_warnings
from solver.rsm.pure_error import LackOfFit, PureError, lack_of_fit, pure_error
from solver.rsm.reduction import backward_reduce
from solver.rsm.terms import Term, model_terms, term_label
from solver.rsm.transform import ResponseTransform, positive_shift
from solver.study.schema import DesignType, Reduction, Study, Transform


@dataclass(frozen=True)
class BlockEffect:
    """A block's shift from the average block (effect coding: the shifts sum to zero)."""

    block: str  # the results table's label
    effect: float  # fitted scale
    runs: int


def block_effects(fit: TermFit, label: Callable[[int], str]) -> list[BlockEffect]:
    """Every block's effect, the last one's being minus the sum of the others'."""
    nb = fit.n_block_cols
    if nb == 0 or fit.blocks is None:
        return []
    first = [float(v) for v in fit.ls.coef[1:1 + nb]]
    effects = [*first, -sum(first)]
    return [BlockEffect(label(lev), e, int(np.sum(fit.blocks == lev)))
            for lev, e in zip(fit.block_levels, effects, strict=True)]


@dataclass(frozen=True)
class ResponseAnalysis:
    response: str
    unit: str
    run_ids: list[str]  # runs used in the fit
    missing_runs: list[str]
    order: str
    reduction: str
    removed_terms: tuple[Term, ...]
    model: FittedModel
    fit_summary: FitSummary
    anova: list[AnovaRow]
    statistics: FitStatistics
    coefficients: list[CoefficientRow]
    coded_polynomial: Polynomial
    actual_polynomial: Polynomial
    equation_coded: str
    equation_actual: str
    factor_names: tuple[str, ...]
    lack_of_fit: LackOfFit | None
    diagnostics: Diagnostics
    boxcox: BoxCox | None
    canonical: Canonical | None
    canonical_actual: NDArray[np.float64] | None
    warnings: list[AnalysisWarning] = field(default_factory=list)
    block_effects: list[BlockEffect] = field(default_factory=list)

    @property
    def n_runs(self) -> int:
        return len(self.run_ids)

    def evaluate_actual(self, x_actual: ArrayLike) -> NDArray[np.float64]:
        """The actual-unit equation evaluated and back-transformed: the response's units."""
        return self.model.transform.inverse(self.actual_polynomial.evaluate(x_actual))

    def to_dict(self) -> dict[str, Any]:
        symbols = self.model.symbols
        lof = self.lack_of_fit
        return {
            "response": self.response,
            "unit": self.unit,
            "n_runs": self.n_runs,
            "missing_runs": list(self.missing_runs),
            "model": {
                "order": self.order,
                "terms": [term_label(t, symbols) for t in self.model.terms],
                "aliased_terms": [term_label(t, symbols) for t in self.model.fit.aliased],
                "transform": self.model.transform.kind,
                "lambda": num(self.model.transform.lam),
                "shift": num(self.model.transform.shift),
                "reduction": self.reduction,
                "removed_terms": [term_label(t, symbols) for t in self.removed_terms],
            },
            "fit_summary": self.fit_summary.as_dict(),
            "anova": rows_as_dicts(self.anova),
            "fit": plain(self.statistics),
            "coefficients": rows_as_dicts(self.coefficients),
            "equation_coded": self.equation_coded,
            "equation_actual": self.equation_actual,
            "coefficients_actual": [
                {"term": monomial_label(t, self.factor_names), "estimate": num(c)}
                for t, c in zip(self.actual_polynomial.terms, self.actual_polynomial.coefficients,
                                strict=True)
            ],
            "lack_of_fit": None if lof is None else {
                "sum_sq": num(lof.sum_sq),
                "df": lof.df,
                "mean_sq": num(lof.mean_sq),
                "f": num(lof.f),
                "p": num(lof.p),
                "pure_error_sum_sq": num(lof.pure_error.sum_sq),
                "pure_error_df": lof.pure_error.df,
            },
            "diagnostics": rows_as_dicts(self.diagnostics.runs),
            "diagnostics_limits": {
                "outlier_t": num(self.diagnostics.outlier_limit),
                "cooks": num(self.diagnostics.cooks_limit),
            },
            "boxcox": None if self.boxcox is None else self.boxcox.as_dict(),
            "canonical": self._canonical_dict(),
            "warnings": [{"code": w.code, "message": w.message} for w in self.warnings],
            "block_effects": rows_as_dicts(self.block_effects) if self.block_effects else None,
        }

    def _canonical_dict(self) -> dict[str, Any] | None:
        c = self.canonical
        if c is None:
            return None
        names = self.factor_names
        xs, xa = c.stationary_coded, self.canonical_actual
        back = self.model.transform.inverse(np.array([c.predicted]))[0]
        return {
            "stationary_coded": None if xs is None else dict(zip(names, plain(xs), strict=True)),
            "stationary_actual": None if xa is None else dict(zip(names, plain(xa), strict=True)),
            "predicted": num(back),
            "predicted_fitted_scale": num(c.predicted),
            "eigenvalues": plain(c.eigenvalues),
            "eigenvectors": plain(c.eigenvectors.T),  # one list per eigenvalue
            "nature": c.nature,
            "ridge": c.ridge,
            "inside_region": c.inside_region,
        }


@dataclass(frozen=True)
class StudyAnalysis:
    study: str
    responses: dict[str, ResponseAnalysis]

    def models(self) -> list[FittedModel]:
        """Fitted models in the study's response order."""
        return [a.model for a in self.responses.values()]

    def to_dict(self) -> dict[str, Any]:
        return {"study": self.study,
                "responses": {k: a.to_dict() for k, a in self.responses.items()}}


def analyze_study(study: Study, table: ResultsTable) -> StudyAnalysis:
    return StudyAnalysis(
        study.name, {r.name: analyze_response(study, table, r.name) for r in study.responses}
    )


@dataclass(frozen=True)
class _Points:
    """Runs (coded) and their block numbers, for asking which terms they can estimate."""

    x: NDArray[np.float64]
    blocks: NDArray[np.int64] | None

    def estimable(self, terms: Sequence[Term]) -> list[Term]:
        levels: tuple[int, ...] = ()
        if self.blocks is not None and len(np.unique(self.blocks)) > 1:
            levels = tuple(int(v) for v in np.unique(self.blocks))
        blocks = self.blocks if levels else None
        keep = independent_columns(design_matrix(self.x, terms, blocks, levels))
        nb = max(len(levels) - 1, 0)
        term_keep = np.concatenate([[True], keep[1 + nb:]])
        return [t for t, k in zip(terms, term_keep, strict=True) if k]


def _declared_points(study: Study) -> _Points | None:
    """The declared design's runs, or None without a standard design (or a buildable one)."""
    from solver.design import build_design  # local: solver.design imports solver.rsm.terms

    if not study.design.is_standard:
        return None
    try:
        d = build_design(study)
    except DemdoeError:
        return None
    return _Points(np.asarray(d.coded, dtype=float), np.asarray(d.block, dtype=np.int64))


@dataclass(frozen=True)
class _Design:
    """What the declared design can estimate, what the table's runs can (every row, with a
    value or not) and what the observed runs can: a term lost between the first two is the
    table not following the design, between the last two it is the missing runs."""

    declared: _Points | None
    table: _Points
    missing: list[str]
    name: str
    design_name: str
    notes: tuple[str, ...]  # the table's disagreements with the declared design

    def check(self, n: int, terms: Sequence[Term], blocks: NDArray[np.int64] | None,
              order: str) -> None:
        """Fewer observed runs than the coefficients the runs can estimate for ``terms``
        is an error; terms the design itself cannot estimate are aliasing, reported later."""
        n_levels = len(np.unique(blocks)) if blocks is not None else 1
        est = len(self.table.estimable(terms))
        if self.declared is not None:
            est = max(est, len(self.declared.estimable(terms)))
        need = est + max(n_levels - 1, 0)
        if n < need:
            gone = self._gone()
            raise ModelError(
                f"{n} run(s) have a value but the {order} model needs at least {need} "
                f"(one per coefficient){gone}",
                field=f"responses.{self.name}",
                hint="complete the missing runs or choose a lower model.order",
            )

    def check_fit(self, fit: TermFit, symbols: Sequence[str], order: str) -> None:
        """A term the table's runs estimate must not be lost to missing runs; a term the
        declared design estimates must not be lost to a table that does not follow it."""
        asked = list(fit.terms) + list(fit.aliased)
        by_table = set(self.table.estimable(asked))
        lost = [t for t in fit.aliased if t in by_table]
        if lost:
            raise ModelError(
                f"without the missing runs the {order} model cannot estimate "
                f"{_labels(lost, symbols)}{self._gone()}",
                field=f"responses.{self.name}",
                hint="complete the missing runs or choose a lower model.order",
            )
        if self.declared is None:
            return
        by_design = set(self.declared.estimable(asked))
        lost = [t for t in fit.aliased if t in by_design]
        if lost:
            why = "; ".join(self.notes) or "its runs are not the design's"
            raise ModelError(
                f"the table's {len(self.table.x)} runs cannot estimate {_labels(lost, symbols)} "
                f"of the {order} model, which the declared {self.design_name} design can: "
                f"{why}",
                field=f"responses.{self.name}",
                hint="run the design's points that are not in the table, correct "
                "design in the study, or choose a lower model.order",
            )

    def _gone(self) -> str:
        m = self.missing
        return f" ({len(m)} run(s) missing: {', '.join(m)})" if m else ""


def _labels(terms: Sequence[Term], symbols: Sequence[str]) -> str:
    return ", ".join(term_label(t, symbols) for t in terms)


def _explicit_transform(kind: Transform, y: NDArray[np.float64]) -> ResponseTransform:
    if kind in (Transform.none, Transform.auto):
        return ResponseTransform()
    return ResponseTransform.named(kind.value, positive_shift(y))


def _try_box_cox(
    x: NDArray[np.float64], y: NDArray[np.float64], terms: Sequence[Term],
    blocks: NDArray[np.int64] | None, current: float, confidence: float,
) -> BoxCox | None:
    """Box-Cox of the raw response; None when the model leaves no residual to judge by."""
    try:
        return box_cox(x, y, terms, blocks, current=current, confidence=confidence)
    except ValueError:
        return None


def analyze_response(study: Study, table: ResultsTable, response_name: str) -> ResponseAnalysis:
    resp = next((r for r in study.responses if r.name == response_name), None)
    if resp is None or response_name not in table.responses:
        raise InputError(
            f"unknown response {response_name!r}",
            field="responses",
            hint=f"one of {[r.name for r in study.responses]}",
        )
    name = response_name
    spec = study.model
    k = len(study.factors)
    symbols = tuple(study.symbols())
    y_all = np.asarray(table.responses[name], dtype=float)
    mask = ~np.isnan(y_all)
    missing = [rid for rid, ok in zip(table.run_ids, mask, strict=True) if not ok]
    run_ids = [rid for rid, ok in zip(table.run_ids, mask, strict=True) if ok]
    x = np.asarray(table.coded, dtype=float)[mask]
    y_raw = y_all[mask]
    blocks = None if table.blocks is None else np.asarray(table.blocks)[mask]
    notes: list[AnalysisWarning] = []
    if missing:
        notes.append(AnalysisWarning(
            "missing_runs",
            f"{name}: {len(missing)} of {len(y_all)} runs have no value (runs "
            f"{', '.join(missing)}); the model is fitted to the other {len(run_ids)}"))
    if len(y_raw) == 0:
        raise ModelError(f"no run has a value for {name}", field=f"responses.{name}",
                         hint="run the design (or fill in the results) first")

    transform = _explicit_transform(spec.transform, y_raw)
    y = transform.forward(y_raw)
    order = spec.order.value
    all_blocks = None if table.blocks is None else np.asarray(table.blocks, dtype=np.int64)
    design = _Design(_declared_points(study), _Points(np.asarray(table.coded, dtype=float),
                                                      all_blocks),
                     missing, name, study.design.type.value, tuple(table.notes))
    notes.extend(AnalysisWarning("design_mismatch", f"{name}: {n}") for n in table.notes)
    if order != "auto":
        design.check(len(y), model_terms(k, order), blocks, order)
    pe = pure_error(x, y, blocks)
    summary = fit_summary(x, y, blocks, pe)
    if order == "auto":
        order = summary.suggested
    terms = model_terms(k, order)
    design.check(len(y), terms, blocks, order)

    if spec.transform is Transform.auto:
        bc = _try_box_cox(x, y_raw, terms, blocks, 1.0, spec.confidence)
        if bc is not None and not bc.recommended.is_identity:
            transform = bc.recommended
            y = transform.forward(y_raw)
            pe = pure_error(x, y, blocks)
            summary = fit_summary(x, y, blocks, pe)
            notes.append(AnalysisWarning(
                "transform_applied",
                f"{name}: Box-Cox recommends {transform.kind} (lambda {transform.lam:g}; "
                f"best {bc.best:.3g}, {spec.confidence:.0%} CI excludes 1); it was applied"))
            if spec.order.value == "auto":
                order = summary.suggested
                terms = model_terms(k, order)
                design.check(len(y), terms, blocks, order)
    if transform.shift:
        notes.append(AnalysisWarning(
            "transform_shift",
            f"{name}: not all values are positive; {transform.shift:.6g} was added before the "
            f"{transform.kind} transform"))
    if spec.order.value != "auto" and summary.suggested != order:
        notes.append(AnalysisWarning(
            "order_not_suggested",
            f"{name}: the fit summary suggests the {summary.suggested} model; "
            f"the study asks for {order}"))

    removed: tuple[Term, ...] = ()
    if spec.reduction is Reduction.none:
        fit = fit_terms(x, y, terms, blocks)
    else:
        red = backward_reduce(x, y, terms, blocks, spec.reduction.value, spec.alpha_out)
        fit, removed = red.fit, red.removed
    design.check_fit(fit, symbols, order)
    if fit.aliased:
        labels = ", ".join(term_label(t, symbols) for t in fit.aliased)
        by = (f"the declared {study.design.type.value} design" if study.design.is_standard
              else "the table's runs")
        notes.append(AnalysisWarning(
            "aliased_terms",
            f"{name}: {by} cannot estimate {labels} separately from the other terms "
            f"(aliased); they were left out of the {order} model"))

    return _report(study, resp.name, resp.unit, run_ids, missing, order, spec.reduction.value,
                   removed, fit, transform, summary, pe, y_raw, blocks, notes, table.block_label)


def _report(
    study: Study, name: str, unit: str, run_ids: list[str], missing: list[str], order: str,
    reduction: str, removed: tuple[Term, ...], fit: TermFit, transform: ResponseTransform,
    summary: FitSummary, pe: PureError, y_raw: NDArray[np.float64],
    blocks: NDArray[np.int64] | None, notes: list[AnalysisWarning],
    block_label: Callable[[int], str],
) -> ResponseAnalysis:
    symbols = tuple(study.symbols())
    names = tuple(f.name for f in study.factors)
    model = FittedModel(name, unit, symbols, fit, transform)
    lof = lack_of_fit(fit, pe)
    table = anova_rows(fit, symbols, lof)
    stats_ = fit_statistics(fit)
    coefs = coefficient_table(fit, symbols, study.model.confidence)
    coded = Polynomial(fit.terms, tuple(float(c) for c in fit.term_coef))
    actual = to_actual_units(coded, [f.center for f in study.factors],
                             [f.half_range for f in study.factors])
    lhs = transform.label(name)
    block_labels = [f"Block {block_label(lev)}" for lev in fit.block_levels[:-1]]
    col_labels = ["Intercept", *block_labels, *[term_label(t, symbols) for t in fit.terms[1:]]]
    diag = diagnostics(fit, run_ids, col_labels)
    bc = _try_box_cox(fit.x_coded, y_raw, fit.terms, blocks, transform.lam, study.model.confidence)
    canon = canonical_analysis(fit.terms, coded.coefficients, fit.k)
    canon_actual = None
    if canon is not None and canon.stationary_coded is not None:
        canon_actual = np.asarray(to_actual(canon.stationary_coded, study.factors), dtype=float)
        canon = replace(canon, inside_region=inside_design_region(study, canon.stationary_coded))
    notes = [*notes, *model_warnings(name, stats_, table, lof, diag, fit.ls.df_resid)]
    if bc is not None and bc.recommended.lam != transform.lam and not bc.contains(transform.lam):
        notes.append(AnalysisWarning(
            "boxcox_recommendation",
            f"{name}: Box-Cox's {bc.ci_method}-interval for lambda "
            f"[{_fmt(bc.ci_low, '-inf')}, {_fmt(bc.ci_high, '+inf')}] excludes the current lambda "
            f"{transform.lam:g}; it recommends {bc.recommended.kind} "
            f"(lambda {bc.recommended.lam:g})"))
    return ResponseAnalysis(
        response=name,
        unit=unit,
        run_ids=run_ids,
        missing_runs=missing,
        order=order,
        reduction=reduction,
        removed_terms=removed,
        model=model,
        fit_summary=summary,
        anova=table,
        statistics=stats_,
        coefficients=coefs,
        coded_polynomial=coded,
        actual_polynomial=actual,
        equation_coded=format_equation(lhs, coded, symbols, sep=""),
        equation_actual=format_equation(lhs, actual, names),
        factor_names=names,
        lack_of_fit=lof,
        diagnostics=diag,
        boxcox=bc,
        canonical=canon,
        canonical_actual=canon_actual,
        warnings=notes,
        block_effects=block_effects(fit, block_label),
    )


def inside_design_region(study: Study, x_coded: NDArray[np.float64]) -> bool:
    """Whether a coded point lies in the region the design explores: the factors' box, and
    for a circumscribed central composite also the reach of its axial points (the sphere or
    cube :func:`solver.design.quality_region` judges the design on), so a stationary point at
    1.5 coded units along an axis of an alpha = 1.68 design counts as inside."""
    x = np.atleast_2d(np.asarray(x_coded, dtype=float))
    if bool(np.all(np.abs(x) <= 1.0 + 1e-9)):
        return True
    if study.design.type is not DesignType.central_composite:
        return False
    from solver.design.quality import in_region, quality_region  # local: design imports rsm

    try:
        region = quality_region(study)
    except DemdoeError:
        return False
    return bool(in_region(x, region)[0])


def _fmt(v: float | None, unbounded: str) -> str:
    return unbounded if v is None else f"{v:.3g}"
