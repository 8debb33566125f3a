"""One schedule that fails harms no other: each fires in its own transaction, and a failure
is recorded on the schedule (``last_error`` in the API) with its window moved on."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from sqlalchemy import select

from store.db import session_scope
from store.dispatch import client
from store.tables import Schedule
from store.tables import Study as StudyRow
from tests.service.conftest import Service
from tests.service.helpers import surrogate_document
from worker.beat import tick


def _schedule(svc: Service, who: str, name: str) -> int:
    body = {"name": name, "cron": "0 * * * *", "template": surrogate_document()}
    r = svc.client.post("/schedules", json=body, headers=svc.headers(who))
    assert r.status_code == 201, r.text
    sid: int = r.json()["id"]
    return sid


def test_a_failing_schedule_is_marked_and_the_others_still_fire(svc: Service) -> None:
    broken = _schedule(svc, "alice", "broken")
    long_name = _schedule(svc, "alice", "n" * 200)  # valid, but with the time it overflowed
    good = _schedule(svc, "bob", "good")
    past = datetime.now(UTC) - timedelta(hours=2)
    with session_scope(svc.settings.database_url) as s:
        for i, sched_id in enumerate((broken, long_name, good)):
            row = s.get(Schedule, sched_id)
            assert row is not None
            row.next_fire_at = past + timedelta(seconds=i)  # the broken one is due first
            if sched_id == broken:  # a template that no longer validates
                row.template = {**row.template, "factors": []}
    app = client(svc.settings)
    try:
        started = tick(app, svc.settings)
        with session_scope(svc.settings.database_url) as s:
            fired = {
                r.schedule_id: r.name
                for r in s.scalars(select(StudyRow).where(StudyRow.id.in_(started)))
            }
        assert set(fired) >= {long_name, good} and broken not in fired
        assert len(fired[long_name]) <= 200 and fired[long_name].startswith("nnn")
        assert fired[good].startswith("good ")
        out = svc.client.get(f"/schedules/{broken}", headers=svc.headers("alice")).json()
        assert out["last_error"] and "factors" in out["last_error"]
        assert datetime.fromisoformat(out["next_fire_at"]) > datetime.now(UTC)
        ok = svc.client.get(f"/schedules/{good}", headers=svc.headers("bob")).json()
        assert ok["last_error"] is None
        assert not set(tick(app, svc.settings)) & set(started)  # nothing fires twice
    finally:
        for who, sched_id in (("alice", broken), ("alice", long_name), ("bob", good)):
            for st in svc.client.get(
                f"/schedules/{sched_id}/studies", headers=svc.headers(who)
            ).json():
                svc.client.post(f"/studies/{st['id']}/cancel", headers=svc.headers(who))
            svc.client.delete(f"/schedules/{sched_id}", headers=svc.headers(who))
