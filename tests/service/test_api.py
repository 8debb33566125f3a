"""The REST API on a real database (SQLite and PostgreSQL): CRUD, validation, ownership."""

from __future__ import annotations

import uuid
from typing import Any

import pytest

from store.db import session_scope
from store.keys import create_key
from tests.service.conftest import Service
from tests.service.helpers import EXAMPLES, surrogate_document


def _create(svc: Service, who: str = "alice", **sim: Any) -> dict[str, Any]:
    r = svc.client.post("/studies", json=surrogate_document(**sim), headers=svc.headers(who))
    assert r.status_code == 201, r.text
    body: dict[str, Any] = r.json()
    return body


def test_create_stores_the_design_as_queued_runs(svc: Service) -> None:
    study = _create(svc)
    assert study["n_runs"] == 17  # Box-Behnken, 3 factors, 5 centre points
    assert study["state"] == "running"
    # every run stored and sent; a worker of an earlier test may already have claimed some
    counts = study["progress"]["counts"]
    assert sum(counts.get(k, 0) for k in ("queued", "running", "completed")) == 17, counts
    runs = svc.client.get(f"/studies/{study['id']}/runs", headers=svc.headers("alice")).json()
    assert [r["run_no"] for r in runs] == list(range(1, 18))
    centre = [r for r in runs if r["point_type"] == "center"]
    assert len(centre) == 5
    assert all(
        r["factors"] == {"rotor_speed": 2000, "forward_speed": 1.0, "clearance": 10} for r in centre
    )


def test_bad_documents_are_422_with_field_and_reason(svc: Service) -> None:
    h = svc.headers("alice")
    doc = surrogate_document()
    doc["factors"][0]["high"] = 1000  # below low
    r = svc.client.post("/studies", json=doc, headers=h)
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert detail["field"].startswith("factors.0")
    assert "greater than low" in detail["message"]

    doc = surrogate_document()
    doc["colour"] = "red"
    r = svc.client.post("/studies", json=doc, headers=h)
    assert r.status_code == 422 and r.json()["detail"]["field"] == "colour"

    doc = surrogate_document()
    del doc["simulation"]["models"]["throwing_cv"]
    r = svc.client.post("/studies", json=doc, headers=h)
    assert r.status_code == 422 and r.json()["detail"]["field"] == "simulation.models"

    doc = surrogate_document()
    doc["simulation"]["models"]["throwing_cv"]["D"] = 1.0  # no factor D
    r = svc.client.post("/studies", json=doc, headers=h)
    assert r.status_code == 422 and r.json()["detail"]["field"] == "simulation.models.throwing_cv.D"

    doc = surrogate_document(backend="liggghts")  # surrogate keys in a LIGGGHTS block
    r = svc.client.post("/studies", json=doc, headers=h)
    assert r.status_code == 422 and r.json()["detail"]["field"].startswith("simulation.")

    r = svc.client.post("/studies", json=[1, 2], headers=h)
    assert r.status_code == 422 and r.json()["detail"]["field"]


def test_server_files_are_not_readable_through_a_document(svc: Service) -> None:
    doc = surrogate_document()
    del doc["simulation"]["models"]
    doc["simulation"]["results_csv"] = "/etc/passwd"
    r = svc.client.post("/studies/preview", json=doc, headers=svc.headers("alice"))
    assert r.status_code == 422
    assert r.json()["detail"]["field"] == "simulation.results_csv"


def test_keys_and_ownership(svc: Service) -> None:
    study = _create(svc, "alice")
    sid = study["id"]
    assert svc.client.get(f"/studies/{sid}").status_code == 401
    assert (
        svc.client.get(f"/studies/{sid}", headers={"X-API-Key": "ddk_nope_nope"}).status_code == 401
    )
    bearer = {"Authorization": f"Bearer {svc.keys['alice']}"}
    assert svc.client.get(f"/studies/{sid}", headers=bearer).status_code == 200
    for path in (
        f"/studies/{sid}",
        f"/studies/{sid}/runs",
        f"/studies/{sid}/runs/1",
        f"/studies/{sid}/analysis",
    ):
        r = svc.client.get(path, headers=svc.headers("bob"))
        assert r.status_code == 404, path
    assert svc.client.post(f"/studies/{sid}/cancel", headers=svc.headers("bob")).status_code == 404
    assert svc.client.delete(f"/studies/{sid}", headers=svc.headers("bob")).status_code == 404
    bob_ids = {
        s["id"]
        for s in svc.client.get("/studies?limit=200", headers=svc.headers("bob")).json()["items"]
    }
    assert sid not in bob_ids
    assert svc.client.get(f"/studies/{sid}", headers=svc.headers("root")).status_code == 200


