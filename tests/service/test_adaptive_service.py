"""An adaptive study in the service: batches queued as ordinary runs by the real workers on
the surrogate backend, the loop's verdict and the quadratic RSM in the analysis, and the
loop resumed from the store after the workers are restarted with their messages lost.
SQLite and PostgreSQL."""

from __future__ import annotations

from datetime import timedelta
from typing import Any

import pytest
from sqlalchemy import func, select

from store import sweep as waiting
from store.db import session_scope
from store.dispatch import client, enqueue_analysis, enqueue_runs
from store.tables import Event, Run, utcnow
from tests.service.conftest import Service
from tests.service.helpers import surrogate_document, wait_for

pytestmark = pytest.mark.timeout(240)


def _adaptive_document(budget: int, **design: Any) -> dict[str, Any]:
    doc = surrogate_document(cost_s=0.02)
    doc["design"] = {"type": "adaptive", "budget": budget, "seed": 5, **design}
    return doc


def _submit(svc: Service, doc: dict[str, Any]) -> int:
    r = svc.client.post("/studies", json=doc, headers=svc.headers("alice"))
    assert r.status_code == 201, r.text
    sid: int = r.json()["id"]
    return sid


def _study(svc: Service, sid: int) -> dict[str, Any]:
    body: dict[str, Any] = svc.client.get(f"/studies/{sid}", headers=svc.headers("alice")).json()
    return body


def _runs(svc: Service, sid: int) -> list[Run]:
    with session_scope(svc.settings.database_url) as s:
        rows = list(s.scalars(select(Run).where(Run.study_id == sid).order_by(Run.run_no)))
        s.expunge_all()
    return rows


def _done(svc: Service, sid: int, timeout: float = 180) -> dict[str, Any]:
    return wait_for(lambda: (b := _study(svc, sid))["state"] == "done" and b, timeout,
                    f"adaptive study {sid} to finish")


def _completed_events(svc: Service, sid: int) -> dict[int, int]:
    with session_scope(svc.settings.database_url) as s:
        rows = s.execute(
            select(Event.run_no, func.count())
            .where(Event.study_id == sid, Event.kind == "run", Event.state == "completed")
            .group_by(Event.run_no)
        ).all()
    return {int(no or 0): int(n) for no, n in rows}


def test_bad_adaptive_study_is_refused_before_anything_is_queued(live: Service) -> None:
    doc = _adaptive_document(5)  # the initial Latin hypercube has 8 runs
    r = live.client.post("/studies", json=doc, headers=live.headers("alice"))
    assert r.status_code == 422
    assert "smaller than the initial design" in r.text
    doc = _adaptive_document(14)
    doc["responses"][1]["goal"] = "none"
    r = live.client.post("/studies", json=doc, headers=live.headers("alice"))
    assert r.status_code == 422 and "no goal" in r.text


def test_adaptive_study_runs_batch_by_batch_to_its_analysis(live: Service) -> None:
    sid = _submit(live, _adaptive_document(11))
    body = _done(live, sid)
    runs = _runs(live, sid)
    assert 8 < len(runs) <= 11
    assert all(r.state == "completed" and r.attempts == 1 for r in runs)
    assert [r.block for r in runs[:8]] == [1] * 8  # the initial design
    later = sorted({r.block for r in runs[8:]})
    assert later[0] == 2 and all(r.point_type == "adaptive" for r in runs[8:])
    # the first batch fills the simulation worker's two free slots (not the analysis one)
    assert sum(r.block == 2 for r in runs) == 2
    assert body["progress"]["counts"]["completed"] == len(runs)
    assert _completed_events(live, sid) == {r.run_no: 1 for r in runs}
    a = live.client.get(f"/studies/{sid}/analysis", headers=live.headers("alice")).json()
    assert a["status"] == "ok", a["error"]
    assert a["runs_used"] == len(runs)
    res = a["result"]
    assert res["adaptive"]["stopped"] in ("stable", "budget")
    assert res["adaptive"]["runs"] == len(runs) and res["adaptive"]["budget"] == 11
    if len(runs) < 11:
        assert res["adaptive"]["stopped"] == "stable"
    for name in ("chopping_rate", "throwing_cv"):
        r = res["responses"][name]
        assert r["model"]["order"] == "quadratic"
        assert {"A^2", "B^2", "C^2"} <= {row["source"] for row in r["anova"]}
    assert res["optimum"]["desirability"] > 0


def _resend_for(svc: Service, sid: int) -> None:
    """What beat's sweeper does after a restart, for this study only (the shared database
    holds other tests' studies whose messages were dropped on purpose)."""
    app = client(svc.settings)
    later = utcnow() + timedelta(seconds=svc.settings.sweep_grace_s + 1)
    with session_scope(svc.settings.database_url, readonly=True) as s:
        queued = [r for r in waiting.queued_runs_before(s, later) if r.study_id == sid]
        analysing = sid in waiting.analysing_before(s, later)
    if queued:
        enqueue_runs(app, svc.settings, sid, [(r.run_id, r.run_no) for r in queued],
                     queued[0].document)
    if analysing:
        enqueue_analysis(app, svc.settings, sid)


def test_restarted_workers_resume_the_loop_from_the_store(live: Service) -> None:
    sid = _submit(live, _adaptive_document(11, max_batch=1, tolerance={"patience": 2}))
    wait_for(lambda: any(r.block >= 2 for r in _runs(live, sid)), 150,
             "the loop's first batch")
    live.stop_workers()
    before = _runs(live, sid)
    live.ensure_workers()  # fresh processes, and the queues' messages are gone
    _resend_for(live, sid)
    _done(live, sid)
    runs = _runs(live, sid)
    # the rule needs 3 checkpoints (8 + 1 + 1 runs) before it may stop: the loop went on
    # after the restart whenever it came before the 10th run, as it does but for a race
    assert len(runs) >= max(10, len(before))
    assert [r.run_no for r in runs] == list(range(1, len(runs) + 1))
    assert all(r.state == "completed" for r in runs)
    assert _completed_events(live, sid) == {r.run_no: 1 for r in runs}
    # the runs made before the restart are kept as they were, and the loop went on
    assert [(r.run_no, r.factors) for r in runs[: len(before)]] == [
        (r.run_no, r.factors) for r in before]
    blocks = [r.block for r in runs]
    assert blocks == sorted(blocks) and max(blocks) >= 3
    a = live.client.get(f"/studies/{sid}/analysis", headers=live.headers("alice")).json()
    assert a["status"] == "ok" and a["result"]["adaptive"]["runs"] == len(runs)
