"""Ids are never reused, and run task ids carry the study's nonce (SQLite and PostgreSQL).

SQLite's plain rowid hands the id of a deleted newest row out again; a study that got the
id of a deleted one met the task ids the workers had revoked at the delete, and its runs
were discarded and re-sent for as long as the workers lived.
"""

from __future__ import annotations

import uuid
from pathlib import Path

from sqlalchemy import func, select, text

from solver.study import study_from_mapping
from store.db import dispose_all, session_scope
from store.dispatch import run_task_id
from store.migrate import upgrade
from store.studies import create_study
from store.tables import Event, Run, Study
from tests.service.conftest import Service
from tests.service.helpers import surrogate_document


def _create(svc: Service) -> dict[str, object]:
    r = svc.client.post("/studies", json=surrogate_document(), headers=svc.headers("alice"))
    assert r.status_code == 201, r.text
    body: dict[str, object] = r.json()
    return body


def test_the_id_of_a_deleted_newest_study_is_not_given_again(svc: Service) -> None:
    h = svc.headers("alice")
    first = _create(svc)
    with session_scope(svc.settings.database_url) as s:
        last_run = s.scalar(select(func.max(Run.id)))
        last_event = s.scalar(select(func.max(Event.id)))
    assert svc.client.delete(f"/studies/{first['id']}", headers=h).status_code == 204
    second = _create(svc)
    assert int(str(second["id"])) > int(str(first["id"]))
    with session_scope(svc.settings.database_url) as s:
        runs = s.scalars(select(Run.id).where(Run.study_id == second["id"])).all()
        events = s.scalars(select(Event.id).where(Event.study_id == second["id"])).all()
    assert min(runs) > int(last_run or 0) and min(events) > int(last_event or 0)


def test_run_task_ids_carry_the_studys_nonce(svc: Service) -> None:
    a, b = _create(svc), _create(svc)
    with session_scope(svc.settings.database_url) as s:
        nonces = [s.get(Study, x["id"]).task_nonce for x in (a, b)]  # type: ignore[union-attr]
    assert all(n and len(n) == 8 for n in nonces) and nonces[0] != nonces[1]
    assert {run_task_id("p", 5, 1, n) for n in nonces} == {f"p-study-5-{n}-run-1" for n in nonces}
    assert run_task_id("p", 5, 1, None) == "p-study-5-run-1"  # studies stored before 0002


def test_migration_0002_keeps_every_row_and_stops_reuse_on_sqlite(tmp_path: Path) -> None:
    url = f"sqlite:///{tmp_path / 'old.db'}"
    upgrade(url, "0001")
    study = study_from_mapping(surrogate_document())
    with session_scope(url) as s:
        for _ in range(2):
            s.execute(
                text(
                    "INSERT INTO studies (owner, name, document, state, n_runs, "
                    "cancel_requested, created_at) VALUES ('o', 'n', '{}', 'done', 0, 0, "
                    "'2026-01-01 00:00:00')"
                )
            )
        s.execute(
            text(
                "INSERT INTO runs (study_id, run_no, std_order, block, point_type, factors, "
                "coded, state, attempts, cancel_requested, queued_at) VALUES (2, 1, 1, 1, '', "
                "'{}', '{}', 'completed', 1, 0, '2026-01-01 00:00:00')"
            )
        )
    upgrade(url)
    with session_scope(url) as s:
        assert s.scalar(select(func.count()).select_from(Study)) == 2
        assert s.scalar(select(func.count()).select_from(Run)) == 1  # not cascaded away
        s.execute(text("DELETE FROM studies WHERE id = 2"))
        assert s.scalar(select(func.count()).select_from(Run)) == 0  # foreign keys back on
        row = create_study(s, f"m-{uuid.uuid4().hex[:4]}", study, max_runs=100)
        assert row.id == 3
    dispose_all()
