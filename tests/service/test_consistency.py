"""The answer matches what is stored: commit before responding, nothing stored on a 4xx,
non-finite numbers refused at the door, a result the store refuses fails its run.

Real databases (SQLite and PostgreSQL), real worker processes for the result tests. A
failing commit is made by the database itself: a deferred constraint trigger on PostgreSQL
raises at COMMIT, after every statement of the request succeeded.
"""

from __future__ import annotations

import json
import os
import signal
from collections.abc import Callable, Iterator
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select, text

from api.app import create_app
from store.db import session_scope
from store.tables import Run, Schedule, Study
from tests.service.conftest import Service, start_api
from tests.service.helpers import surrogate_document, wait_for

pytestmark = pytest.mark.timeout(180)


def _raw_post(client: TestClient, path: str, doc: Any, headers: dict[str, str]) -> Any:
    """POST a body as Python's json writes it (``NaN``, ``Infinity`` included)."""
    return client.post(
        path,
        content=json.dumps(doc),
        headers={**headers, "content-type": "application/json"},
    )


def _count(svc: Service, table: Any) -> int:
    with session_scope(svc.settings.database_url) as s:
        return int(s.scalar(select(func.count()).select_from(table)) or 0)


@pytest.fixture
def refusing_commit(services: Callable[[str], Service]) -> Iterator[Service]:
    """PostgreSQL with a trigger that makes COMMIT fail for schedules named 'refused'."""
    svc = services("postgresql")
    with session_scope(svc.settings.database_url) as s:
        s.execute(text(
            "CREATE OR REPLACE FUNCTION demdoe_test_refuse() RETURNS trigger AS $$ BEGIN "
            "RAISE EXCEPTION 'refused at commit'; END $$ LANGUAGE plpgsql"
        ))
        s.execute(text(
            "CREATE CONSTRAINT TRIGGER demdoe_test_refuse AFTER INSERT ON schedules "
            "DEFERRABLE INITIALLY DEFERRED FOR EACH ROW WHEN (NEW.name = 'refused') "
            "EXECUTE FUNCTION demdoe_test_refuse()"
        ))
    yield svc
    with session_scope(svc.settings.database_url) as s:
        s.execute(text("DROP TRIGGER demdoe_test_refuse ON schedules"))


def test_a_failing_commit_is_an_error_not_a_201(refusing_commit: Service) -> None:
    svc = refusing_commit
    client = TestClient(create_app(svc.settings, migrate=False), raise_server_exceptions=False)
    body = {"name": "refused", "cron": "0 1 * * *", "template": surrogate_document()}
    before = _count(svc, Schedule)
    r = client.post("/schedules", json=body, headers=svc.headers("alice"))
    assert r.status_code == 500, r.text
    assert _count(svc, Schedule) == before
    body["name"] = "kept"
    r = client.post("/schedules", json=body, headers=svc.headers("alice"))
    assert r.status_code == 201, r.text
    got = client.get(f"/schedules/{r.json()['id']}", headers=svc.headers("alice"))
    assert got.status_code == 200 and got.json()["name"] == "kept"
    client.close()


def test_a_read_right_after_a_write_sees_it_over_http(svc: Service) -> None:
    """``demdoe serve`` as a real process, the writer and the reader on two connections:
    a GET sent the moment a POST or a DELETE answered sees what it did (the commit came
    before the answer). A commit made after the answer lost this race now and then."""
    url, api = start_api(svc)
    h = svc.headers("alice")
    try:
        with httpx.Client(base_url=url, headers=h) as writer, \
                httpx.Client(base_url=url, headers=h) as reader:
            for i in range(10):
                made = writer.post("/schedules", json={
                    "name": f"raw-{i}", "cron": "0 1 * * *", "enabled": False,
                    "template": surrogate_document()})
                assert made.status_code == 201, made.text
                path = f"/schedules/{made.json()['id']}"
                assert reader.get(path).json()["name"] == f"raw-{i}"
                assert writer.delete(path).status_code == 204
                assert reader.get(path).status_code == 404
            study = writer.post("/studies", json=surrogate_document())
            assert study.status_code in (201, 202), study.text
            path = f"/studies/{study.json()['id']}"
            assert reader.get(path).json()["n_runs"] == 17
            assert writer.delete(path).status_code == 204
            assert reader.get(path).status_code == 404
    finally:
        os.killpg(api.pid, signal.SIGTERM)
        api.wait(timeout=20)


