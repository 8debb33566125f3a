"""The API's contract as documented: the OpenAPI declares our error body and the statuses
each operation gives, the key is checked before the body is read, OPTIONS says what a path
allows, and /docs and /redoc follow a setting."""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient

from api.app import create_app
from tests.service.conftest import Service, make_settings


def test_the_openapi_declares_our_errors(svc: Service) -> None:
    spec = svc.client.get("/openapi.json").json()
    comps = spec["components"]["schemas"]
    assert "HTTPValidationError" not in comps and "ValidationError" not in comps
    assert comps["Error"]["properties"]["detail"]["required"] == ["field", "message", "hint"]
    seen: set[str] = set()
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            codes = set(op["responses"])
            seen |= codes
            for code in codes - {"200", "201", "202", "204"}:
                if path == "/ready":
                    continue
                schema = op["responses"][code]["content"]["application/json"]["schema"]
                assert schema == {"$ref": "#/components/schemas/Error"}, (method, path, code)
            if path not in ("/health", "/ready"):
                assert "401" in codes and op["security"], (method, path)
            if "{" in path:
                assert "404" in codes, (method, path)
            if "requestBody" in op:
                assert {"413", "422"} <= codes, (method, path)
    assert {"400", "401", "404", "409", "413", "422", "429", "503"} <= seen
    events = spec["paths"]["/studies/{study_id}/events"]["get"]["responses"]["200"]
    assert list(events["content"]) == ["text/event-stream"]


def test_no_key_and_a_broken_body_is_401(svc: Service) -> None:
    for path in ("/studies", "/studies/preview", "/schedules", "/studies/1/clone"):
        r = svc.client.post(path, content=b"{broken", headers={"Content-Type": "application/json"})
        assert r.status_code == 401, (path, r.text)
        assert r.json()["detail"]["field"] == "X-API-Key"
        r = svc.client.post(
            path,
            content=b"{broken",
            headers={"Content-Type": "application/json", "X-API-Key": "ddk_wrong_key"},
        )
        assert r.status_code == 401, (path, r.text)
    r = svc.client.post(
        "/studies", content=b"{broken",
        headers={"Content-Type": "application/json", **svc.headers("alice")},
    )
    assert r.status_code == 422 and r.json()["detail"]["field"]


def test_options_answers_with_allow(svc: Service) -> None:
    r = svc.client.options("/studies")
    assert r.status_code == 204
    assert set(r.headers["allow"].split(", ")) == {"GET", "HEAD", "POST", "OPTIONS"}
    r = svc.client.options("/schedules/3")
    assert set(r.headers["allow"].split(", ")) == {"GET", "HEAD", "PATCH", "DELETE", "OPTIONS"}
    assert svc.client.options("/no/such/path").status_code == 404


def test_docs_follow_the_setting(svc: Service, tmp_path: Path) -> None:
    assert svc.client.get("/docs").status_code == 200
    assert svc.client.get("/redoc").status_code == 200
    closed = make_settings(
        svc.settings.database_url, tmp_path / "runs", svc.settings.queue_prefix, api_docs=False
    )
    with TestClient(create_app(closed, migrate=False)) as client:
        assert client.get("/docs").status_code == 404
        assert client.get("/redoc").status_code == 404
        assert client.get("/openapi.json").status_code == 200
