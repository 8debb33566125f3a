"""Discrepancy investigations: stored request, conditional state changes, the task name.

Like a run (store/runs.py) an investigation is claimed by a conditional UPDATE
(``queued -> running``), so a re-delivered message does not investigate twice, and only the
delivery that holds it (``running``) stores the result. The API sends the task by name
(:data:`DISCREPANCY_TASK`), never importing the worker.
"""

from __future__ import annotations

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


def enqueue(app: Celery, settings: Settings, discrepancy_id: int) -> None:
    """On the analysis queue: the investigation's simulations run inside the task (the
    synthetic backend's take milliseconds)."""
    app.send_task(DISCREPANCY_TASK, args=[discrepancy_id],
                  task_id=task_id(settings.queue_prefix, discrepancy_id),
                  queue=settings.analysis_queue)
