"""GET /studies/{id}/measurements/{mid}/confirmation on the real service (workers, Redis,
SQLite and PostgreSQL): a measured data set near the optimum against the models' prediction
intervals, as ``demdoe confirm`` checks one setting."""

from __future__ import annotations

from typing import Any

import pytest
from sqlalchemy import select

from solver import pipeline
from solver.optimize import confirm
from solver.study import study_from_mapping
from store.db import session_scope
from store.results import results_table
from store.tables import Run
from tests.service.conftest import Service
from tests.service.helpers import surrogate_document, wait_for


def _csv(study: Any, rows: list[tuple[dict[str, float], dict[str, float]]]) -> str:
    head = [f.results_column for f in study.factors] + [r.results_column for r in study.responses]
    lines = [",".join(head)]
    for point, values in rows:
        lines.append(",".join([repr(point[f.name]) for f in study.factors]
                              + [repr(values[r.name]) for r in study.responses]))
    return "\n".join(lines) + "\n"


@pytest.mark.timeout(180)
def test_measured_points_against_the_prediction_interval(live: Service) -> None:
    h = live.headers("alice")
    doc = surrogate_document(cost_s=0.02)
    study = study_from_mapping(doc)
    sid = live.client.post("/studies", json=doc, headers=h).json()["id"]
    centre = {f.name: (f.low + f.high) / 2 for f in study.factors}
    early = live.client.post(f"/studies/{sid}/measurements", headers={
        **h, "Content-Type": "text/csv"}, content=_csv(study, [(centre, {
            r.name: 1.0 for r in study.responses})]).encode())
    assert early.status_code == 201, early.text
    wait_for(lambda: live.client.get(f"/studies/{sid}", headers=h).json()["state"] == "done",
             120, "the study and its analysis")
    opt = live.client.get(f"/studies/{sid}/analysis", headers=h).json()["result"]["optimum"]
    at = {k: float(v) for k, v in opt["factors"].items()}
    pred = {k: float(v["value"]) for k, v in opt["predictions"].items()}
    # three runs at the optimum, measured as predicted (give or take); two at the centre,
    # 40 units off in every response: far outside any interval
    rows = [(at, {k: v + d for k, v in pred.items()}) for d in (-0.1, 0.0, 0.1)]
    with session_scope(live.settings.database_url) as s:
        stored = list(s.scalars(select(Run).where(Run.study_id == sid)))
        models = pipeline.analyze(study, results_table(study, stored)).models()
        s.expunge_all()
    far = confirm(study, models, centre, 1)["responses"]
    rows += [(centre, {k: far[k]["value"] + 40.0 + d for k in pred}) for d in (0.0, 1.0)]
    r = live.client.post(f"/studies/{sid}/measurements", headers={
        **h, "Content-Type": "text/csv"}, content=_csv(study, rows).encode())
    assert r.status_code == 201, r.text
    mid = r.json()["id"]

    got = live.client.get(f"/studies/{sid}/measurements/{mid}/confirmation", headers=h)
    assert got.status_code == 200, got.text
    body = got.json()
    assert body["measurement_id"] == mid and body["runs_used"] == 17
    assert body["confidence"] == study.model.confidence
    near, off = body["points"]
    assert (near["m"], len(near["rows"]), off["m"], len(off["rows"])) == (3, 3, 2, 2)
    assert near["point"] == pytest.approx(at) and off["point"] == pytest.approx(centre)
    for name in pred:
        a, b = near["responses"][name], off["responses"][name]
        assert a["inside"] and a["consistent"] and a["measured_n"] == 3
        assert not b["inside"] and not b["consistent"] and b["measured_n"] == 2
        # the solver's own check of each setting (demdoe confirm), on the same fit
        ref = confirm(study, models, at, 3, measured={name: [
            v[name] for p, v in rows[:3]]})["responses"][name]
        for key in ("value", "pi_low", "pi_high", "measured_mean", "measured_pi_low",
                    "measured_pi_high", "p_value"):
            assert a[key] == pytest.approx(ref[key], rel=1e-9), key
        assert a["value"] == pytest.approx(pred[name], rel=1e-6)  # the optimum's prediction
        assert b["measured_mean"] == pytest.approx(far[name]["value"] + 40.5)

    # refused: another owner, an unknown data set, another study's data set
    assert live.client.get(f"/studies/{sid}/measurements/{mid}/confirmation",
                           headers=live.headers("bob")).status_code == 404
    assert live.client.get(f"/studies/{sid}/measurements/{mid + 999}/confirmation",
                           headers=h).status_code == 404
    # a study with no analysis yet (runs of 30 s each): 409 naming its state
    other = live.client.post("/studies", json=surrogate_document(cost_s=30.0),
                             headers=h).json()["id"]
    assert live.client.get(f"/studies/{other}/measurements/{mid}/confirmation",
                           headers=h).status_code == 404
    up = live.client.post(f"/studies/{other}/measurements", headers={
        **h, "Content-Type": "text/csv"}, content=_csv(study, rows).encode()).json()["id"]
    busy = live.client.get(f"/studies/{other}/measurements/{up}/confirmation", headers=h)
    assert busy.status_code == 409 and busy.json()["detail"]["field"] == "state", busy.text
    assert live.client.post(f"/studies/{other}/cancel", headers=h).status_code == 200