@pytest.mark.parametrize(
    ("where", "value", "field"),
    [
        (("simulation", "noise_sd"), float("inf"), "simulation.noise_sd"),
        (("simulation", "models", "chopping_rate", "A"), float("inf"),
         "simulation.models.chopping_rate.A"),
        (("simulation", "models", "throwing_cv", "Intercept"), float("nan"),
         "simulation.models.throwing_cv.Intercept"),
        (("factors", 0, "high"), float("-inf"), "factors.0.high"),
    ],
)
def test_non_finite_numbers_are_refused_and_nothing_is_stored(
    svc: Service, where: tuple[Any, ...], value: float, field: str
) -> None:
    doc = surrogate_document()
    node: Any = doc
    for key in where[:-1]:
        node = node[key]
    node[where[-1]] = value
    before = _count(svc, Study)
    r = _raw_post(svc.client, "/studies", doc, svc.headers("alice"))
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert detail["field"] == field and "finite" in detail["message"] and detail["hint"]
    assert _count(svc, Study) == before
    sched = {"name": "inf", "cron": "0 1 * * *", "template": doc}
    before = _count(svc, Schedule)
    r = _raw_post(svc.client, "/schedules", sched, svc.headers("alice"))
    assert r.status_code == 422 and r.json()["detail"]["field"] == f"template.{field}"
    assert _count(svc, Schedule) == before


def test_a_number_that_overflows_is_refused(svc: Service) -> None:
    raw = json.dumps(surrogate_document()).replace('"noise_sd": {', '"noise_sd": {"x": 1e999, ')
    r = svc.client.post(
        "/studies", content=raw,
        headers={**svc.headers("alice"), "content-type": "application/json"},
    )
    assert r.status_code == 422 and r.json()["detail"]["field"] == "simulation.noise_sd.x"


def test_finite_bounds_whose_runs_overflow_are_refused_and_nothing_is_stored(
    svc: Service,
) -> None:
    """``-1e308`` to ``1e308`` are finite, but the range between them is not: the design's
    points would be ``Infinity`` and ``NaN``, runs that could be neither simulated nor
    stored on PostgreSQL. Refused before the first write, for a study and a schedule."""
    doc = surrogate_document()
    doc["factors"][0].update(low=-1e308, high=1e308)
    before = (_count(svc, Study), _count(svc, Run), _count(svc, Schedule))
    r = svc.client.post("/studies", json=doc, headers=svc.headers("alice"))
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert detail["field"] == "factors.0" and "overflow" in detail["message"], detail
    assert detail["hint"]
    sched = {"name": "wide", "cron": "0 1 * * *", "template": doc}
    r = svc.client.post("/schedules", json=sched, headers=svc.headers("alice"))
    assert r.status_code == 422 and r.json()["detail"]["field"] == "factors.0", r.text
    assert (_count(svc, Study), _count(svc, Run), _count(svc, Schedule)) == before


def test_infinite_measurements_are_refused(svc: Service) -> None:
    h = svc.headers("alice")
    sid = svc.client.post("/studies", json=surrogate_document(), headers=h).json()["id"]
    csv = (
        "rotor_speed_rpm,forward_speed_m_s,clearance_cm,R1_chopping_rate_pct,R2_throwing_cv_pct\n"
        "2000,1.0,10,inf,10.1\n"
    )
    r = svc.client.post(
        f"/studies/{sid}/measurements", content=csv, headers={**h, "content-type": "text/csv"}
    )
    assert r.status_code == 422, r.text
    assert r.json()["detail"]["field"] == "measurements.R1_chopping_rate_pct", r.text
    assert svc.client.get(f"/studies/{sid}/measurements", headers=h).json() == []