def test_list_is_paginated_and_filters_by_state(svc: Service) -> None:
    ids = [_create(svc, "bob")["id"] for _ in range(3)]
    h = svc.headers("bob")
    svc.client.post(f"/studies/{ids[0]}/cancel", headers=h)
    page = svc.client.get("/studies?limit=2&offset=0", headers=h).json()
    assert page["limit"] == 2 and len(page["items"]) == 2 and page["total"] >= 3
    rest = svc.client.get("/studies?limit=2&offset=2&state=running", headers=h).json()
    assert all(s["state"] == "running" for s in rest["items"])
    cancelled = svc.client.get("/studies?state=cancelled&limit=200", headers=h).json()["items"]
    assert ids[0] in {s["id"] for s in cancelled}
    bad = svc.client.get("/studies?limit=0", headers=h)
    assert bad.status_code == 422 and bad.json()["detail"]["field"] == "limit"
    bad = svc.client.get("/studies?state=sleeping", headers=h)
    assert bad.status_code == 422 and bad.json()["detail"]["field"] == "state"


def test_hot_reads_answer_as_the_other_routes_and_count_exactly(svc: Service) -> None:
    """The hot GETs (api/reads.py: Core selects, serialised once) answer byte for byte what
    the ORM routes answer through FastAPI's response model, count a page's total in its
    query (also past the end), and keep another owner's study a 404 like a missing one."""
    with session_scope(svc.settings.database_url) as s:
        h = {"X-API-Key": create_key(s, f"carol-{uuid.uuid4().hex[:8]}", "user")}
    r = [svc.client.post("/studies", json=surrogate_document(), headers=h) for _ in range(3)]
    ids = [x.json()["id"] for x in r]
    cancelled = svc.client.post(f"/studies/{ids[0]}/cancel", headers=h)  # ORM route
    assert cancelled.status_code == 200, cancelled.text
    got = svc.client.get(f"/studies/{ids[0]}", headers=h)
    assert got.headers["content-type"] == "application/json"
    assert got.content == cancelled.content  # finished: nothing in it depends on the clock

    runs = svc.client.get(f"/studies/{ids[0]}/runs", headers=h)
    assert runs.status_code == 200 and len(runs.json()) == 17
    one_by_one = [svc.client.get(f"/studies/{ids[0]}/runs/{n}", headers=h) for n in (1, 17)]
    assert [x.json() for x in one_by_one] == [runs.json()[0], runs.json()[16]]

    def page(query: str) -> tuple[list[int], int]:
        body = svc.client.get(f"/studies?{query}", headers=h).json()
        return [i["id"] for i in body["items"]], body["total"]

    assert page("limit=2") == ([ids[2], ids[1]], 3)
    assert page("limit=2&offset=2") == ([ids[0]], 3)
    assert page("limit=2&offset=5") == ([], 3)
    assert page("state=cancelled") == ([ids[0]], 1)
    assert page("state=cancelled&offset=1") == ([], 1)
    assert page("state=done") == ([], 0)
    listed = svc.client.get("/studies?state=cancelled", headers=h).json()["items"][0]
    assert listed == got.json()

    missing = svc.client.get("/studies/999999999/runs", headers=svc.headers("bob"))
    theirs = svc.client.get(f"/studies/{ids[0]}/runs", headers=svc.headers("bob"))
    assert (theirs.status_code, theirs.json()) == (missing.status_code, missing.json())
    assert theirs.status_code == 404
    assert svc.client.get(f"/studies/{ids[0]}", headers=svc.headers("bob")).status_code == 404
    admin = svc.client.get(f"/studies/{ids[0]}/runs", headers=svc.headers("root"))
    assert admin.content == runs.content
    assert svc.client.get(f"/studies/{ids[0]}", headers=svc.headers("root")).content == got.content


