"""The cost model's estimate where a study is about to be queued: POST /studies/preview gives
a DEM study's predicted run time and core-hours, and creating a schedule answers with the
same per firing and at the cron's rate, or refuses a schedule past the weekly cap."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml
from fastapi.testclient import TestClient

from api.app import create_app
from solver.dem.cost import study_run_estimates
from solver.study import study_from_mapping
from store.db import session_scope
from store.keys import create_key
from tests.service.conftest import Service, make_settings
from tests.service.helpers import EXAMPLES, surrogate_document


def _smoke() -> dict[str, Any]:
    doc: dict[str, Any] = yaml.safe_load((EXAMPLES / "chopper_smoke_study.yaml").read_text())
    return doc


def test_preview_of_a_dem_study_estimates_its_runs(svc: Service) -> None:
    doc = _smoke()
    r = svc.client.post("/studies/preview", json=doc, headers=svc.headers("alice"))
    assert r.status_code == 200, r.text
    runs = study_run_estimates(study_from_mapping(doc))
    walls = [e.wall_s for e in runs]
    assert r.json()["n_runs"] == len(walls) == 9
    assert r.json()["estimated_run_s"] == pytest.approx(sum(walls) / len(walls))
    assert r.json()["estimated_run_s"] > 0
    assert r.json()["estimated_core_hours"] == pytest.approx(sum(e.core_hours for e in runs))


def test_a_schedule_answers_with_its_estimated_cost(svc: Service) -> None:
    doc = _smoke()
    h = svc.headers("alice")
    preview = svc.client.post("/studies/preview", json=doc, headers=h).json()
    body = {"name": "nightly smoke", "cron": "30 1 * * 1-5", "timezone": "Europe/Berlin",
            "template": doc, "enabled": False}
    r = svc.client.post("/schedules", json=body, headers=h)
    assert r.status_code == 201, r.text
    est = r.json()["estimate"]
    assert est["core_hours_per_firing"] == pytest.approx(preview["estimated_core_hours"])
    assert est["run_s"] == pytest.approx(preview["estimated_run_s"])
    assert est["firings_per_week"] == 5  # weekdays
    assert est["core_hours_per_week"] == pytest.approx(5 * est["core_hours_per_firing"])
    assert est["core_hours_per_day"] == pytest.approx(est["core_hours_per_week"] / 7)
    sid = r.json()["id"]
    # re-timed to every six hours: the rate follows the cron
    r = svc.client.patch(f"/schedules/{sid}", json={"cron": "0 */6 * * *"}, headers=h)
    assert r.status_code == 200, r.text
    assert r.json()["estimate"]["firings_per_week"] == 28
    got = svc.client.get(f"/schedules/{sid}", headers=h).json()["estimate"]
    assert got == r.json()["estimate"]
    # a surrogate template: its declared cost per run on one core
    sur = surrogate_document(cost_s=36.0)
    r = svc.client.post("/schedules", json={**body, "cron": "0 2 * * *", "template": sur},
                        headers=h)
    assert r.status_code == 201, r.text
    assert r.json()["estimate"]["core_hours_per_firing"] == pytest.approx(17 * 36.0 / 3600)
    assert r.json()["estimate"]["firings_per_week"] == 7


def test_the_cron_preview_estimates_the_template_as_creating_would(svc: Service) -> None:
    doc = _smoke()
    h = svc.headers("alice")
    cron = {"cron": "30 1 * * 1-5", "timezone": "Europe/Berlin"}
    r = svc.client.post("/schedules/preview", json={**cron, "template": doc}, headers=h)
    assert r.status_code == 200, r.text
    est = r.json()["estimate"]
    made = svc.client.post("/schedules", json={**cron, "name": "preview twin", "template": doc,
                                               "enabled": False}, headers=h)
    assert made.status_code == 201, made.text
    assert est == made.json()["estimate"] and est["firings_per_week"] == 5
    # without a template, or with one the study preview refuses: firings only
    r = svc.client.post("/schedules/preview", json=cron, headers=h)
    assert r.status_code == 200 and r.json()["estimate"] is None
    bad = {**doc, "factors": []}
    assert svc.client.post("/studies/preview", json=bad, headers=h).status_code == 422
    r = svc.client.post("/schedules/preview", json={**cron, "template": bad}, headers=h)
    assert r.status_code == 200 and r.json()["estimate"] is None
    assert len(r.json()["next_firings"]) == 5


def test_a_schedule_past_the_weekly_cap_is_refused(svc: Service, tmp_path: Path) -> None:
    doc = _smoke()
    per_firing = sum(e.core_hours for e in study_run_estimates(study_from_mapping(doc)))
    # the cap admits one firing a day (7 a week) but not one every hour
    settings = make_settings(svc.settings.database_url, tmp_path / "runs",
                             svc.settings.queue_prefix,
                             max_schedule_core_hours_per_week=8 * per_firing)
    with session_scope(svc.settings.database_url) as s:
        h = {"X-API-Key": create_key(s, f"cap-{tmp_path.name}", "user")}
    with TestClient(create_app(settings, migrate=False)) as client:
        body = {"name": "hourly", "cron": "0 * * * *", "template": doc, "enabled": True}
        r = client.post("/schedules", json=body, headers=h)
        assert r.status_code == 422, r.text
        detail = r.json()["detail"]
        assert detail["field"] == "cron" and "core-hours a week" in detail["message"]
        assert "DEMDOE_MAX_SCHEDULE_CORE_HOURS_PER_WEEK" in detail["hint"]
        assert client.get("/schedules", headers=h).json() == []  # nothing stored
        # the cron preview with the template refuses it alike, before anything is made
        r = client.post("/schedules/preview", json={"cron": "0 * * * *", "template": doc},
                        headers=h)
        assert r.status_code == 422 and r.json()["detail"] == detail, r.text
        r = client.post("/schedules", json={**body, "cron": "0 3 * * *"}, headers=h)
        assert r.status_code == 201, r.text
        sid = r.json()["id"]
        # re-timing it past the cap is refused too; switching it off is not
        r = client.patch(f"/schedules/{sid}", json={"cron": "0 * * * *"}, headers=h)
        assert r.status_code == 422 and r.json()["detail"]["field"] == "cron", r.text
        r = client.patch(f"/schedules/{sid}", json={"cron": "0 * * * *", "enabled": False},
                         headers=h)
        assert r.status_code == 200, r.text
