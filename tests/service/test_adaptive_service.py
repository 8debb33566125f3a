"""An adaptive study in the service: batches queued as ordinary runs by the real workers on
the surrogate backend, the loop's verdict and the quadratic RSM in the analysis, and the
loop resumed from the store after a crash between batches. SQLite and PostgreSQL."""

from __future__ import annotations

import uuid
from datetime import timedelta
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy import select

from solver.adaptive import decide
from solver.adaptive.loop import actual_points
from solver.backends import get_backend
from solver.study import Study, study_from_mapping
from store import runs as run_store
from store import sweep as waiting
from store.adaptive import add_batch
from store.db import session_scope
from store.dispatch import client, enqueue_analysis, enqueue_runs
from store.keys import authenticate
from store.rundirs import run_dir
from store.studies import create_study
from store.tables import Run, utcnow
from store.tables import Study as StudyRow
from tests.service.conftest import Service
from tests.service.helpers import surrogate_document, wait_for
from worker.adaptive import observations
from worker.analysis import results_table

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


def test_bad_adaptive_study_is_refused_before_anything_is_queued(live: Service) -> None:
    doc = _adaptive_document(5)  # the initial Latin hypercube has 8 runs
    r = live.client.post("/studies", json=doc, headers=live.headers("alice"))
    assert r.status_code == 422
    assert "smaller than the initial design" in r.text
    doc = _adaptive_document(14)
    doc["responses"][1]["goal"] = "none"
    r = live.client.post("/studies", json=doc, headers=live.headers("alice"))
    assert r.status_code == 422 and "no goal" in r.text
    before = live.client.get("/studies", headers=live.headers("alice")).json()["total"]
    for design, text in (({"tolerance": {"location": 1e-5}}, "cannot be met"),
                         ({"tolerance": {"patience": 7}}, "stopping rule cannot be met")):
        r = live.client.post("/studies", json=_adaptive_document(14, **design),
                             headers=live.headers("alice"))
        detail = r.json()["detail"]
        assert r.status_code == 422 and text in detail["message"]
        assert detail["field"].startswith("design") and "hint" in detail
    assert live.client.get("/studies", headers=live.headers("alice")).json()["total"] == before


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
    assert live.completed_counts(sid) == {r.run_no: 1 for r in runs}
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
                     queued[0].document, nonce=queued[0].nonce)
    if analysing:
        enqueue_analysis(app, svc.settings, sid)


def _complete_by_hand(svc: Service, study: Study, sid: int, tmp: Path) -> list[Any]:
    """Run the study's queued runs the way a worker does, with the store functions it uses,
    and send nothing afterwards (the process that did this died)."""
    backend = get_backend(study)
    with session_scope(svc.settings.database_url) as s:
        ids = [r.id for r in s.scalars(select(Run).where(Run.study_id == sid,
                                                         Run.state == "queued"))]
    settled = []
    for run_id in ids:
        with session_scope(svc.settings.database_url) as s:
            claim = run_store.claim(s, run_id, token=uuid.uuid4().hex, worker="gone")
            assert claim is not None
        result = backend.run(claim.factors, run_dir(tmp, sid, claim.run_no))
        with session_scope(svc.settings.database_url) as s:
            settled.append(run_store.complete(s, claim, result, 0.01))
    return settled


def test_a_restarted_service_resumes_the_loop_from_the_store(live: Service,
                                                              tmp_path: Path) -> None:
    """Two crashes of an earlier service: after the initial runs completed (the study is left
    ``analysing``, no analysis message), and after the loop had committed its first batch
    (queued runs, no messages). The live workers, fresh processes, go on from the store once
    the sweeper's re-sends arrive."""
    study = study_from_mapping(_adaptive_document(11, max_batch=1))
    with session_scope(live.settings.database_url) as s:
        who = authenticate(s, live.keys["alice"])
        assert who is not None
        sid = create_study(s, who.owner, study, max_runs=100).id
        document = s.get(StudyRow, sid).document  # type: ignore[union-attr]
    settled = _complete_by_hand(live, study, sid, tmp_path)
    assert settled[-1] is run_store.Settled.analyse  # ...and that process died here
    # the next one decided, committed the batch, and died before sending it
    with session_scope(live.settings.database_url) as s:
        runs = list(s.scalars(select(Run).where(Run.study_id == sid)))
        s.expunge_all()
    table = results_table(study, runs)
    decision = decide(study, observations(study, table), spent=len(runs), free=1)
    assert decision.action == "run" and len(decision.points) == 1
    coded = [dict(zip([f.name for f in study.factors], map(float, p), strict=True))
             for p in decision.points]
    with session_scope(live.settings.database_url) as s:
        added = add_batch(s, sid, list(zip(actual_points(study, decision.points), coded,
                                           strict=True)))
        assert added == [(added[0][0], 9)]
        assert add_batch(s, sid, []) is None  # the study runs again: no second batch
    before = _runs(live, sid)
    assert _study(live, sid)["state"] == "running"
    _resend_for(live, sid)  # what the restarted service's sweeper does
    _done(live, sid)
    runs = _runs(live, sid)
    assert len(runs) >= 10  # the rule needs three checkpoints (8 + 1 + 1) to stop
    assert [r.run_no for r in runs] == list(range(1, len(runs) + 1))
    assert all(r.state == "completed" for r in runs)
    assert [(r.run_no, r.factors) for r in runs[: len(before)]] == [
        (r.run_no, r.factors) for r in before]
    assert [r.block for r in runs] == [1] * 8 + list(range(2, len(runs) - 6))
    assert live.completed_counts(sid) == {r.run_no: 1 for r in runs}
    a = live.client.get(f"/studies/{sid}/analysis", headers=live.headers("alice")).json()
    assert a["status"] == "ok" and a["result"]["adaptive"]["runs"] == len(runs)
    assert document["design"]["type"] == "adaptive"
