"""The JSON contract of docs/contract.md: every documented key is present, for both
optimisers, and the document is strict JSON (no NaN)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from solver import pipeline
from solver.data import read_results
from solver.study import load_study, study_from_mapping

RESPONSE_KEYS = {
    "response",
    "unit",
    "n_runs",
    "missing_runs",
    "model",
    "fit_summary",
    "anova",
    "fit",
    "coefficients",
    "equation_coded",
    "equation_actual",
    "coefficients_actual",
    "lack_of_fit",
    "diagnostics",
    "diagnostics_limits",
    "boxcox",
    "canonical",
    "warnings",
    "block_effects",
}
MODEL_KEYS = {
    "order",
    "terms",
    "aliased_terms",
    "transform",
    "lambda",
    "shift",
    "reduction",
    "removed_terms",
}
FIT_KEYS = {
    "std_dev",
    "mean",
    "cv_pct",
    "r2",
    "adj_r2",
    "pred_r2",
    "press",
    "adeq_precision",
    "neg2_log_likelihood",
    "aicc",
    "bic",
    "r2_blocks_in_model",
}
ROW_KEYS = {"source", "sum_sq", "df", "mean_sq", "f", "p"}
COEF_KEYS = {"term", "estimate", "se", "ci_low", "ci_high", "vif"}
DIAG_KEYS = {
    "run",
    "actual",
    "predicted",
    "residual",
    "leverage",
    "studentized_internal",
    "studentized_external",
    "cooks_distance",
    "dffits",
    "dfbetas",
    "flags",
}
PRED_KEYS = {"value", "pi_low", "pi_high", "ci_low", "ci_high", "desirability"}
CANON_KEYS = {
    "stationary_coded",
    "stationary_actual",
    "predicted",
    "eigenvalues",
    "eigenvectors",
    "nature",
    "ridge",
    "inside_region",
}


def _document(study_path: Path, results_path: Path, method: str) -> dict[str, Any]:
    study = load_study(study_path)
    if method != study.optimizer.method:
        doc = study.model_dump(mode="json")
        doc["optimizer"].update(method=method, population=24, generations=15)
        study = study_from_mapping(doc)
    table = read_results(results_path, study)
    out = pipeline.analyze_and_optimize(study, table)
    # strict JSON: a NaN would make allow_nan=False raise
    result: dict[str, Any] = json.loads(json.dumps(out, allow_nan=False))
    return result


def _check_solution(sol: dict[str, Any], responses: set[str]) -> None:
    assert {"factors", "factors_coded", "predictions", "desirability"} <= set(sol)
    assert set(sol["predictions"]) == responses
    for pred in sol["predictions"].values():
        assert set(pred) >= PRED_KEYS


@pytest.mark.parametrize("method", ["desirability", "nsga2"])
def test_every_documented_key_is_present(
    reference_study_path: Path, reference_results_path: Path, method: str
) -> None:
    doc = _document(reference_study_path, reference_results_path, method)
    assert doc["schema"] == "demdoe.analysis/1"
    assert doc["study"] == "reference-stubble-chopper"
    assert set(doc["responses"]) == {"chopping_rate", "throwing_cv"}
    for r in doc["responses"].values():
        assert set(r) >= RESPONSE_KEYS
        assert set(r["model"]) >= MODEL_KEYS
        assert set(r["fit"]) >= FIT_KEYS
        assert {"sequential", "lack_of_fit", "model_summary", "suggested"} <= set(r["fit_summary"])
        for row in r["anova"]:
            assert set(row) >= ROW_KEYS
        for row in r["coefficients"]:
            assert set(row) >= COEF_KEYS
        for row in r["diagnostics"]:
            assert set(row) >= DIAG_KEYS
        assert set(r["canonical"]) >= CANON_KEYS
        for w in r["warnings"]:
            assert {"code", "message"} <= set(w)
    assert doc["method"] == method
    _check_solution(doc["optimum"], set(doc["responses"]))
    for sol in doc["solutions"]:
        _check_solution(sol, set(doc["responses"]))
    if method == "nsga2":
        assert doc["compromise_rule"] == "pseudo_weights"
        assert len(doc["pareto"]) > 1
        for p in doc["pareto"]:
            assert {"factors", "factors_coded", "predictions"} <= set(p)
    else:
        assert "pareto" not in doc
