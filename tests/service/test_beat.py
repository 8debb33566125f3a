"""Schedules: cron in a time zone, fired by beat from the database, once per window."""

from __future__ import annotations

import itertools
from datetime import UTC, datetime, timedelta

from sqlalchemy import func, select

from store import schedules
from store.db import session_scope
from store.dispatch import client
from store.tables import Schedule
from store.tables import Study as StudyRow
from tests.service.conftest import Service
from tests.service.helpers import surrogate_document
from worker.beat import tick


def test_next_fire_follows_the_time_zone_across_daylight_saving() -> None:
    # 01:00 in Berlin is 00:00 UTC in winter and 23:00 UTC the day before in summer.
    winter = schedules.next_fire(
        "0 1 * * *", "Europe/Berlin", datetime(2026, 1, 10, 12, tzinfo=UTC)
    )
    assert winter == datetime(2026, 1, 11, 0, 0, tzinfo=UTC)
    summer = schedules.next_fire(
        "0 1 * * *", "Europe/Berlin", datetime(2026, 7, 10, 12, tzinfo=UTC)
    )
    assert summer == datetime(2026, 7, 10, 23, 0, tzinfo=UTC)


def test_schedule_api_validates_and_reports_next_fire(svc: Service) -> None:
    h = svc.headers("alice")
    body = {
        "name": "nightly",
        "cron": "0 1 * * *",
        "timezone": "Europe/Berlin",
        "template": surrogate_document(),
    }
    r = svc.client.post("/schedules", json=body, headers=h)
    assert r.status_code == 201, r.text
    sched = r.json()
    nxt = datetime.fromisoformat(sched["next_fire_at"])
    assert timedelta(0) < nxt - datetime.now(UTC) <= timedelta(days=1)
    for bad, field in (
        ({"cron": "61 * * * *"}, "cron"),
        ({"timezone": "Mars/Olympus"}, "timezone"),
        ({"template": {"name": "x"}}, "factors"),
    ):
        r = svc.client.post("/schedules", json={**body, **bad}, headers=h)
        assert r.status_code == 422 and r.json()["detail"]["field"] == field, r.text
    sid = sched["id"]
    r = svc.client.patch(f"/schedules/{sid}", json={"enabled": False}, headers=h)
    assert r.status_code == 200 and r.json()["enabled"] is False
    assert svc.client.get(f"/schedules/{sid}", headers=svc.headers("bob")).status_code == 404
    assert svc.client.delete(f"/schedules/{sid}", headers=h).status_code == 204


def test_fire_times_are_next_fire_repeated_in_the_zone() -> None:
    # weekdays at 01:00 Berlin from Friday 2026-03-27: Fri, Mon, Tue (summer time from
    # Sunday 29 March, so 00:00 UTC becomes 23:00 UTC the day before)
    after = datetime(2026, 3, 26, 12, tzinfo=UTC)
    fires = schedules.fire_times("0 1 * * 1-5", "Europe/Berlin", after, 3)
    assert fires == [
        datetime(2026, 3, 27, 0, 0, tzinfo=UTC),
        datetime(2026, 3, 29, 23, 0, tzinfo=UTC),
        datetime(2026, 3, 30, 23, 0, tzinfo=UTC),
    ]
    assert fires[0] == schedules.next_fire("0 1 * * 1-5", "Europe/Berlin", after)
    assert fires[1] == schedules.next_fire("0 1 * * 1-5", "Europe/Berlin", fires[0])


