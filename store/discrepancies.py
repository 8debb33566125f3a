"""Discrepancy investigations: stored request, conditional state changes, the task name.

Like a run (store/runs.py) an investigation is claimed by a conditional UPDATE
(``queued -> running``), so a re-delivered message does not investigate twice, and only the
delivery that holds it (``running``) stores the result. The API sends the task by name
(:data:`DISCREPANCY_TASK`), never importing the worker.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from celery import Celery
from sqlalchemy import select, update
from sqlalchemy.engine import CursorResult
from sqlalchemy.orm import Session

from store.settings import Settings
from store.tables import Discrepancy, utcnow

DISCREPANCY_TASK = "demdoe.investigate_discrepancy"


def task_id(prefix: str, discrepancy_id: int) -> str:
    return f"{prefix}-discrepancy-{discrepancy_id}"


def create(session: Session, study_id: int, request: dict[str, Any]) -> Discrepancy:
    row = Discrepancy(study_id=study_id, state="queued", request=request)
    session.add(row)
    session.flush()
    return row


def latest(session: Session, study_id: int) -> Discrepancy | None:
    return session.scalar(select(Discrepancy).where(Discrepancy.study_id == study_id)
                          .order_by(Discrepancy.id.desc()).limit(1))


def claim(session: Session, discrepancy_id: int) -> Discrepancy | None:
    """``queued -> running``; None when another delivery has it or it is finished."""
    res = session.execute(update(Discrepancy).where(
        Discrepancy.id == discrepancy_id, Discrepancy.state == "queued").values(
        state="running", started_at=utcnow()))
    if not (isinstance(res, CursorResult) and res.rowcount == 1):
        return None
    return session.get(Discrepancy, discrepancy_id)


def finish(session: Session, discrepancy_id: int, *, result: dict[str, Any] | None,
           error: dict[str, Any] | None) -> bool:
    """``running -> done | failed`` with the document or the error."""
    res = session.execute(update(Discrepancy).where(
        Discrepancy.id == discrepancy_id, Discrepancy.state == "running").values(
        state="done" if error is None else "failed", result=result, error=error,
        finished_at=utcnow()))
    return isinstance(res, CursorResult) and res.rowcount == 1


def waiting_before(session: Session, queued_before: datetime, running_before: datetime
                   ) -> list[tuple[int, datetime | None]]:
    """(id, started_at) of investigations the sweeper must look at: queued since before
    ``queued_before``, or running since before ``running_before`` (a task holds its message
    unacknowledged while it runs, so a running one with no live message lost its holder)."""
    rows = session.execute(select(Discrepancy.id, Discrepancy.started_at).where(
        ((Discrepancy.state == "queued") & (Discrepancy.created_at < queued_before))
        | ((Discrepancy.state == "running") & (Discrepancy.started_at < running_before)))
        .order_by(Discrepancy.id)).all()
    return [(int(i), t) for i, t in rows]


def requeue(session: Session, discrepancy_id: int, started_at: datetime | None) -> bool:
    """``running -> queued`` when it is still the start the sweeper saw (no other delivery
    took it since), so the message sent next can claim it; True for a queued one too."""
    if started_at is None:
        return session.scalar(select(Discrepancy.state).where(
            Discrepancy.id == discrepancy_id)) == "queued"
    res = session.execute(update(Discrepancy).where(
        Discrepancy.id == discrepancy_id, Discrepancy.state == "running",
        Discrepancy.started_at == started_at).values(state="queued", started_at=None))
    return isinstance(res, CursorResult) and res.rowcount == 1


def enqueue(app: Celery, settings: Settings, discrepancy_id: int) -> None:
    """On the analysis queue: the investigation's simulations run inside the task (the
    synthetic backend's take milliseconds)."""
    app.send_task(DISCREPANCY_TASK, args=[discrepancy_id],
                  task_id=task_id(settings.queue_prefix, discrepancy_id),
                  queue=settings.analysis_queue)
