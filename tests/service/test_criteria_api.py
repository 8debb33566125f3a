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


def _analysed_study(svc: Service) -> tuple[int, dict[str, Any]]:
    """A surrogate study of alice's, run to its analysis: its id and that first analysis."""
    h = svc.headers("alice")
    r = svc.client.post("/studies", json=surrogate_document(cost_s=0.02), headers=h)
    assert r.status_code == 201, r.text
    sid: int = r.json()["id"]
    wait_for(lambda: _study(svc, sid)["state"] == "done", 120, "the study and its analysis")
    first: dict[str, Any] = svc.client.get(f"/studies/{sid}/analysis", headers=h).json()
    return sid, first


@pytest.mark.timeout(180)
def test_new_goals_move_the_optimum_without_a_clone_or_a_run(live: Service) -> None:
    h = live.headers("alice")
    sid, first = _analysed_study(live)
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
    assert _study(live, sid)["document"] == r.json()["document"]  # its stored answer JSON too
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


@pytest.mark.timeout(180)
def test_nsga2_chosen_in_place_gives_a_pareto_front(live: Service) -> None:
    h = live.headers("alice")
    sid, first = _analysed_study(live)
    assert first["result"]["method"] == "desirability" and "pareto" not in first["result"]
    doc_before = _study(live, sid)["document"]
    names = [{"name": x["name"]} for x in doc_before["responses"]]

    # the optimizer's own limits, named as in the document; an unknown setting refused
    for optimizer, field in (({"population": 4}, "optimizer.population"),
                             ({"method": "simplex"}, "optimizer.method"),
                             ({"crossover": 0.9}, "optimizer.crossover")):
        r = live.client.post(f"/studies/{sid}/criteria",
                             json={"responses": names, "optimizer": optimizer}, headers=h)
        assert r.status_code == 422, (optimizer, r.text)
        assert r.json()["detail"]["field"].startswith(field), (field, r.json())
    assert _study(live, sid)["document"] == doc_before

    r = live.client.post(
        f"/studies/{sid}/criteria",
        json={"responses": names,
              "optimizer": {"method": "nsga2", "population": 16, "generations": 12,
                            "compromise": "knee"}},
        headers=h,
    )
    assert r.status_code == 202, r.text
    wait_for(lambda: _study(live, sid)["state"] == "done", 60, "the NSGA-II analysis")
    optimizer = _study(live, sid)["document"]["optimizer"]
    assert (optimizer["method"], optimizer["population"], optimizer["generations"],
            optimizer["compromise"]) == ("nsga2", 16, 12, "knee")
    assert optimizer["starts"] == doc_before["optimizer"]["starts"]  # left out: kept
    result = live.client.get(f"/studies/{sid}/analysis", headers=h).json()["result"]
    assert result["method"] == "nsga2" and result["compromise_rule"] == "knee"
    front = result["pareto"]
    assert 2 <= len(front) <= 16, len(front)
    assert all(set(p["predictions"]) == {n["name"] for n in names} for p in front)

    # null restores the default: desirability again, and no front
    r = live.client.post(f"/studies/{sid}/criteria",
                         json={"responses": names, "optimizer": {"method": None}}, headers=h)
    assert r.status_code == 202, r.text
    wait_for(lambda: _study(live, sid)["state"] == "done", 60, "the desirability analysis")
    assert _study(live, sid)["document"]["optimizer"]["method"] == "desirability"
    result = live.client.get(f"/studies/{sid}/analysis", headers=h).json()["result"]
    assert result["method"] == "desirability" and "pareto" not in result
