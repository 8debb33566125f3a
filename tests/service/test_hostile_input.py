"""Hostile but fair input: every answer is a 4xx naming the field, never a 5xx.

Each case below answered 500 (or was accepted and wrong) before: ids of 2^31 and 2^63, long or
unstorable strings (NUL, lone surrogates), a CSV field past the csv module's limit, cron
expressions that never fire or run backwards, a huge Last-Event-ID, a chunked body over the
limit, a design with fewer runs than the model's coefficients.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from typing import Any

import pytest

from tests.service.conftest import Service
from tests.service.helpers import surrogate_document

BIG = 2**63


def _is_error(body: Any) -> bool:
    detail = body.get("detail") if isinstance(body, dict) else None
    return isinstance(detail, dict) and set(detail) == {"field", "message", "hint"}


def _refused(r: Any, status: int, field: str | None = None) -> dict[str, Any]:
    assert r.status_code == status, (r.status_code, r.text[:500])
    body = r.json()
    assert _is_error(body), body
    if field is not None:
        assert body["detail"]["field"] == field, body
    detail: dict[str, Any] = body["detail"]
    return detail


def _study(svc: Service) -> int:
    r = svc.client.post("/studies", json=surrogate_document(), headers=svc.headers("alice"))
    assert r.status_code == 201, r.text
    sid: int = r.json()["id"]
    return sid


@pytest.mark.parametrize("big", [2**31, 2**63])
def test_ids_and_offsets_past_the_columns_are_422_naming_the_parameter(
    svc: Service, big: int
) -> None:
    h = svc.headers("alice")
    spec = svc.client.get("/openapi.json").json()
    tried = 0
    for path, ops in spec["paths"].items():
        params = re.findall(r"{(\w+)}", path)
        for method in ops:
            for name in params:
                url = path
                for other in params:
                    url = url.replace("{" + other + "}", str(big if other == name else 1))
                r = svc.client.request(method.upper(), url, headers=h, json={})
                _refused(r, 422, name)
                tried += 1
    assert tried >= 18
    _refused(svc.client.get(f"/studies?offset={big}", headers=h), 422, "offset")
    sid = _study(svc)
    r = svc.client.get(f"/studies/{sid}/events?after={big}&follow=false", headers=h)
    _refused(r, 422, "after")


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda d: d.update(name="n" * 201), "name"),
        (lambda d: d.update(name="a\x00b"), "name"),
        (lambda d: d.update(name="bad \ud800 name"), "name"),
        (lambda d: d["factors"][0].update(unit="u" * 500_000), "factors.0.unit"),
        (lambda d: d["factors"][0].update(unit="rpm\ud83d"), "factors.0.unit"),
        (lambda d: d["responses"][0].update(column="c" * 65), "responses.0.column"),
        (lambda d: d["simulation"].update({"k\ud800": 1}), None),
        (lambda d: d.update(description="d" * 20_000), "description"),
    ],
)
def test_strings_are_bounded_and_storable(svc: Service, change: Any, field: str | None) -> None:
    h = svc.headers("alice")
    doc = surrogate_document()
    change(doc)
    body = json.dumps(doc).encode()  # ensure_ascii: lone surrogates travel as \ud800
    for path in ("/studies/preview", "/studies"):
        r = svc.client.post(
            path, content=body, headers={**h, "Content-Type": "application/json"}
        )
        detail = _refused(r, 422, field)
        assert detail["message"]


def test_schedule_and_clone_strings_are_bounded(svc: Service) -> None:
    h = svc.headers("alice")
    base = {"name": "nightly", "cron": "0 1 * * *", "template": surrogate_document()}
    for change, field in (
        ({"name": "x" * 201}, "name"),
        ({"name": "a\x00"}, "name"),
        ({"timezone": "Z" * 100}, "timezone"),
    ):
        r = svc.client.post("/schedules", json={**base, **change}, headers=h)
        _refused(r, 422, field)
    sid = _study(svc)
    r = svc.client.post(f"/studies/{sid}/clone", json={"name": "\x00"}, headers=h)
    _refused(r, 422, "name")


@pytest.mark.parametrize(
    "cron",
    ["0 0 30 2 *", "1-0 * * * *", "0 " * 100 + "*", "* * * * *", "0 0 31 4 *", "50-10 * * * *"],
)
def test_schedules_that_cannot_run_as_written_are_refused(svc: Service, cron: str) -> None:
    h = svc.headers("alice")
    body = {"name": "n", "cron": cron, "template": surrogate_document()}
    detail = _refused(svc.client.post("/schedules", json=body, headers=h), 422, "cron")
    assert detail["message"]
    ok = svc.client.post("/schedules", json={**body, "cron": "0 1 * * *"}, headers=h)
    assert ok.status_code == 201, ok.text
    r = svc.client.patch(f"/schedules/{ok.json()['id']}", json={"cron": cron}, headers=h)
    _refused(r, 422, "cron")


def test_a_csv_field_past_the_csv_limit_is_422(svc: Service) -> None:
    h = svc.headers("alice")
    sid = _study(svc)
    text = "rotor_speed,forward_speed,clearance,chopping_rate,throwing_cv\n"
    text += '2000,1.0,10,"' + "9" * 140_000 + '",10\n'
    r = svc.client.post(
        f"/studies/{sid}/measurements",
        content=text.encode(),
        headers={**h, "Content-Type": "text/csv"},
    )
    _refused(r, 422, "measurements")
    r = svc.client.post(
        f"/studies/{sid}/measurements",
        content="a,b\n\xe9,1\n".encode("latin-1"),
        headers={**h, "Content-Type": "text/csv"},
    )
    _refused(r, 422, "measurements")


def test_a_huge_last_event_id_is_422(svc: Service) -> None:
    h = svc.headers("alice")
    sid = _study(svc)
    for value in ("9" * 4000, str(BIG), "-1"):
        r = svc.client.get(
            f"/studies/{sid}/events?follow=false", headers={**h, "Last-Event-ID": value}
        )
        assert r.status_code == 422, (value[:30], r.text[:300])
        assert _is_error(r.json())
        assert r.json()["detail"]["field"].lower() == "last-event-id"
    ok = svc.client.get(f"/studies/{sid}/events?follow=false", headers={**h, "Last-Event-ID": "0"})
    assert ok.status_code == 200 and "event: study" in ok.text


def test_a_chunked_body_over_the_limit_is_413(svc: Service) -> None:
    h = svc.headers("alice")
    limit = svc.settings.max_upload_bytes

    def chunks() -> Iterator[bytes]:
        yield b'{"name": "'
        for _ in range(limit // 65536 + 2):
            yield b"x" * 65536
        yield b'"}'

    r = svc.client.post(
        "/studies", content=chunks(), headers={**h, "Content-Type": "application/json"}
    )
    _refused(r, 413, "body")
    r = svc.client.post(
        "/studies",
        content=b"x" * (limit + 1),
        headers={**h, "Content-Type": "application/json"},
    )
    _refused(r, 413, "body")


def test_a_design_with_fewer_runs_than_model_terms_is_refused(svc: Service) -> None:
    h = svc.headers("alice")
    before = svc.client.get("/studies", headers=h).json()["total"]
    doc = surrogate_document()
    doc["design"] = {"type": "full_factorial", "levels": 2, "center_points": 0}
    doc["model"] = {"order": "quadratic"}
    for path in ("/studies/preview", "/studies"):
        detail = _refused(svc.client.post(path, json=doc, headers=h), 422, "model.order")
        assert "8 runs" in detail["message"] and "10 coefficients" in detail["message"]
    doc["model"] = {"order": "2fi"}  # 7 coefficients in 8 runs: accepted
    assert svc.client.post("/studies/preview", json=doc, headers=h).status_code == 200
    assert svc.client.get("/studies", headers=h).json()["total"] == before


def test_framework_errors_have_the_error_body(svc: Service) -> None:
    h = svc.headers("alice")
    _refused(svc.client.get("/no/such/path", headers=h), 404)
    _refused(svc.client.put("/studies", headers=h), 405)
    r = svc.client.post(
        "/studies/preview", content=b"{not json", headers={**h, "Content-Type": "application/json"}
    )
    assert 400 <= r.status_code < 500 and _is_error(r.json())
    _refused(svc.client.get("/studies/999999999", headers=h), 404)


def test_one_log_tail_reads_the_end_of_a_big_log(tmp_path: Any) -> None:
    from solver.textfiles import log_tail

    log = tmp_path / "log.liggghts"
    with log.open("w") as fh:
        for i in range(200_000):
            fh.write(f"step {i} \u00e9nergie\n")
    tail = log_tail(log, lines=3)
    assert tail.splitlines() == [f"step {i} \u00e9nergie" for i in (199_997, 199_998, 199_999)]
    assert len(log_tail(log, lines=10_000, max_chars=500)) <= 500
    assert log_tail(tmp_path / "missing.log") == ""
    log.write_bytes(b"ok\n\xff\xfe broken\n")
    assert log_tail(log).splitlines()[-1].endswith("broken")


def test_one_json_cleaner_for_the_contract_the_service_and_calibration() -> None:
    import json
    from pathlib import Path

    import numpy as np

    from solver.dem.calibration.results import VirtualTestResult
    from solver.rsm.jsonable import json_safe, plain
    from worker.analysis import json_safe as worker_json_safe

    assert worker_json_safe is json_safe
    doc = {"a": float("nan"), "b": [np.float64(np.inf), (1, np.int64(2))], "c": np.array([1.5])}
    assert json_safe(doc) == {"a": None, "b": [None, [1, 2]], "c": [1.5]}
    assert json_safe({"p": Path("x")}) == {"p": Path("x")}  # kept, not an error
    with pytest.raises(TypeError):
        plain({"p": Path("x")})  # the analysis contract stays strict
    result = VirtualTestResult("bending", "smoke", {"k_n_m": float("nan")}, [[0.0, 1.0]],
                               details={"fit": {"r2": float("-inf")}})
    text = json.dumps(result.as_dict(), allow_nan=False)
    assert json.loads(text)["k_n_m"] is None and json.loads(text)["details"]["fit"]["r2"] is None