def test_a_study_and_its_progress_in_one_query_answer_as_two_did(svc: Service) -> None:
    """GET /studies/{id} reads the study and its runs' grouped counts in one joined query
    (store/studies.py::shown_study): its progress equals :func:`progress`'s (the grouped
    query of a listing and the ORM routes) for runs in every state, a run whose cluster job
    waits (counted queued), completed runs in two groups (two scheduler states) with
    durations, and a study whose runs are gone (the join's NULL row: no counts)."""
    from sqlalchemy import delete, update

    from solver.study import study_from_mapping
    from store.studies import create_study, progress
    from store.tables import Run
    from store.tables import Study as StudyRow

    owner = f"dora-{uuid.uuid4().hex[:8]}"
    with session_scope(svc.settings.database_url) as s:
        h = {"X-API-Key": create_key(s, owner, "user")}
        study = study_from_mapping(surrogate_document())
        mixed = create_study(s, owner, study, max_runs=100).id  # stored, never sent
        empty = create_study(s, owner, study, max_runs=100).id
    plan: dict[int, dict[str, Any]] = {
        1: {"state": "completed", "duration_s": 1.25},
        2: {"state": "completed", "duration_s": 2.5},
        3: {"state": "completed", "duration_s": 0.1, "scheduler_state": "COMPLETED"},
        4: {"state": "running"},
        5: {"state": "running", "scheduler_state": "PENDING"},  # shown queued
        6: {"state": "failed"},
        7: {"state": "abandoned"},
        8: {"state": "cancelled"},
    }
    with session_scope(svc.settings.database_url) as s:
        for run_no, values in plan.items():
            s.execute(update(Run).where(Run.study_id == mixed, Run.run_no == run_no)
                      .values(**values))
        s.execute(delete(Run).where(Run.study_id == empty))
    for sid in (mixed, empty):
        got = svc.client.get(f"/studies/{sid}", headers=h)
        assert got.status_code == 200, got.text
        with session_scope(svc.settings.database_url, readonly=True) as s:
            row = s.get(StudyRow, sid)
            assert row is not None
            want = progress(s, row).as_dict()
        shown = got.json()["progress"]
        assert abs(shown.pop("elapsed_s") - want.pop("elapsed_s")) < 5.0  # the clock moved
        assert shown == want
    counts = svc.client.get(f"/studies/{mixed}", headers=h).json()["progress"]["counts"]
    assert counts == {"queued": 10, "running": 1, "completed": 3, "failed": 1,
                      "abandoned": 1, "cancelled": 1}
    assert svc.client.get(f"/studies/{empty}", headers=h).json()["progress"]["counts"] == {
        k: 0 for k in counts}
    assert svc.client.get(f"/studies/{mixed}", headers=svc.headers("bob")).status_code == 404


def test_preview_shows_the_runsheet_without_storing(svc: Service) -> None:
    h = svc.headers("alice")
    before = svc.client.get("/studies?limit=1", headers=h).json()["total"]
    r = svc.client.post("/studies/preview", json=surrogate_document(cost_s=3.0), headers=h)
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["n_runs"] == 17 and len(body["rows"]) == 17
    assert body["estimated_run_s"] == 3.0
    assert "rotor_speed_rpm" in body["columns"]
    assert svc.client.get("/studies?limit=1", headers=h).json()["total"] == before


def test_clone_with_changes(svc: Service) -> None:
    sid = _create(svc)["id"]
    r = svc.client.post(
        f"/studies/{sid}/clone",
        json={"changes": {"design": {"center_points": 3}}, "name": "fewer centres"},
        headers=svc.headers("alice"),
    )
    assert r.status_code == 201, r.text
    clone = r.json()
    assert clone["id"] != sid and clone["n_runs"] == 15 and clone["name"] == "fewer centres"
    assert clone["document"]["design"]["type"] == "box_behnken"  # merged, not replaced
    bad = svc.client.post(
        f"/studies/{sid}/clone",
        json={"changes": {"design": {"type": "x"}}},
        headers=svc.headers("alice"),
    )
    assert bad.status_code == 422 and bad.json()["detail"]["field"] == "design.type"


def test_cancel_and_delete(svc: Service) -> None:
    h = svc.headers("alice")
    sid = _create(svc)["id"]
    r = svc.client.post(f"/studies/{sid}/cancel", headers=h)
    assert r.status_code == 200
    assert r.json()["state"] == "cancelled"
    assert r.json()["progress"]["counts"]["cancelled"] == 17
    assert svc.client.delete(f"/studies/{sid}", headers=h).status_code == 204
    assert svc.client.get(f"/studies/{sid}", headers=h).status_code == 404


