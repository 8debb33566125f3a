"""The store on SQLite and PostgreSQL: migrations, and exactly-once state changes."""

from __future__ import annotations

import threading
import uuid

from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import select

from solver.study import study_from_mapping
from store import runs as run_store
from store.db import engine_for, session_scope
from store.studies import create_study
from store.tables import Base, Run, Study
from tests.service.conftest import Service
from tests.service.helpers import surrogate_document


def test_migrations_build_exactly_the_tables(svc: Service) -> None:
    with engine_for(svc.settings.database_url).connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn), Base.metadata)
    assert diff == []


def _new_study(svc: Service) -> tuple[int, list[int]]:
    study = study_from_mapping(surrogate_document())
    with session_scope(svc.settings.database_url) as s:
        row = create_study(s, f"store-{uuid.uuid4().hex[:6]}", study, max_runs=100)
        ids = list(s.scalars(select(Run.id).where(Run.study_id == row.id).order_by(Run.run_no)))
        return row.id, ids


def test_a_stolen_claim_cannot_write_and_a_completed_run_is_never_claimed(svc: Service) -> None:
    url = svc.settings.database_url
    _, ids = _new_study(svc)
    with session_scope(url) as s:
        first = run_store.claim(s, ids[0], token="first", worker="w1")
    with session_scope(url) as s:  # redelivery after the first holder was presumed dead
        second = run_store.claim(s, ids[0], token="second", worker="w2")
    assert first is not None and second is not None and second.attempt == 2
    with session_scope(url) as s:
        assert (
            run_store.complete(s, first, {"chopping_rate": 1.0}, 1.0) is run_store.Settled.ignored
        )
    with session_scope(url) as s:
        assert run_store.complete(s, second, {"chopping_rate": 2.0}, 1.0) is run_store.Settled.open
    with session_scope(url) as s:
        assert run_store.claim(s, ids[0], token="third", worker="w3") is None
        run = s.get(Run, ids[0])
        assert run is not None and run.result == {"chopping_rate": 2.0} and run.attempts == 2


def test_concurrent_completions_close_the_study_exactly_once(svc: Service) -> None:
    url = svc.settings.database_url
    _, ids = _new_study(svc)
    claims = []
    for rid in ids:
        with session_scope(url) as s:
            c = run_store.claim(s, rid, token=uuid.uuid4().hex, worker="w")
            assert c is not None
            claims.append(c)
    outcomes: list[run_store.Settled] = []
    lock = threading.Lock()
    barrier = threading.Barrier(len(claims))

    def finish(c: run_store.Claim) -> None:
        barrier.wait()
        with session_scope(url) as s:
            got = run_store.complete(s, c, {"chopping_rate": 1.0, "throwing_cv": 2.0}, 0.1)
        with lock:
            outcomes.append(got)

    threads = [threading.Thread(target=finish, args=(c,)) for c in claims]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert outcomes.count(run_store.Settled.analyse) == 1
    assert outcomes.count(run_store.Settled.open) == len(claims) - 1


def test_a_claim_waits_for_a_cancel_instead_of_deadlocking(svc: Service) -> None:
    """A cancel holds the study's row while it closes the runs; a claim arriving then must
    wait for the study before it touches its run. (It used to take the run first and then
    wait for the study through its event row: on PostgreSQL the two deadlocked and the
    cancel request failed.) The claim then finds the study cancelled and takes nothing."""
    url = svc.settings.database_url
    study_id, ids = _new_study(svc)
    got: list[object] = []
    cancel = session_scope(url)
    s = cancel.__enter__()
    try:
        s.execute(select(Study.id).where(Study.id == study_id).with_for_update())
        claimer = threading.Thread(
            target=lambda: got.append(_claim_in_own_session(url, ids[0])), daemon=True)
        claimer.start()
        claimer.join(1.0)  # PostgreSQL: blocked on the study; SQLite: waits for the writer
        assert run_store.cancel_study(s, study_id)
    finally:
        cancel.__exit__(None, None, None)
    claimer.join(30.0)
    assert not claimer.is_alive()
    assert got == [None]
    with session_scope(url) as s2:
        run = s2.get(Run, ids[0])
        assert run is not None and run.state == "cancelled"


def _claim_in_own_session(url: str, run_id: int) -> object:
    with session_scope(url) as s:
        return run_store.claim(s, run_id, token="late", worker="w")
