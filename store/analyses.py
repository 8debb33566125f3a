"""The analysis's claim on a study: taken, renewed, finished or taken back, like a run's.

An analysis message is delivered at least once and its worker may die mid-way (``kill -9``,
OOM, its machine gone). Without a claim a killed analysis left its study ``analysing``
until Redis handed the message out again (the visibility timeout, 7.5 h by default), and
two live deliveries both computed. So the delivery that analyses a study first claims it
(:func:`claim`, a conditional UPDATE writing its token and a lease, ``store/leases.py``);
its holder renews the lease while it computes (``worker/holder.py``); only the token's
holder stores the result (:func:`finish`). A second delivery while the lease is live does
nothing (the holder is alive: it will finish); beat's sweeper takes back an analysis whose
lease expired and sends it again, or, once ``max_retries`` claims went silent, ends the
study ``done`` with an analysis error saying why (:func:`expire`). The worker's main
process gives up a dead pool process's claim at once (:func:`release_lost`), so Celery's
immediate redelivery finds the analysis free. Every entry into ``analysing`` starts with
no claim and no attempts (:data:`FRESH`).
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import ColumnElement, func, or_, select, update
from sqlalchemy.engine import CursorResult
from sqlalchemy.orm import Session

from store import events
from store.leases import Poll, lease_end
from store.states import RunState, StudyState
from store.tables import Analysis, Run, Study, utcnow

# The claim columns of a study entering ``analysing`` (store/runs.py writes them there).
FRESH: dict[str, Any] = {
    "analysis_token": None, "analysis_lease_expires_at": None, "analysis_attempts": 0,
}
LOST_TYPE = "AnalysisLost"


@dataclass(frozen=True)
class AnalysisClaim:
    """A delivery's hold on a study's analysis (what :class:`worker.holder.Holder` renews)."""

    study_id: int
    token: str
    attempt: int

    @property
    def label(self) -> str:
        return f"the analysis of study {self.study_id}"

    def renew(self, session: Session, lease_s: float) -> bool:
        return heartbeat(session, self, lease_s)

    def check(self, session: Session) -> Poll:
        return poll(session, self)


def _rowcount(result: Any) -> int:
    return int(result.rowcount) if isinstance(result, CursorResult) else 0


def _analysing(study_id: int) -> ColumnElement[bool]:
    return (Study.id == study_id) & (Study.state == StudyState.analysing.value)


def claim(session: Session, study_id: int, *, token: str,
          lease_s: float | None) -> AnalysisClaim | None:
    """Take the study's analysis for this delivery; ``None`` when the study is not
    ``analysing`` (a duplicate of a finished analysis) or another delivery holds it under
    a live lease (that holder is alive and will finish)."""
    now = utcnow()
    res = session.execute(
        update(Study)
        .where(
            _analysing(study_id),
            Study.cancel_requested.is_(False),
            or_(Study.analysis_token.is_(None), Study.analysis_lease_expires_at.is_(None),
                Study.analysis_lease_expires_at < now),
        )
        .values(analysis_token=token, analysis_lease_expires_at=lease_end(lease_s, now),
                analysis_attempts=Study.analysis_attempts + 1)
        .execution_options(synchronize_session=False)
    )
    if _rowcount(res) != 1:
        return None
    attempt = session.scalar(select(Study.analysis_attempts).where(Study.id == study_id))
    return AnalysisClaim(study_id, token, int(attempt or 1))


def heartbeat(session: Session, claim: AnalysisClaim, lease_s: float) -> bool:
    """Renew the lease; ``False`` when the claim is no longer held (taken back, finished)."""
    res = session.execute(
        update(Study)
        .where(_analysing(claim.study_id), Study.analysis_token == claim.token)
        .values(analysis_lease_expires_at=lease_end(lease_s))
        .execution_options(synchronize_session=False)
    )
    return _rowcount(res) == 1


def poll(session: Session, claim: AnalysisClaim) -> Poll:
    row = session.execute(
        select(Study.state, Study.analysis_token, Study.cancel_requested)
        .where(Study.id == claim.study_id)
    ).one_or_none()
    if row is None or row.analysis_token != claim.token:
        return Poll.lost
    if row.cancel_requested or row.state != StudyState.analysing.value:
        return Poll.cancel
    return Poll.go


def finish(session: Session, study_id: int, *, ok: bool, token: str | None = None) -> bool:
    """The analysis is done: the study is ``done`` (a failed analysis is kept too).

    ``False`` when the study was no longer ``analysing`` or, with ``token``, when this
    delivery no longer holds the claim (the sweeper took it back and another delivery
    analyses): the caller then stores nothing, so one analysis result and one event."""
    held = Study.analysis_token == token if token is not None else Study.id == study_id
    res = session.execute(
        update(Study)
        .where(_analysing(study_id), held)
        .values(state=StudyState.done.value, finished_at=utcnow(), **FRESH)
        .execution_options(synchronize_session=False)
    )
    if _rowcount(res) != 1:
        return False
    events.record(session, study_id, "study", StudyState.done.value)
    events.record(session, study_id, "analysis", "ok" if ok else "error")
    return True


def _take_back(session: Session, study_id: int, held: ColumnElement[bool], *,
               max_retries: int, why: str) -> str | None:
    """Free the analysis claim matched by ``held``: ``"requeued"`` (the caller sends the
    analysis again), ``"failed"`` (attempts spent: the study is ``done`` with an analysis
    error naming ``why``), or ``None`` (not held so any more: a heartbeat came in, another
    sweeper or the holder finished first)."""
    study = session.scalar(
        select(Study).where(_analysing(study_id), held).with_for_update()
        .execution_options(populate_existing=True)
    )
    if study is None:
        return None
    attempts = int(study.analysis_attempts or 0)
    if attempts <= max_retries:
        session.execute(
            update(Study).where(Study.id == study_id)
            .values(analysis_token=None, analysis_lease_expires_at=None)
            .execution_options(synchronize_session=False)
        )
        return "requeued"
    message = f"{why}; the analysis was tried {attempts} times and is not tried again"
    token = study.analysis_token
    if not finish(session, study_id, ok=False, token=token):
        return None
    used = session.scalar(select(func.count()).select_from(Run).where(
        Run.study_id == study_id, Run.discrepancy_id.is_(None),
        Run.state == RunState.completed.value))
    session.add(Analysis(
        study_id=study_id, status="error", runs_used=int(used or 0), result=None,
        error={"type": LOST_TYPE, "field": None, "message": message[:2000],
               "hint": f"POST /studies/{study_id}/analysis analyses the study again"},
    ))
    session.flush()
    return "failed"


def expire(session: Session, study_id: int, token: str, *, max_retries: int,
           now: datetime | None = None) -> str | None:
    """The sweeper's part: an analysis whose lease ran out before ``now`` (its holder died
    or went silent), conditional on the claim seen and on the lease still being expired."""
    now = now or utcnow()
    held = (Study.analysis_token == token) & (Study.analysis_lease_expires_at < now)
    return _take_back(session, study_id, held, max_retries=max_retries,
                      why="the analysis worker stopped renewing its lease")


def release_lost(session: Session, study_id: int, prefix: str, *,
                 max_retries: int) -> str | None:
    """The worker's main process, when the pool process (``prefix``, store/leases.py)
    analysing the study died: free the claim now, not when its lease runs out."""
    held = Study.analysis_token.startswith(prefix, autoescape=True)
    return _take_back(session, study_id, held, max_retries=max_retries,
                      why="the analysis worker's process died")


def expired(session: Session, now: datetime) -> list[tuple[int, str]]:
    """(study id, token) of analyses whose lease ran out before ``now``."""
    rows = session.execute(
        select(Study.id, Study.analysis_token).where(
            Study.state == StudyState.analysing.value,
            Study.analysis_token.is_not(None),
            Study.analysis_lease_expires_at < now,
        ).order_by(Study.id)
    ).all()
    return [(int(i), str(t)) for i, t in rows]