def test_schedules_list_their_next_five_firings_and_a_cron_previews(svc: Service) -> None:
    h = svc.headers("alice")
    body = {
        "name": "hourly",
        "cron": "30 */2 * * *",
        "timezone": "Asia/Kolkata",
        "template": surrogate_document(),
    }
    sched = svc.client.post("/schedules", json=body, headers=h).json()
    fires = [datetime.fromisoformat(t) for t in sched["next_firings"]]
    assert len(fires) == 5
    assert fires[0] == datetime.fromisoformat(sched["next_fire_at"])
    assert fires == sorted(fires) and fires[0] > datetime.now(UTC)
    # every 2 h at :30 Kolkata time (UTC+5:30): on the hour in UTC, odd hours
    assert all(t.minute == 0 and t.hour % 2 == 1 for t in fires), fires
    assert all(b - a == timedelta(hours=2) for a, b in itertools.pairwise(fires))
    listed = svc.client.get("/schedules", headers=h).json()
    mine = next(s for s in listed if s["id"] == sched["id"])
    assert mine["next_firings"] == sched["next_firings"]
    off = svc.client.patch(f"/schedules/{sched['id']}", json={"enabled": False}, headers=h)
    assert off.json()["next_firings"] == []

    r = svc.client.post(
        "/schedules/preview", json={"cron": "0 1 * * *", "timezone": "Europe/Berlin"}, headers=h
    )
    assert r.status_code == 200, r.text
    preview = [datetime.fromisoformat(t) for t in r.json()["next_firings"]]
    assert preview[0] == schedules.next_fire("0 1 * * *", "Europe/Berlin", datetime.now(UTC))
    assert len(preview) == 5 and all(
        b - a in (timedelta(hours=23), timedelta(hours=24), timedelta(hours=25))
        for a, b in itertools.pairwise(preview)
    )
    r = svc.client.post("/schedules/preview", json={"cron": "0 0 1 1 *", "count": 3}, headers=h)
    assert [datetime.fromisoformat(t).month for t in r.json()["next_firings"]] == [1, 1, 1]
    for bad, field in (
        ({"cron": "61 * * * *"}, "cron"),
        ({"cron": "0 0 30 2 *"}, "cron"),  # never fires
        ({"cron": "* * * * *"}, "cron"),  # more often than the minimum interval
        ({"cron": "0 1 * * *", "timezone": "Mars/Olympus"}, "timezone"),
        ({"cron": "0 1 * * *", "count": 51}, "count"),
        ({"cron": "0 1 * * *", "count": 0}, "count"),
    ):
        r = svc.client.post("/schedules/preview", json=bad, headers=h)
        assert r.status_code == 422, (bad, r.text)
        assert r.json()["detail"]["field"] == field, r.text
    r = svc.client.post("/schedules/preview", json={"cron": "0 1 * * *"})
    assert r.status_code == 401


def _of_schedule(svc: Service, sched_id: int, started: list[int]) -> list[int]:
    """The studies of ``started`` that schedule ``sched_id`` fired. A tick fires every due
    schedule of the database, and the session's other tests leave hourly schedules that
    fall due when the suite runs across the hour."""
    with session_scope(svc.settings.database_url, readonly=True) as s:
        mine = set(s.scalars(select(StudyRow.id).where(
            StudyRow.id.in_(started), StudyRow.schedule_id == sched_id)))
    return [sid for sid in started if sid in mine]


def test_beat_fires_a_missed_window_once(svc: Service) -> None:
    h = svc.headers("alice")
    body = {
        "name": "hourly",
        "cron": "0 * * * *",
        "timezone": "UTC",
        "template": surrogate_document(),
    }
    sched = svc.client.post("/schedules", json=body, headers=h).json()
    # Beat was down for three days: the stored next fire time is long past.
    with session_scope(svc.settings.database_url) as s:
        row = s.get(Schedule, sched["id"])
        assert row is not None
        row.next_fire_at = datetime.now(UTC) - timedelta(days=3)
    app = client(svc.settings)
    started = _of_schedule(svc, sched["id"], tick(app, svc.settings))
    assert len(started) == 1
    # the next window is in the future now
    assert _of_schedule(svc, sched["id"], tick(app, svc.settings)) == []
    with session_scope(svc.settings.database_url) as s:
        row = s.get(Schedule, sched["id"])
        assert row is not None and row.next_fire_at is not None
        assert row.next_fire_at > datetime.now(UTC)
        n = s.scalar(
            select(func.count()).select_from(StudyRow).where(StudyRow.schedule_id == row.id)
        )
        assert n == 1
    history = svc.client.get(f"/schedules/{sched['id']}/studies", headers=h).json()
    assert [st["id"] for st in history] == started
    assert history[0]["name"].startswith("hourly ") and history[0]["n_runs"] == 17
    svc.client.post(f"/studies/{started[0]}/cancel", headers=h)
