"""The hot study GETs pass each study's stored answer JSON on (store/answers.py): their
bytes are the ORM/pydantic path's for documents whose stored ``json.dumps`` text differs
from pydantic's (non-ASCII, tiny and huge floats, nested lists, escapes), a row without
the JSON is answered by the old path, and migration 0011 backfills the rows before it
(SQLite and PostgreSQL)."""

from __future__ import annotations

import json
import uuid
from datetime import UTC, datetime, timedelta
from typing import Any

from pydantic import TypeAdapter
from sqlalchemy import select, text, update

from api.schemas import StudyOut, StudyPage
from store.db import session_scope
from store.keys import create_key
from store.migrate import upgrade
from store.studies import progress
from store.tables import Study
from tests.service.conftest import Service

ODD: list[dict[str, Any]] = [
    {"name": "Häcksler µm — 刀 \U0001f600", "unit": "m³/h", "note": "\u2028 tab\t nl\n"},
    {"tolerances": [1e-05, 1e300, -0.0, 5e-324, 1.7976931348623157e308, 0.1 + 0.2, 1e16],
     "ints": [0, -7, 10**20], "flag": True, "none": None},
    {"nested": [[1, [2.5, {"ü": [None, [], {}]}]], [[[]]]], "quote": 'a "b" \\ c / d'},
]
"""Documents as the hot GETs get them from the table; the stored column's text of each
(``json.dumps``) differs from pydantic's answer of it."""


def _expected(s: Any, row: Study) -> StudyOut:
    return StudyOut.of(row, progress(s, row).as_dict())


def _json(model: StudyOut | StudyPage) -> bytes:
    """What FastAPI answers for a response model (``TypeAdapter(...).dump_json``)."""
    return TypeAdapter(type(model)).dump_json(model)


def test_hot_reads_answer_odd_documents_as_the_orm_and_pydantic_path(svc: Service) -> None:
    url = svc.settings.database_url
    owner = f"dora-{uuid.uuid4().hex[:8]}"
    start = datetime(2026, 12, 1, 8, 30, 0, 123456, tzinfo=UTC)
    with session_scope(url) as s:
        h = {"X-API-Key": create_key(s, owner, "user")}
        rows = [Study(owner=owner, name=f"odd {i} é", document=doc, state="done", n_runs=0,
                      created_at=start, finished_at=start + timedelta(seconds=1.5 + i))
                for i, doc in enumerate([*ODD, ODD[0]])]
        s.add_all(rows)
        s.flush()
        ids = [r.id for r in rows]
        assert all(r.document_json is not None for r in rows)
    # the last one as a row stored without the JSON (e.g. by code before migration 0011)
    with session_scope(url) as s:
        s.execute(update(Study).where(Study.id == ids[-1]).values(document_json=None))
    with session_scope(url) as s:
        orm = [s.get(Study, i) for i in ids]
        one = {r.id: _json(_expected(s, r)) for r in orm if r is not None}
        page = _json(StudyPage(items=[_expected(s, r) for r in reversed(orm) if r is not None],
                               total=len(ids), limit=50, offset=0))
    for sid in ids:
        got = svc.client.get(f"/studies/{sid}", headers=h)
        assert got.status_code == 200 and got.headers["content-type"] == "application/json"
        assert got.content == one[sid]
    listed = svc.client.get("/studies", headers=h)
    assert listed.headers["content-type"] == "application/json"
    assert listed.content == page
    two = svc.client.get("/studies?limit=2&offset=1", headers=h)
    assert two.json()["items"] == [json.loads(one[ids[2]]), json.loads(one[ids[1]])]
    # the passed-on text is not the stored column's: what made passing that on impossible
    body = one[ids[1]]
    assert b"0.00001" in body and b"1e+300" in body and b"1e-05" not in body
    assert "m³/h".encode() in one[ids[0]] and b"\\u00b3" not in one[ids[0]]
    assert json.dumps(ODD[1]) == json.dumps(json.loads(one[ids[1]])["document"])
    assert json.dumps(ODD[1]).encode() not in body


def test_a_new_document_writes_its_answer_json_in_the_same_row(svc: Service) -> None:
    """Every write of a document (a creation, re-optimisation's criteria) goes through the
    table's setter, so the JSON can never describe an older document."""
    r = svc.client.post("/studies", json={**_surrogate(), "name": "ünï"},
                        headers=svc.headers("alice"))
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    got = svc.client.get(f"/studies/{sid}", headers=svc.headers("alice"))
    assert got.json()["document"] == r.json()["document"]
    with session_scope(svc.settings.database_url) as s:
        row = s.get(Study, sid)
        assert row is not None
        assert row.document_json == TypeAdapter(dict[str, Any]).dump_json(row.document).decode()
        row.document = {**row.document, "name": "changed ✓"}
    with session_scope(svc.settings.database_url) as s:
        fresh = s.get(Study, sid)
        assert fresh is not None and json.loads(fresh.document_json or "")["name"] == "changed ✓"
    got = svc.client.get(f"/studies/{sid}", headers=svc.headers("alice")).json()
    assert got["document"]["name"] == "changed ✓"


def _surrogate() -> dict[str, Any]:
    from tests.service.helpers import surrogate_document

    return surrogate_document()


def test_migration_0011_backfills_the_answer_json_of_existing_rows(empty_database: str) -> None:
    """Rows stored at 0010 (more than one batch of them) get the JSON their answers would
    have; a document pydantic cannot write (a lone surrogate) stays NULL, for the old path;
    after an interrupted run (the column there, a row written) it ends the backfill."""
    upgrade(empty_database, "0010")
    docs = [ODD[i % len(ODD)] | {"i": i} for i in range(1203)]
    docs[700] = {"bad": "\ud800"}
    insert = text("INSERT INTO studies (owner, name, document, state, n_runs, "
                  "cancel_requested, created_at) VALUES ('o', 'n', :d, 'done', 0, false, "
                  "'2026-12-01 00:00:00')")
    with session_scope(empty_database) as s:
        s.execute(insert, [{"d": json.dumps(d)} for d in docs])
        # as an interrupted run of 0011 leaves it: the column added, some rows written
        s.execute(text("ALTER TABLE studies ADD COLUMN document_json TEXT"))
        s.execute(text("UPDATE studies SET document_json = 'kept' WHERE id = 2"))
    upgrade(empty_database)
    with session_scope(empty_database) as s:
        rows = s.scalars(select(Study).order_by(Study.id)).all()
        assert [r.document for r in rows] == docs
        assert rows[700].document_json is None
        assert rows[1].document_json == "kept"  # written before: not done again
        for r in rows[:1] + rows[2:700] + rows[701:]:
            answer = _json(StudyOut.of(r, progress(s, r).as_dict()))
            assert r.document_json is not None
            assert answer.endswith(b'"document":' + r.document_json.encode() + b"}")
