"""Discrepancy investigations: stored request, conditional state changes, the task name.

Like a run (store/runs.py) an investigation is claimed by a conditional UPDATE
(``queued -> running``), so a re-delivered message does not investigate twice, and only the
delivery that holds it (``running``) stores the result. The API sends the task by name
(:data:`DISCREPANCY_TASK`), never importing the worker.

Its simulations are runs of the study (``runs.discrepancy_id``): the task replays the
workflow on the runs stored so far and, when it needs more, adds them here
(:func:`add_runs`: ``running -> waiting``) and ends. The last of them to settle moves the
investigation back to ``queued`` (store/runs.py, in the transaction that settles the run)
and its sender sends the task again.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from celery import Celery
from sqlalchemy import func, select, update
from sqlalchemy.engine import CursorResult
from sqlalchemy.orm import Session

from store import events
from store.quotas import queued_runs
from store.runs import close_investigation_runs, open_investigation_runs
from store.settings import Settings
from store.states import TERMINAL, DiscrepancyState, RunState
from store.tables import Discrepancy, Run, Study, utcnow

DISCREPANCY_POINT = "discrepancy"  # the point_type of an investigation's runs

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


def of_study(session: Session, study_id: int, limit: int, offset: int
             ) -> tuple[list[Discrepancy], int]:
    """A page of the study's investigations, newest first, and how many it has."""
    where = Discrepancy.study_id == study_id
    total = session.scalar(select(func.count()).select_from(Discrepancy).where(where)) or 0
    rows = session.scalars(select(Discrepancy).where(where).order_by(Discrepancy.id.desc())
                           .limit(limit).offset(offset)).all()
    return list(rows), int(total)


def one(session: Session, study_id: int, discrepancy_id: int) -> Discrepancy | None:
    """The study's investigation of that id (None for another study's)."""
    row = session.get(Discrepancy, discrepancy_id)
    return row if row is not None and row.study_id == study_id else None


def run_counts(session: Session, ids: Sequence[int]) -> dict[int, dict[str, int]]:
    """Each investigation's runs by state, in one query."""
    out: dict[int, dict[str, int]] = {i: {} for i in ids}
    if not ids:
        return out
    for did, state, n in session.execute(
            select(Run.discrepancy_id, Run.state, func.count())
            .where(Run.discrepancy_id.in_(list(ids))).group_by(Run.discrepancy_id, Run.state)):
        if did is not None:
            out[int(did)][str(state)] = int(n)
    return out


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
    """``running -> done | failed`` with the document or the error; runs of the
    investigation still open (a failed one's, or a replay that took another path) are
    cancelled, queued ones at once and running ones through their holders."""
    res = session.execute(update(Discrepancy).where(
        Discrepancy.id == discrepancy_id, Discrepancy.state == "running").values(
        state="done" if error is None else "failed", result=result, error=error,
        finished_at=utcnow(), wait_reason=None))
    if not (isinstance(res, CursorResult) and res.rowcount == 1):
        return False
    close_investigation_runs(session, discrepancy_id, "the investigation has finished")
    return True


@dataclass(frozen=True)
class StoredRun:
    factors: dict[str, float]
    variant: dict[str, Any]
    state: str
    result: dict[str, float] | None
    reason: str | None


def stored_runs(session: Session, discrepancy_id: int) -> list[StoredRun]:
    """The investigation's runs so far, in run order."""
    rows = session.scalars(select(Run).where(Run.discrepancy_id == discrepancy_id)
                           .order_by(Run.run_no))
    return [StoredRun(dict(r.factors), dict(r.variant or {}), r.state,
                      dict(r.result) if r.result is not None else None, r.reason)
            for r in rows]


@dataclass(frozen=True)
class Added:
    runs: list[tuple[int, int]]  # (run id, run no) to send
    resend: bool  # no run of it is open (all settled meanwhile): send the task again
    study_id: int
    document: dict[str, Any]
    nonce: str | None


Point = tuple[dict[str, float], dict[str, float], dict[str, Any]]
"""A run to add: actual factors, coded factors, variant."""


