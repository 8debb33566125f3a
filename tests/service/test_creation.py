"""What a creation stores and sends (SQLite and PostgreSQL): one run row per design point,
one message per run row, and each message the one Celery's ``send_task`` writes for it.

``POST /studies`` inserts its runs with ``INSERT ... RETURNING`` and builds its run
messages from one Celery message per study (store/dispatch.py); workers, leases and the
sweeper rely on exactly one message per run, carrying the run's id under its
deterministic task id. Read back from Redis as a worker would get them.
"""

from __future__ import annotations

import base64
import contextlib
import json
import uuid
from collections.abc import Callable, Iterator
from typing import Any

import pytest
import redis
from celery._state import _task_stack
from sqlalchemy import select

from api import documents
from solver.design import build_design
from store.db import session_scope
from store.dispatch import (
    ANALYSE_TASK,
    SIMULATE_TASK,
    client,
    enqueue_runs,
    run_task_id,
    time_limits,
)
from store.tables import Run
from store.tables import Study as StudyRow
from tests.service.conftest import Service
from tests.service.helpers import surrogate_document, two_run_document
from worker.app import make_app
from worker.sweeper import _queue_keys


def _messages(r: redis.Redis, queue: str) -> list[dict[str, Any]]:
    """Every message waiting in ``queue`` (all priorities), oldest first, body decoded."""
    found = []
    for key in _queue_keys([queue]):
        for raw in reversed(r.lrange(key, 0, -1)):  # LPUSH: the newest is first
            message = json.loads(raw)
            assert message["properties"]["body_encoding"] == "base64"
            message["body"] = json.loads(base64.b64decode(message["body"]))
            found.append(message)
    return found


def _comparable(message: dict[str, Any]) -> dict[str, Any]:
    """The message less what differs between any two sends of one task: kombu's delivery
    tag (a fresh uuid per message) and ``reply_to`` (the sending thread's id)."""
    properties = {k: v for k, v in message["properties"].items()
                  if k not in ("delivery_tag", "reply_to")}
    return {**message, "properties": properties}


def _reference(app: Any, queue: str, task_id: str, run_id: int, soft: float,
               hard: float) -> None:
    """The run's message as the code before creation's own message building sent it."""
    with app.producer_or_acquire() as producer:
        app.send_task(SIMULATE_TASK, args=[run_id], task_id=task_id, queue=queue,
                      soft_time_limit=soft, time_limit=hard, producer=producer, declare=[])


def test_every_run_of_a_created_study_has_one_message_the_one_celery_writes(
    idle: Callable[..., Service], redis_client: redis.Redis
) -> None:
    svc = idle()
    settings = svc.settings
    doc = surrogate_document(cost_s=2.0)
    sid = svc.submit(doc, "carol")
    with session_scope(settings.database_url, readonly=True) as s:
        study = s.get(StudyRow, sid)
        assert study is not None
        nonce, document = study.task_nonce, study.document
        runs = s.execute(select(Run).where(Run.study_id == sid).order_by(Run.run_no)
                         ).scalars().all()
        rows = [(r.id, r.run_no, r.std_order, r.block, r.point_type, r.factors, r.coded,
                 r.state, r.attempts, r.discrepancy_id) for r in runs]
    # the rows: one per design point, as the design has it
    design = build_design(documents.parse(doc, settings))
    names = [f["name"] for f in doc["factors"]]
    points = sorted(
        (int(design.run_order[i]), int(design.std_order[i]), int(design.block[i]),
         str(design.point_type[i]),
         {n: float(design.actual[i, j]) for j, n in enumerate(names)},
         {n: float(design.coded[i, j]) for j, n in enumerate(names)})
        for i in range(design.n_runs))
    assert [row[1:7] for row in rows] == points and len(rows) == 17
    assert all(row[7:] == ("queued", 0, None) for row in rows)
    assert len({row[0] for row in rows}) == 17

    # the messages: exactly one per run, carrying its id under its task id
    sent = _messages(redis_client, settings.simulation_queue)
    _, soft, hard = time_limits(settings, document)
    ids = {run_task_id(settings.queue_prefix, sid, no, nonce): rid for rid, no, *_ in rows}
    assert sorted(m["headers"]["id"] for m in sent) == sorted(ids)
    for m in sent:
        tid = m["headers"]["id"]
        assert m["body"][:2] == [[ids[tid]], {}]
        assert m["headers"]["task"] == SIMULATE_TASK and m["headers"]["root_id"] == tid
        assert m["headers"]["timelimit"] == [hard, soft]
        assert m["properties"]["correlation_id"] == tid
        assert m["properties"]["delivery_info"] == {"exchange": "",
                                                    "routing_key": settings.simulation_queue}
    assert len({m["properties"]["delivery_tag"] for m in sent}) == 17
    assert len({m["properties"]["reply_to"] for m in sent}) == 1

    # each the message Celery's own send_task writes for the same run
    scratch = f"{settings.simulation_queue}-reference-{uuid.uuid4().hex[:6]}"
    app = svc.client.app.state.tasks
    try:
        for m in sent:
            _reference(app, scratch, m["headers"]["id"], m["body"][0][0], soft, hard)
        reference = _messages(redis_client, scratch)
    finally:
        redis_client.delete(*_queue_keys([scratch]))
    for mine, theirs in zip(sent, reference, strict=True):
        theirs["properties"]["delivery_info"]["routing_key"] = settings.simulation_queue
        assert _comparable(mine) == _comparable(theirs)


