"""What the sweeper must look at: work the database says is waiting, for longer than a grace.

Crashes leave work that no message will ever start: the API (or beat) dying between
committing a study and sending its runs' tasks, and a worker dying between the commit that
moves a study to ``analysing`` and sending the analysis task. Both leave the database
consistent but waiting; and a worker that dies with its run leaves it ``running`` under a
lease nobody renews. These queries find the candidates; whether a message is still
alive for them is the broker's business (``worker/sweeper.py``). The grace period keeps
the sweeper off studies whose messages are being sent right now.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import and_, func, or_, select
from sqlalchemy.orm import Session

from store.states import LIVE_DISCREPANCY, RunState, StudyState
from store.tables import Discrepancy, Event, Run, Study


@dataclass(frozen=True)
class WaitingRun:
    study_id: int
    run_id: int
    run_no: int
    document: dict[str, Any]
    nonce: str | None


def queued_runs_before(
    session: Session, cutoff: datetime, failed_cutoff: datetime | None = None
) -> list[WaitingRun]:
    """Runs queued since before ``cutoff`` in studies that can still run them; with
    ``failed_cutoff``, also runs that failed before it and wait for their automatic retry
    (whose message, a Celery retry, a restarted Redis may have lost too).

    A cancelled or finished study's queued runs are not work (the claim would refuse them);
    an investigation's are while the investigation is live, whatever the study's state.
    """
    live = select(Discrepancy.id).where(
        Discrepancy.state.in_([s.value for s in LIVE_DISCREPANCY]))
    waiting = and_(Run.state == RunState.queued.value, Run.queued_at < cutoff)
    if failed_cutoff is not None:
        waiting = or_(
            waiting, and_(Run.state == RunState.failed.value, Run.finished_at < failed_cutoff)
        )
    rows = session.execute(
        select(Run.study_id, Run.id, Run.run_no, Study.document, Study.task_nonce)
        .join(Study, Study.id == Run.study_id)
        .where(
            waiting,
            Run.cancel_requested.is_(False),
            or_(and_(Run.discrepancy_id.is_(None), Study.state == StudyState.running.value),
                Run.discrepancy_id.in_(live)),
            Study.cancel_requested.is_(False),
        )
        .order_by(Run.study_id, Run.run_no)
    ).all()
    return [WaitingRun(int(s), int(r), int(n), dict(d), c) for s, r, n, d, c in rows]


def analysing_before(session: Session, cutoff: datetime) -> list[int]:
    """Studies that entered ``analysing`` before ``cutoff`` and are still there, with no
    delivery holding their analysis (a claimed analysis has a lease: ``store/analyses.py``).

    The time comes from the event log (each entry into ``analysing`` is an event, written in
    the same transaction as the change), so no column is needed for it; a study re-analysed
    on request counts from its latest entry.
    """
    entered = (
        select(Event.study_id, func.max(Event.at).label("at"))
        .where(Event.kind == "study", Event.state == StudyState.analysing.value)
        .group_by(Event.study_id)
        .subquery()
    )
    ids = session.scalars(
        select(Study.id)
        .join(entered, entered.c.study_id == Study.id)
        .where(Study.state == StudyState.analysing.value, entered.c.at < cutoff,
               # a claimed one has a lease instead (unless claimed without one)
               or_(Study.analysis_token.is_(None), Study.analysis_lease_expires_at.is_(None)))
        .order_by(Study.id)
    ).all()
    return [int(i) for i in ids]


@dataclass(frozen=True)
class ExpiredRun:
    study_id: int
    run_id: int
    run_no: int
    token: str
    attempts: int
    document: dict[str, Any]
    nonce: str | None
    discrepancy_id: int | None = None


def expired_leases(session: Session, now: datetime) -> list[ExpiredRun]:
    """Running runs whose holder stopped renewing the lease before ``now``.

    A holder renews every ``heartbeat_s``; a lease left to run out means the process
    holding it is gone (killed with its worker, its machine down, its message lost with a
    restarted Redis while the worker was cancelled) or cut off from the database."""
    rows = session.execute(
        select(Run.study_id, Run.id, Run.run_no, Run.claim_token, Run.attempts,
               Study.document, Study.task_nonce, Run.discrepancy_id)
        .join(Study, Study.id == Run.study_id)
        .where(
            Run.state == RunState.running.value,
            Run.lease_expires_at.is_not(None),
            Run.lease_expires_at < now,
        )
        .order_by(Run.study_id, Run.run_no)
    ).all()
    return [
        ExpiredRun(int(s), int(r), int(n), str(t), int(a), dict(d), c, i)
        for s, r, n, t, a, d, c, i in rows
    ]


def held_attempts(session: Session, keys: set[tuple[int, int, int]],
                  now: datetime) -> set[tuple[int, int, int]]:
    """Which ``(study_id, run_no, attempt)`` are still held by that attempt's claim: the run
    is running, its ``tries`` is that attempt and its lease has not run out.

    Why: a Slurm job submitted by a claim that is gone (the run cancelled, abandoned,
    re-claimed, its study deleted) must be cancelled (``worker/slurm.py``)."""
    if not keys:
        return set()
    studies = {k[0] for k in keys}
    rows = session.execute(
        select(Run.study_id, Run.run_no, Run.tries)
        .where(
            Run.study_id.in_(studies),
            Run.state == RunState.running.value,
            Run.claim_token.is_not(None),
            Run.lease_expires_at.is_not(None),
            Run.lease_expires_at >= now,
        )
    ).all()
    return {(int(s), int(n), int(t)) for s, n, t in rows} & keys