def test_measured_data_upload(svc: Service) -> None:
    h = svc.headers("alice")
    sid = _create(svc)["id"]
    data = (EXAMPLES / "reference_field_validation.csv").read_bytes()
    r = svc.client.post(
        f"/studies/{sid}/measurements", files={"file": ("field.csv", data, "text/csv")}, headers=h
    )
    assert r.status_code == 201, r.text
    m = r.json()
    assert m["n_rows"] == 5 and m["filename"] == "field.csv"
    assert (
        abs(m["summary"]["chopping_rate"]["mean"] - (91.25 + 92.57 + 91.73 + 92.81 + 90.38) / 5)
        < 1e-9
    )
    r = svc.client.post(
        f"/studies/{sid}/measurements", content=data, headers={**h, "Content-Type": "text/csv"}
    )
    assert r.status_code == 201
    assert len(svc.client.get(f"/studies/{sid}/measurements", headers=h).json()) == 2

    broken = data.decode().replace("91.25", "ninety", 1).encode()
    r = svc.client.post(
        f"/studies/{sid}/measurements", files={"file": ("f.csv", broken)}, headers=h
    )
    assert r.status_code == 422
    assert r.json()["detail"]["field"] == "measurements.R1_chopping_rate_pct"
    assert "line 2" in r.json()["detail"]["message"]
    no_col = data.decode().replace("clearance_cm", "gap", 1).encode()
    r = svc.client.post(
        f"/studies/{sid}/measurements", files={"file": ("f.csv", no_col)}, headers=h
    )
    assert r.status_code == 422 and r.json()["detail"]["field"] == "measurements"
    outside = data.decode().replace("2000,0.87", "2600,0.87", 1).encode()
    r = svc.client.post(
        f"/studies/{sid}/measurements", files={"file": ("f.csv", outside)}, headers=h
    )
    assert r.status_code == 422 and r.json()["detail"]["field"] == "measurements.rotor_speed_rpm"


def test_request_size_limit(svc: Service) -> None:
    h = svc.headers("alice")
    sid = _create(svc)["id"]
    big = b"x" * (svc.settings.max_upload_bytes + 1)
    r = svc.client.post(f"/studies/{sid}/measurements", files={"file": ("big.csv", big)}, headers=h)
    assert r.status_code == 413
    assert r.json()["detail"]["field"] == "body"

    def chunks() -> Any:  # no Content-Length: counted while streaming
        for _ in range(5):
            yield b"y" * (svc.settings.max_upload_bytes // 4)

    r = svc.client.post(
        f"/studies/{sid}/measurements", content=chunks(), headers={**h, "Content-Type": "text/csv"}
    )
    assert r.status_code == 413


def test_openapi_publishes_the_study_schema(svc: Service) -> None:
    spec = svc.client.get("/openapi.json").json()
    assert "Study" in spec["components"]["schemas"]
    assert "Factor" in spec["components"]["schemas"]
    body = spec["paths"]["/studies"]["post"]["requestBody"]["content"]["application/json"]
    assert body["schema"] == {"$ref": "#/components/schemas/Study"}
    for path in (
        "/studies/{study_id}/runs/{run_no}/files.zip",
        "/schedules",
        "/ready",
        "/studies/{study_id}/events",
        "/studies/{study_id}/measurements",
    ):
        assert path in spec["paths"]


def test_health_and_readiness(
    svc: Service, tmp_path: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert svc.client.get("/health").json() == {"status": "ok"}
    r = svc.client.get("/ready")
    assert r.status_code == 200, r.text
    assert r.json()["database"]["ok"] and r.json()["redis"]["ok"]

    from fastapi.testclient import TestClient

    from api.app import create_app

    # the binary is found as the runs find it: DEMDOE_LIGGGHTS, else the cached build
    strict = svc.settings.model_copy(update={"require_solver": True})
    monkeypatch.setenv("DEMDOE_LIGGGHTS", str(tmp_path / "no-such-liggghts"))
    with TestClient(create_app(strict, migrate=False)) as c:
        r = c.get("/ready")
        assert r.status_code == 503 and r.json()["solver"]["ok"] is False
    fake = tmp_path / "liggghts"
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(0o755)
    monkeypatch.setenv("DEMDOE_LIGGGHTS", str(fake))
    with TestClient(create_app(strict, migrate=False)) as c:
        r = c.get("/ready")
        assert r.status_code == 200 and r.json()["solver"]["path"] == str(fake)
    no_redis = svc.settings.model_copy(update={"redis_url": "redis://127.0.0.1:1/0"})
    with TestClient(create_app(no_redis, migrate=False)) as c:
        r = c.get("/ready")
        assert r.status_code == 503 and r.json()["redis"]["ok"] is False
