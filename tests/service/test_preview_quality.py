"""POST /studies/preview judges the design before any run, as ``demdoe design --json`` does
(solver/design/quality.py, one judgement for both): the dashboard's New study form shows it
beside the run sheet."""

from __future__ import annotations

from typing import Any

import pytest

from solver.design import build_design, study_design_quality
from solver.study import study_from_mapping
from tests.service.conftest import Service
from tests.service.helpers import surrogate_document


def _preview(svc: Service, doc: dict[str, Any]) -> dict[str, Any]:
    r = svc.client.post("/studies/preview", json=doc, headers=svc.headers("alice"))
    assert r.status_code == 200, r.text
    quality: dict[str, Any] = r.json()["quality"]
    return quality


@pytest.mark.parametrize("order", ["auto", "linear", "2fi"])
def test_preview_judges_the_design_for_the_model_asked(svc: Service, order: str) -> None:
    doc = surrogate_document()
    doc["model"] = {"order": order}
    got = _preview(svc, doc)
    study = study_from_mapping(doc)
    judged, quality = study_design_quality(study, build_design(study).coded)
    assert got == {"model": judged, **quality.to_dict()}  # floats survive JSON exactly
    # an auto order is judged as the largest model the analysis may pick
    assert got["model"] == ("quadratic" if order == "auto" else order)
    assert got["n_runs"] == len(got["leverage"]) == build_design(study).n_runs
    assert 0 < got["d_efficiency"] <= 100 and 0 < got["g_efficiency"] <= 100
    assert got["warnings"] == []


def test_preview_warns_of_a_model_the_design_cannot_estimate(svc: Service) -> None:
    # enough runs for a quadratic, but on two levels a factor's square is the intercept
    doc = surrogate_document()
    doc["design"] = {"type": "full_factorial", "levels": 2, "replicates": 2, "center_points": 0}
    doc["model"] = {"order": "quadratic"}
    got = _preview(svc, doc)
    assert got["n_runs"] == 16 and got["n_terms"] == 10
    assert sorted(got["aliased"]) == ["A^2", "B^2", "C^2"]
    assert got["d_efficiency"] == 0 and got["g_efficiency"] is None
    assert any("aliased terms" in w for w in got["warnings"]), got["warnings"]


def test_a_preview_judged_from_the_region_cache_answers_the_same_bytes(svc: Service) -> None:
    """The region's model matrices are cached between judgements (solver/design/quality.py,
    the preview's CPU under load): a preview judged afresh and the same one judged from the
    cache answer byte for byte alike, for each design type and model order tried; so
    does the preview answered from the kept judgement of its design (``_judged``)."""
    from solver.design.quality import _judged, _region_sample

    docs = []
    for design, order in (({}, "auto"), ({"type": "central_composite"}, "quadratic"),
                          ({"type": "central_composite", "placement": "face_centred"}, "2fi")):
        doc = surrogate_document()
        doc["design"] = {**doc["design"], **design}
        doc["model"] = {"order": order}
        docs.append(doc)
    for doc in docs:
        _region_sample.cache_clear()
        _judged.cache_clear()
        fresh = svc.client.post("/studies/preview", json=doc, headers=svc.headers("alice"))
        assert fresh.status_code == 200, fresh.text
        _judged.cache_clear()
        cached = svc.client.post("/studies/preview", json=doc, headers=svc.headers("alice"))
        assert _region_sample.cache_info().hits == 1
        assert cached.content == fresh.content
        kept = svc.client.post("/studies/preview", json=doc, headers=svc.headers("alice"))
        assert _judged.cache_info().hits == 1
        assert kept.content == fresh.content
