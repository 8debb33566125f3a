"""POST /studies/{id}/criteria on the real service (workers, Redis, SQLite and PostgreSQL):
a finished study re-optimised in place with new goals, from the runs it has."""

from __future__ import annotations

from typing import Any

import pytest

from tests.service.conftest import Service
from tests.service.helpers import surrogate_document, wait_for


def _study(svc: Service, sid: int) -> dict[str, Any]:
    body: dict[str, Any] = svc.client.get(f"/studies/{sid}", headers=svc.headers("alice")).json()
    return body


@pytest.mark.timeout(180)
def test_new_goals_move_the_optimum_without_a_clone_or_a_run(live: Service) -> None:
    h = live.headers("alice")
    r = live.client.post("/studies", json=surrogate_document(cost_s=0.02), headers=h)
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    wait_for(lambda: _study(live, sid)["state"] == "done", 120, "the study and its analysis")
    first = live.client.get(f"/studies/{sid}/analysis", headers=h).json()
    doc_before = _study(live, sid)["document"]
    runs_before = live.client.get(f"/studies/{sid}/runs", headers=h).json()

    for body, field in (
        ({"responses": [{"name": "torque", "goal": "maximize"}]}, "responses.0.name"),
        ({"responses": [{"name": "chopping_rate", "goal": "sideways"}]}, "responses.0.goal"),
        ({"responses": [{"name": "chopping_rate", "lower": 99, "upper": 90}]}, "responses"),
        ({"responses": [{"name": "chopping_rate", "importance": 6}]}, "responses.0.importance"),
        ({"responses": [{"name": "chopping_rate", "unit": "kg"}]}, "responses.0.unit"),
        ({"responses": []}, "responses"),
    ):
        r = live.client.post(f"/studies/{sid}/criteria", json=body, headers=h)
        assert r.status_code == 422, (body, r.text)
        assert r.json()["detail"]["field"].startswith(field), (field, r.json())
    assert _study(live, sid)["document"] == doc_before  # a refused request changes nothing
    assert live.client.post(f"/studies/{sid}/criteria", json={"responses": [
        {"name": "chopping_rate", "goal": "minimize"}]}, headers=live.headers("bob")
    ).status_code == 404

    r = live.client.post(
        f"/studies/{sid}/criteria",
        json={"responses": [{"name": "chopping_rate", "goal": "minimize", "importance": 5},
                            {"name": "throwing_cv", "weight": 2}]},
        headers=h,
    )
    assert r.status_code == 202, r.text
    assert r.json()["id"] == sid and r.json()["state"] == "analysing"
    wait_for(lambda: _study(live, sid)["state"] == "done", 60, "the new analysis")
    second = live.client.get(f"/studies/{sid}/analysis", headers=h).json()
    assert second["id"] > first["id"] and second["status"] == "ok", second["error"]
    responses = {x["name"]: x for x in _study(live, sid)["document"]["responses"]}
    assert responses["chopping_rate"]["goal"] == "minimize"
    assert responses["chopping_rate"]["importance"] == 5
    assert responses["throwing_cv"]["weight"] == 2
    assert responses["throwing_cv"]["goal"] == doc_before["responses"][1]["goal"]  # kept
    # the same runs, none repeated; the optimum moved (chopping rate now minimised)
    assert live.client.get(f"/studies/{sid}/runs", headers=h).json() == runs_before
    best = first["result"]["optimum"]["predictions"]["chopping_rate"]["value"]
    now = second["result"]["optimum"]["predictions"]["chopping_rate"]["value"]
    assert now < best, (best, now)

    # only a done or stopped study: a cancelled one is refused (409) and left as it was
    slow = live.client.post("/studies", json=surrogate_document(cost_s=20), headers=h).json()
    assert live.client.post(f"/studies/{slow['id']}/cancel", headers=h).status_code == 200
    r = live.client.post(f"/studies/{slow['id']}/criteria", json={"responses": [
        {"name": "chopping_rate", "goal": "minimize"}]}, headers=h)
    assert r.status_code == 409 and r.json()["detail"]["field"] == "state", r.text
    assert _study(live, slow["id"])["document"] == slow["document"]