def _final_runs(svc: Service, sid: int) -> list[dict[str, Any]]:
    h = svc.headers("alice")

    def final() -> list[dict[str, Any]] | None:
        study = svc.client.get(f"/studies/{sid}", headers=h).json()
        if study["state"] not in ("done", "stopped"):
            return None
        runs: list[dict[str, Any]] = svc.client.get(f"/studies/{sid}/runs", headers=h).json()
        return runs

    runs: list[dict[str, Any]] = wait_for(final, 120, f"study {sid} to finish")
    return runs


def test_a_non_finite_result_fails_its_run_with_the_reason(live: Service) -> None:
    # Finite coefficients whose sum overflows where A and B are both high or both low: the
    # surrogate returns inf there (PostgreSQL refuses it in JSON; SQLite stored it).
    doc = surrogate_document(noise_sd=0.0)
    doc["simulation"]["models"]["chopping_rate"].update({"Intercept": 1e308, "AB": 1e308})
    r = live.client.post("/studies", json=doc, headers=live.headers("alice"))
    assert r.status_code == 201, r.text
    runs = _final_runs(live, r.json()["id"])
    bad = [x for x in runs if x["state"] != "completed"]
    assert bad, "no run overflowed"
    for x in bad:
        assert x["state"] == "abandoned" and x["result"] is None
        assert "non-finite value for chopping_rate" in x["reason"]
    assert all(x["state"] in ("completed", "abandoned") for x in runs)


@pytest.fixture
def refusing_results(live: Service) -> Iterator[Service]:
    """A trigger that refuses to complete run 1 of studies named 'refuse-results'."""
    named = "(SELECT id FROM studies WHERE name = 'refuse-results')"
    with session_scope(live.settings.database_url) as s:
        if live.name == "sqlite":
            s.execute(text(
                "CREATE TRIGGER demdoe_test_refuse_result BEFORE UPDATE ON runs "
                f"WHEN NEW.state = 'completed' AND NEW.run_no = 1 AND NEW.study_id IN {named} "
                "BEGIN SELECT RAISE(ABORT, 'the store refused the result'); END"
            ))
        else:
            s.execute(text(
                "CREATE OR REPLACE FUNCTION demdoe_test_refuse_result() RETURNS trigger AS $$ "
                f"BEGIN IF NEW.study_id IN {named} THEN "
                "RAISE EXCEPTION 'the store refused the result'; END IF; RETURN NEW; END $$ "
                "LANGUAGE plpgsql"
            ))
            s.execute(text(
                "CREATE TRIGGER demdoe_test_refuse_result BEFORE UPDATE ON runs FOR EACH ROW "
                "WHEN (NEW.state = 'completed' AND NEW.run_no = 1) "
                "EXECUTE FUNCTION demdoe_test_refuse_result()"
            ))
    yield live
    drop = "DROP TRIGGER demdoe_test_refuse_result"
    with session_scope(live.settings.database_url) as s:
        s.execute(text(drop + (" ON runs" if live.name == "postgresql" else "")))


def test_a_result_the_store_refuses_fails_its_run_with_the_reason(
    refusing_results: Service,
) -> None:
    svc = refusing_results
    doc = surrogate_document()
    doc["name"] = "refuse-results"
    r = svc.client.post("/studies", json=doc, headers=svc.headers("alice"))
    assert r.status_code == 201, r.text
    runs = _final_runs(svc, r.json()["id"])
    run1 = next(x for x in runs if x["run_no"] == 1)
    assert run1["state"] == "abandoned", run1
    assert "could not be stored" in run1["reason"] and "refused the result" in run1["reason"]
    assert all(x["state"] == "completed" for x in runs if x["run_no"] != 1)
