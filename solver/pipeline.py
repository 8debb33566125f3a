"""From a study and its results to the analysis and the optimum: the one path every front
end (CLI, worker, report) takes, so they cannot disagree on what "the analysis" is.

Every matrix here is tiny (tens of runs, tens of terms), so BLAS threads only contend with
each other and with simulations on the same cores: on this project's 2-core machines a
threaded BLAS made the optimiser 4-5x slower. Each entry point therefore runs with one BLAS
thread.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Any, ParamSpec, TypeVar

import numpy as np
from threadpoolctl import threadpool_limits

from solver.data.results import ResultsTable
from solver.rsm import StudyAnalysis, analyze_study
from solver.study.schema import Study

SCHEMA_VERSION = "demdoe.analysis/1"

_P = ParamSpec("_P")
_R = TypeVar("_R")


def _single_blas_thread(fn: Callable[_P, _R]) -> Callable[_P, _R]:
    @wraps(fn)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        with threadpool_limits(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return wrapper


@_single_blas_thread
def analyze(study: Study, table: ResultsTable) -> StudyAnalysis:
    """Fit every response of the study (model choice, ANOVA, diagnostics)."""
    return analyze_study(study, table)


def observed_ranges(study: Study, table: ResultsTable) -> dict[str, tuple[float, float]]:
    """Each response's observed min and max: the default desirability limits."""
    out = {}
    for r in study.responses:
        y = table.responses[r.name]
        y = y[~np.isnan(y)]
        out[r.name] = (float(y.min()), float(y.max())) if y.size else (float("nan"),) * 2
    return out


@_single_blas_thread
def optimize(study: Study, table: ResultsTable, analysis: StudyAnalysis) -> dict[str, Any]:
    """Optimise the fitted models with the study's optimiser; the JSON of the result."""
    from solver.optimize import optimize_study  # local: scipy.optimize, pymoo (start-up)

    result = optimize_study(
        study,
        analysis.models(),
        observed_ranges(study, table),
        design_points=table.coded,
    )
    return result.to_dict()


def analysis_document(study: Study, analysis: StudyAnalysis) -> dict[str, Any]:
    """The JSON contract of ``demdoe analyze --json`` (docs/contract.md)."""
    return {"schema": SCHEMA_VERSION, **analysis.to_dict()}


def analyze_and_optimize(study: Study, table: ResultsTable) -> dict[str, Any]:
    """The JSON contract of ``demdoe optimize --json``: the analysis plus the optimum."""
    analysis = analyze(study, table)
    return {**analysis_document(study, analysis), **optimize(study, table, analysis)}


def write_report(
    path: Path,
    study: Study,
    table: ResultsTable,
    analysis: StudyAnalysis,
    doc: dict[str, Any],
    optimum: dict[str, Any] | None,
    *,
    discrepancy: dict[str, Any] | None = None,
) -> Path:
    """The HTML report of an analysis, with the overall desirability's maps: the one report
    the CLI, the workers (the service's report) and the API's users all get; ``discrepancy``
    (a ``demdoe.discrepancy/1`` document) adds its section."""
    from solver.optimize.desirability import overall_desirability_function
    from solver.report import render_report

    models = {m.name: m for m in analysis.models()}
    desirability = overall_desirability_function(
        study, analysis.models(), observed_ranges(study, table)
    )
    return render_report(study, doc, models, optimum, path, desirability=desirability,
                         discrepancy=discrepancy)