def add_runs(session: Session, discrepancy_id: int, points: Sequence[Point], *,
             max_queued: int | None = None) -> Added | None:
    """Queue the points the replay lacks as the investigation's next batch of runs and
    move it ``running -> waiting``; ``None`` when this delivery no longer holds it.

    The study row is locked first, as every settling run does, so the count of open runs
    made here sees each of them: if none is open (the replay only found points already
    queued, and they finished meanwhile), the investigation goes straight back to
    ``queued`` and ``resend`` says so.

    A batch that would take the owner's queued runs past ``max_queued`` (the queue quota
    the API checks) is not queued: the investigation waits with ``wait_reason`` saying
    why and nothing open, and beat's sweeper wakes it (:func:`wake_settled`) to replay and
    try again, so it goes on once the owner's other runs have started. Why wait and not
    fail: its runs so far are kept for the next try, and the API let it in only when its
    largest batch fitted the quota (api/routes/discrepancy.py)."""
    row = session.get(Discrepancy, discrepancy_id)
    if row is None:
        return None
    study = session.scalar(select(Study).where(Study.id == row.study_id).with_for_update()
                           .execution_options(populate_existing=True))
    if study is None or study.cancel_requested:
        return None
    res = session.execute(update(Discrepancy).where(
        Discrepancy.id == discrepancy_id,
        Discrepancy.state == DiscrepancyState.running.value).values(
        state=DiscrepancyState.waiting.value))
    if not (isinstance(res, CursorResult) and res.rowcount == 1):
        return None
    if max_queued is not None and points:
        queued = queued_runs(session, study.owner)
        if queued + len(points) > max_queued:
            row.wait_reason = (
                f"its next batch of {len(points)} runs waits for the owner's queue quota: "
                f"{queued} runs of theirs are queued and {max_queued} are allowed at once "
                "(DEMDOE_MAX_QUEUED_RUNS); it is tried again as runs start")
            return Added([], False, study.id, study.document, study.task_nonce)
    row.wait_reason = None
    last_no = session.scalar(select(func.max(Run.run_no)).where(Run.study_id == study.id))
    last_block = session.scalar(select(func.max(Run.block)).where(
        Run.discrepancy_id == discrepancy_id))
    first, block = int(last_no or 0) + 1, int(last_block or 0) + 1
    runs = [Run(study_id=study.id, run_no=first + i, std_order=first + i, block=block,
                point_type=DISCREPANCY_POINT, factors=dict(actual), coded=dict(coded),
                state=RunState.queued.value, discrepancy_id=discrepancy_id,
                variant=dict(variant))
            for i, (actual, coded, variant) in enumerate(points)]
    session.add_all(runs)
    session.flush()
    for run in runs:
        events.record(session, study.id, "run", RunState.queued.value, run.run_no)
    resend = open_investigation_runs(session, discrepancy_id) == 0
    if resend:
        session.execute(update(Discrepancy).where(Discrepancy.id == discrepancy_id).values(
            state=DiscrepancyState.queued.value, started_at=None))
    return Added([(r.id, r.run_no) for r in runs], resend, study.id, study.document,
                 study.task_nonce)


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


def wake_settled(session: Session) -> int:
    """Waiting investigations none of whose runs is open any more go to ``queued``; how
    many. Two kinds: one whose next batch waits for the owner's queue quota (nothing was
    queued: woken at every sweep, its replay tries again), and, as a guard, one whose
    runs were closed by some path that forgot to queue it (the run that settles the last
    one does that in its own transaction)."""
    open_runs = (select(Run.id).where(Run.discrepancy_id == Discrepancy.id,
                                      Run.state.not_in([s.value for s in TERMINAL]))
                 .exists())
    res = session.execute(update(Discrepancy).where(
        Discrepancy.state == DiscrepancyState.waiting.value, ~open_runs).values(
        state=DiscrepancyState.queued.value, started_at=None)
        .execution_options(synchronize_session=False))
    return int(res.rowcount) if isinstance(res, CursorResult) else 0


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
    """On the analysis queue: the task only replays the workflow on stored runs (its
    simulations are runs on the simulation queue)."""
    app.send_task(DISCREPANCY_TASK, args=[discrepancy_id],
                  task_id=task_id(settings.queue_prefix, discrepancy_id),
                  queue=settings.analysis_queue)