@contextlib.contextmanager
def _sender(kind: str, settings: Any) -> Iterator[Any]:
    """The app that sends: the API's and beat's client, a worker's (finalized: its tasks
    registered, its routes set), or a worker's inside one of its tasks (as an adaptive
    study's next batch is sent: Celery makes that task the messages' parent and root)."""
    if kind == "client":
        yield client(settings)
        return
    app = make_app(settings)
    app.finalize()
    if kind == "worker":
        yield app
        return
    parent = app.tasks[ANALYSE_TASK]
    parent.push_request(id="the-analysis", root_id="the-root", called_directly=False)
    _task_stack.push(parent)
    try:
        assert app.current_worker_task is parent
        yield app
    finally:
        _task_stack.pop()
        parent.pop_request()


@pytest.mark.parametrize("kind", ["client", "worker", "task"])
# each test's worker app registers the tasks again (another session's queues)
@pytest.mark.filterwarnings("ignore::celery.exceptions.DuplicateTaskNameWarning")
def test_runs_sent_again_are_the_messages_of_their_study(
    idle: Callable[..., Service], redis_client: redis.Redis, kind: str
) -> None:
    """The sweeper, a manual retry, adaptive designs and investigations send some runs of a
    study by the same function: their messages too are ``send_task``'s, one per run given,
    in the order given, from whichever app sends them."""
    svc = idle()
    settings = svc.settings
    sid = svc.submit(two_run_document(), "carol")
    redis_client.delete(*_queue_keys([settings.simulation_queue]))
    with session_scope(settings.database_url, readonly=True) as s:
        study = s.get(StudyRow, sid)
        assert study is not None
        runs = [(r.id, r.run_no) for r in s.scalars(
            select(Run).where(Run.study_id == sid).order_by(Run.run_no.desc()))]
        nonce, document = study.task_nonce, study.document
    _, soft, hard = time_limits(settings, document)
    scratch = f"{settings.simulation_queue}-reference-{uuid.uuid4().hex[:6]}"
    with _sender(kind, settings) as app:
        assert enqueue_runs(app, settings, sid, runs, document, nonce=nonce) == 2
        assert enqueue_runs(app, settings, sid, [], document, nonce=nonce) == 0
        try:
            for run_id, run_no in runs:
                _reference(app, scratch, run_task_id(settings.queue_prefix, sid, run_no,
                                                     nonce), run_id, soft, hard)
            reference = _messages(redis_client, scratch)
        finally:
            redis_client.delete(*_queue_keys([scratch]))
    sent = _messages(redis_client, settings.simulation_queue)
    assert [m["body"][0] for m in sent] == [[rid] for rid, _ in runs]
    parents = {(m["headers"]["root_id"], m["headers"]["parent_id"]) for m in sent}
    assert (parents == {("the-root", "the-analysis")}) is (kind == "task")
    for mine, theirs in zip(sent, reference, strict=True):
        theirs["properties"]["delivery_info"]["routing_key"] = settings.simulation_queue
        assert _comparable(mine) == _comparable(theirs)
