"""GET /studies/{id}/discrepancies (every investigation, newest first), one of them, and its
report page rendered from its stored document, on SQLite and PostgreSQL.

The stored document is the workflow's own output on the synthetic study
(``frontend/tests/fixtures/discrepancy.json``, made by ``demdoe discrepancy``)."""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from store import discrepancies
from store.db import session_scope
from tests.service.conftest import Service
from tests.service.helpers import EXAMPLES

FIXTURES = Path(__file__).resolve().parents[2] / "frontend" / "tests" / "fixtures"
NAME = 'chopper <script>alert("x")</script> & co'


def _study(svc: Service, name: str = NAME) -> int:
    doc: dict[str, Any] = yaml.safe_load((EXAMPLES / "synthetic_chopper_study.yaml").read_text())
    doc["name"] = name
    r = svc.client.post("/studies", json=doc, headers=svc.headers("alice"))
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def _done(svc: Service, sid: int, result: dict[str, Any]) -> int:
    """An investigation finished with the workflow's document, as the worker finishes one."""
    url = svc.settings.database_url
    with session_scope(url) as s:
        did = discrepancies.create(s, sid, {"measured": "x", "seeds": 3, "holdout": 4,
                                            "effects": None, "noise": None}).id
    with session_scope(url) as s:
        assert discrepancies.claim(s, did) is not None
    with session_scope(url) as s:
        assert discrepancies.finish(s, did, result=result, error=None)
    return did


def test_every_investigation_is_listed_with_its_verdict_and_report(
        idle: Callable[..., Service]) -> None:
    svc = idle(owners=("alice",))  # the third investigation must stay queued
    h = svc.headers("alice")
    sid = _study(svc)
    assert svc.client.get(f"/studies/{sid}/discrepancies", headers=h).json() == {
        "items": [], "total": 0, "limit": 50, "offset": 0}
    named = json.loads((FIXTURES / "discrepancy.json").read_text())
    agree = json.loads((FIXTURES / "discrepancy_agree.json").read_text())
    first = _done(svc, sid, named)
    second = _done(svc, sid, agree)
    measured = (FIXTURES / "discrepancy_measured.csv").read_text()
    r = svc.client.post(f"/studies/{sid}/discrepancy", headers=h,
                        json={"measured": measured, "seeds": 2, "effects": ["straw_ground"]})
    assert r.status_code == 202, r.text
    third = r.json()["id"]  # queued (no worker here)

    page = svc.client.get(f"/studies/{sid}/discrepancies", headers=h).json()
    assert page["total"] == 3
    got = [(i["id"], i["state"], i["verdict"], i["effect"], i["report"]) for i in page["items"]]
    assert got == [(third, "queued", None, None, False),
                   (second, "done", agree["verdict"], agree["effect"], True),
                   (first, "done", "named", "straw_ground", True)]
    assert (page["items"][0]["seeds"], page["items"][0]["effects"]) == (2, ["straw_ground"])
    assert page["items"][2]["reason"] == named["reason"]
    assert all(i["runs"] == {} and i["error"] is None for i in page["items"])
    # the latest is what GET .../discrepancy answers; pages of the list
    assert svc.client.get(f"/studies/{sid}/discrepancy", headers=h).json()["id"] == third
    two = svc.client.get(f"/studies/{sid}/discrepancies?limit=1&offset=1", headers=h).json()
    assert [i["id"] for i in two["items"]] == [second] and two["total"] == 3

    one = svc.client.get(f"/studies/{sid}/discrepancies/{first}", headers=h).json()
    assert one["result"]["verdict"] == "named" and one["result"]["candidates"] == named[
        "candidates"]

    report = svc.client.get(f"/studies/{sid}/discrepancies/{first}/report.html", headers=h)
    assert report.status_code == 200 and report.headers["content-type"].startswith("text/html")
    html = report.text
    assert '<section id="discrepancy">' in html and 'data-plot="gap"' in html
    assert "straw_ground" in html
    # the study's name is the user's text: escaped, never markup
    assert "<script>" not in html and "&lt;script&gt;" in html
    # self-contained: nothing fetched from anywhere (plots are inline SVG)
    assert not re.search(r'(src|href)\s*=\s*"(https?:)?//', html)
    assert "<link" not in html and "<svg" in html
    other = svc.client.get(f"/studies/{sid}/discrepancies/{second}/report.html", headers=h)
    assert other.status_code == 200 and other.text != html  # each its own document

    busy = svc.client.get(f"/studies/{sid}/discrepancies/{third}/report.html", headers=h)
    assert busy.status_code == 409 and busy.json()["detail"]["field"] == "state"


def test_another_study_or_owner_finds_nothing(idle: Callable[..., Service]) -> None:
    svc = idle(owners=("alice", "bob"))
    h = svc.headers("alice")
    sid, elsewhere = _study(svc), _study(svc, "another")
    did = _done(svc, sid, json.loads((FIXTURES / "discrepancy.json").read_text()))
    for path in (f"/studies/{elsewhere}/discrepancies/{did}",
                 f"/studies/{elsewhere}/discrepancies/{did}/report.html",
                 f"/studies/{sid}/discrepancies/{did + 1000}"):
        r = svc.client.get(path, headers=h)
        assert r.status_code == 404, (path, r.text)
    for path in (f"/studies/{sid}/discrepancies", f"/studies/{sid}/discrepancies/{did}",
                 f"/studies/{sid}/discrepancies/{did}/report.html"):
        assert svc.client.get(path, headers=svc.headers("bob")).status_code == 404
    r = svc.client.get(f"/studies/{sid}/discrepancies/0", headers=h)
    assert r.status_code == 422 and r.json()["detail"]["field"] == "discrepancy_id"
    r = svc.client.get(f"/studies/{sid}/discrepancies?limit=201", headers=h)
    assert r.status_code == 422 and r.json()["detail"]["field"] == "limit"
