"""Every state change of a run, each one conditional UPDATE, so duplicates cannot corrupt.

The broker delivers a task at least once; these functions make the *effects* happen once:

- :func:`claim` moves a run to ``running`` and hands out a fresh claim token, only if the
  run can still be worked on (not completed, abandoned or cancelled, study still running).
- :func:`complete` writes the result only while the caller still holds the claim: a worker
  that was presumed dead and whose run was claimed again cannot write over the new holder,
  and a completed run is never claimed again.
- Each terminal change locks the study row first and then counts the runs that are still
  open, so the last run to finish sees every other run's commit and exactly one caller learns
  that the study is ready for analysis (no Celery chord: the count lives in the database).
- A run of a discrepancy investigation (``discrepancy_id`` set) is the same run with its
  own settlement: it may run while its investigation is live, whatever the study's state
  (investigations are usually of finished studies), it counts neither towards closing the
  study nor towards its failure-rate limit, and the last of an investigation's open runs
  to settle queues the investigation again (``Settled.investigate``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from datetime import datetime
from enum import StrEnum
from typing import Any

from sqlalchemy import Connection, Row, and_, bindparam, func, or_, select, update
from sqlalchemy.engine import CursorResult
from sqlalchemy.orm import Session

from store import events
from store.analyses import FRESH
from store.leases import Poll, lease_end
from store.states import (
    CLAIMABLE,
    LIVE_DISCREPANCY,
    TERMINAL,
    DiscrepancyState,
    RunState,
    StudyState,
    shown_state,
)
from store.tables import Discrepancy, Run, Study, utcnow

LOG_TAIL_CHARS = 4000


@dataclass(frozen=True)
class Claim:
    run_id: int
    study_id: int
    run_no: int
    token: str
    attempt: int
    factors: dict[str, float]
    document: dict[str, Any]
    tries: int = 0  # every claim of the run so far, this one included: its attempt directory
    discrepancy_id: int | None = None  # the investigation the run belongs to
    variant: dict[str, Any] | None = None  # its effects and seed

    # What worker.holder.Holder asks of a claim (an analysis claim answers the same).
    @property
    def label(self) -> str:
        return f"run {self.run_no} of study {self.study_id}"

    def renew(self, session: Session, lease_s: float) -> bool:
        return heartbeat(session, self, lease_s)

    def check(self, session: Session) -> Poll:
        return poll(session, self)


class Settled(StrEnum):
    """What a terminal change did to the study."""

    open = "open"  # runs remain
    analyse = "analyse"  # this call closed the study: enqueue the analysis
    stopped = "stopped"  # the failure-rate limit stopped the study, or a lost run its
    # investigation
    ignored = "ignored"  # the change did not apply (claim lost, already final)
    investigate = "investigate"  # this call settled an investigation's last run: send it


def _rowcount(result: Any) -> int:
    return int(result.rowcount) if isinstance(result, CursorResult) else 0


def claim(
    session: Session, run_id: int, *, token: str, worker: str, lease_s: float | None = None
) -> Claim | None:
    """Take the run for this delivery, or ``None`` when it must not run (again).

    The study row is locked (FOR KEY SHARE) before the run's row is touched. Why: every
    other writer takes the study first and then its runs (``cancel_study`` holds the study
    and closes its open runs), while the claim's event row references the study and so
    waits for its lock; taking the run first made a claim and a cancel deadlock on
    PostgreSQL (seen in CI). Key share does not hold back other claims of the study.

    ``lease_s`` starts the claim's lease (see :func:`heartbeat`); without it the run has
    none and only the broker's redelivery can take it from a dead holder.

    A run that is ``running`` under a live lease is not taken: its holder is alive (it
    renewed within the lease), so this delivery is a duplicate (the sweeper's race, a
    manual retry beside Celery's retry, a stale copy) and taking over would throw the
    running attempt's work away. A holder that died is noticed without waiting for the
    lease when its pool process died (the worker's main process frees the claim,
    :func:`release_lost`), else when the lease runs out (the sweeper)."""
    now = utcnow()
    owner = select(Run.study_id).where(Run.id == run_id).scalar_subquery()
    locked = select(Study.id).where(Study.id == owner).with_for_update(read=True, key_share=True)
    if session.scalar(locked) is None:
        return None
    live_study = select(Study.id).where(
        Study.state == StudyState.running.value, Study.cancel_requested.is_(False)
    )
    kept_study = select(Study.id).where(Study.cancel_requested.is_(False))
    res = session.execute(
        update(Run)
        .where(
            Run.id == run_id,
            Run.state.in_([s.value for s in CLAIMABLE]),
            Run.cancel_requested.is_(False),
            or_(Run.state != RunState.running.value, Run.lease_expires_at.is_(None),
                Run.lease_expires_at < now),
            or_(
                and_(Run.discrepancy_id.is_(None), Run.study_id.in_(live_study)),
                and_(Run.discrepancy_id.in_(_live_investigations()),
                     Run.study_id.in_(kept_study)),
            ),
        )
        .values(
            state=RunState.running.value,
            claim_token=token,
            attempts=Run.attempts + 1,
            tries=Run.tries + 1,
            worker=worker[:200],
            started_at=now,
            reason=None,
            lease_expires_at=lease_end(lease_s, now),
            scheduler_state=None,
            scheduler_reason=None,
        )
        .execution_options(synchronize_session=False)
    )
    if _rowcount(res) != 1:
        return None
    run = session.get(Run, run_id, populate_existing=True)
    assert run is not None
    study = session.get(Study, run.study_id)
    assert study is not None
    events.record(session, run.study_id, "run", RunState.running.value, run.run_no)
    return Claim(
        run_id=run.id,
        study_id=run.study_id,
        run_no=run.run_no,
        token=token,
        attempt=run.attempts,
        factors={k: float(v) for k, v in run.factors.items()},
        document=study.document,
        tries=run.tries,
        discrepancy_id=run.discrepancy_id,
        variant=dict(run.variant) if run.variant is not None else None,
    )


def _live_investigations() -> Any:
    return select(Discrepancy.id).where(
        Discrepancy.state.in_([s.value for s in LIVE_DISCREPANCY]))


def _investigation_live(session: Session, discrepancy_id: int) -> bool:
    state = session.scalar(select(Discrepancy.state).where(Discrepancy.id == discrepancy_id))
    return state in [s.value for s in LIVE_DISCREPANCY]


def heartbeat(session: Session, claim: Claim, lease_s: float) -> bool:
    """Renew the claim's lease; ``False`` when the claim is no longer held (the run was
    claimed again, or it is no longer running): the holder must stop, writing nothing."""
    res = session.execute(
        update(Run)
        .where(
            Run.id == claim.run_id,
            Run.state == RunState.running.value,
            Run.claim_token == claim.token,
        )
        .values(lease_expires_at=lease_end(lease_s))
        .execution_options(synchronize_session=False)
    )
    return _rowcount(res) == 1


def scheduler_update(
    session: Session, claim: Claim, state: str, reason: str | None = None
) -> bool:
    """Record the cluster scheduler's state of the claim's job (and why it waits).

    Conditional on the claim, like :func:`heartbeat`: a superseded holder writes nothing
    (``False``). When the change moves the run between waiting in the cluster's queue and
    computing (:func:`store.states.shown_state`), an event says so, so the live stream and
    the dashboard show the run ``queued`` until the scheduler starts it.
    """
    row = session.execute(
        select(Run.state, Run.scheduler_state, Run.run_no, Run.study_id)
        .where(Run.id == claim.run_id, Run.claim_token == claim.token)
    ).one_or_none()
    if row is None or row.state != RunState.running.value:
        return False
    res = session.execute(
        update(Run)
        .where(
            Run.id == claim.run_id,
            Run.state == RunState.running.value,
            Run.claim_token == claim.token,
        )
        .values(scheduler_state=state[:32], scheduler_reason=(reason or None) and reason[:200])
        .execution_options(synchronize_session=False)
    )
    if _rowcount(res) != 1:
        return False
    before = shown_state(row.state, row.scheduler_state)
    after = shown_state(row.state, state)
    if after != before:
        events.record(session, row.study_id, "run", after, row.run_no)
    return True


def poll(session: Session, claim: Claim) -> Poll:
    """The holder's check, every poll: still ours, and still wanted?"""
    row = session.execute(
        select(Run.state, Run.claim_token, Run.cancel_requested, Study.cancel_requested,
               Study.state, Run.discrepancy_id)
        .join(Study, Study.id == Run.study_id)
        .where(Run.id == claim.run_id)
    ).one_or_none()
    if row is None:
        return Poll.lost
    state, token, run_flag, study_flag, study_state, discrepancy_id = row
    if state != RunState.running.value or token != claim.token:
        return Poll.lost
    if run_flag or study_flag:
        return Poll.cancel
    if discrepancy_id is not None:
        return Poll.go if _investigation_live(session, discrepancy_id) else Poll.cancel
    return Poll.go if study_state == StudyState.running.value else Poll.cancel


def expire_lease(
    session: Session,
    run_id: int,
    token: str,
    *,
    final: bool,
    reason: str,
    max_failure_rate: float,
    min_failures_to_stop: int,
    now: datetime | None = None,
) -> Settled:
    """Take a run whose lease expired from its silent holder: back to ``queued`` (the
    caller sends its task) or, with its attempts spent, ``abandoned``.

    Conditional on the claim seen and on the lease still being expired, so a heartbeat
    that came in meanwhile keeps the run, and two sweepers expire it once. The old holder,
    should it return, finds its claim gone and writes nothing."""
    now = now or utcnow()
    held = and_(Run.claim_token == token, Run.lease_expires_at < now)
    return _take_back(session, run_id, held, final=final, reason=reason, now=now,
                      rate=max_failure_rate, min_failures=min_failures_to_stop)


def release_lost(
    session: Session,
    run_id: int,
    prefix: str,
    *,
    max_retries: int,
    reason: str,
    max_failure_rate: float,
    min_failures_to_stop: int,
) -> Settled:
    """The worker's main process, when the pool process holding the run died (its claim
    token starts with ``prefix``, ``store/leases.py``): the run goes back to ``queued`` now
    (Celery's redelivery, sent right after, claims it) instead of when its lease runs out,
    or is abandoned when that attempt was its last (``attempts > max_retries``)."""
    held = Run.claim_token.startswith(prefix, autoescape=True)
    attempts = session.scalar(select(Run.attempts).where(
        Run.id == run_id, Run.state == RunState.running.value, held))
    if attempts is None:
        return Settled.ignored
    return _take_back(session, run_id, held, final=int(attempts) > max_retries,
                      reason=reason, now=utcnow(), rate=max_failure_rate,
                      min_failures=min_failures_to_stop)


def _take_back(session: Session, run_id: int, held: Any, *, final: bool, reason: str,
               now: datetime, rate: float, min_failures: int) -> Settled:
    """A running run whose claim matches ``held`` leaves its holder: ``queued`` again or
    ``abandoned``; ``ignored`` when the claim no longer matches."""
    owner = select(Run.study_id).where(Run.id == run_id).scalar_subquery()
    study = session.scalar(
        select(Study).where(Study.id == owner).with_for_update()
        .execution_options(populate_existing=True)
    )
    if study is None:
        return Settled.ignored
    discrepancy_id = session.scalar(select(Run.discrepancy_id).where(Run.id == run_id))
    final = final or not _can_run(session, study, discrepancy_id)
    values: dict[str, Any] = {"reason": reason[:2000], "lease_expires_at": None}
    if final:
        values.update(state=RunState.abandoned.value, finished_at=now)
    else:
        values.update(state=RunState.queued.value, claim_token=None, queued_at=now)
    res = session.execute(
        update(Run)
        .where(Run.id == run_id, Run.state == RunState.running.value, held)
        .values(**values)
        .execution_options(synchronize_session=False)
    )
    if _rowcount(res) != 1:
        return Settled.ignored
    run_no = session.scalar(select(Run.run_no).where(Run.id == run_id))
    state = RunState.abandoned if final else RunState.queued
    events.record(session, study.id, "run", state.value, run_no)
    if not final:
        return Settled.open
    return _after_abandoned(session, study, discrepancy_id, rate, min_failures)


def _can_run(session: Session, study: Study, discrepancy_id: int | None) -> bool:
    """Whether a run may be tried again: its study still running, or, for an
    investigation's run, its investigation still live."""
    if discrepancy_id is not None:
        return not study.cancel_requested and _investigation_live(session, discrepancy_id)
    return study.state == StudyState.running.value


def _after_abandoned(session: Session, study: Study, discrepancy_id: int | None,
                     rate: float, min_failures: int) -> Settled:
    if discrepancy_id is None and _hopeless(session, study, rate, min_failures):
        stop_study(session, study, "failure-rate limit: too many runs failed")
        return Settled.stopped
    return _settle(session, study, discrepancy_id)


def abandon_running(
    session: Session,
    run_id: int,
    *,
    worker: str,
    reason: str,
    max_failure_rate: float,
    min_failures_to_stop: int,
) -> Settled:
    """Abandon a run whose holder was killed from outside (Celery's hard time limit).

    The worker's main process knows the run and its own node name, not the claim token:
    the run is ended only while a process of that node holds it, so a run the sweeper took
    back (its lease ran out first) and another worker claimed is left alone."""
    owner = select(Run.study_id).where(Run.id == run_id).scalar_subquery()
    study = session.scalar(
        select(Study).where(Study.id == owner).with_for_update()
        .execution_options(populate_existing=True)
    )
    if study is None:
        return Settled.ignored
    res = session.execute(
        update(Run)
        .where(Run.id == run_id, Run.state == RunState.running.value, Run.worker == worker[:200])
        .values(
            state=RunState.abandoned.value,
            finished_at=utcnow(),
            reason=reason[:2000],
            lease_expires_at=None,
        )
        .execution_options(synchronize_session=False)
    )
    if _rowcount(res) != 1:
        return Settled.ignored
    run_no, discrepancy_id = session.execute(
        select(Run.run_no, Run.discrepancy_id).where(Run.id == run_id)).one()
    events.record(session, study.id, "run", RunState.abandoned.value, run_no)
    return _after_abandoned(session, study, discrepancy_id, max_failure_rate,
                            min_failures_to_stop)


def _lock_study(session: Session, study_id: int) -> Study | None:
    return session.scalar(
        select(Study).where(Study.id == study_id).with_for_update().execution_options(
            populate_existing=True
        )
    )


def _finish(
    session: Session, claim: Claim, state: RunState, **values: Any
) -> bool:
    now = utcnow()
    res = session.execute(
        update(Run)
        .where(
            Run.id == claim.run_id,
            Run.state == RunState.running.value,
            Run.claim_token == claim.token,
        )
        .values(state=state.value, finished_at=now, lease_expires_at=None, **values)
        .execution_options(synchronize_session=False)
    )
    if _rowcount(res) != 1:
        return False
    events.record(session, claim.study_id, "run", state.value, claim.run_no)
    return True


def complete(
    session: Session, claim: Claim, result: dict[str, float], duration_s: float
) -> Settled:
    """Record the run's result, once; then see whether the study is finished."""
    study = _lock_study(session, claim.study_id)
    if study is None:
        return Settled.ignored
    clean = {k: float(v) for k, v in result.items()}
    if not _finish(
        session, claim, RunState.completed, result=clean, duration_s=duration_s, log_tail=None
    ):
        return Settled.ignored
    return _settle(session, study, claim.discrepancy_id)


def fail(
    session: Session,
    claim: Claim,
    *,
    reason: str,
    log_tail: str,
    final: bool,
    duration_s: float,
    max_failure_rate: float,
    min_failures_to_stop: int,
) -> Settled:
    """Mark the run failed (will be retried) or abandoned (never again)."""
    study = _lock_study(session, claim.study_id)
    if study is None:
        return Settled.ignored
    # A retry of a study that is no longer running would be refused: the run is final now.
    final = final or not _can_run(session, study, claim.discrepancy_id)
    state = RunState.abandoned if final else RunState.failed
    if not _finish(
        session,
        claim,
        state,
        reason=reason[:2000],
        log_tail=log_tail[-LOG_TAIL_CHARS:],
        duration_s=duration_s,
    ):
        return Settled.ignored
    if claim.discrepancy_id is None and _hopeless(session, study, max_failure_rate,
                                                  min_failures_to_stop):
        stop_study(session, study, "failure-rate limit: too many runs failed")
        return Settled.stopped
    return _settle(session, study, claim.discrepancy_id) if final else Settled.open


def cancelled(session: Session, claim: Claim, duration_s: float) -> Settled:
    """The worker stopped the run on request."""
    study = _lock_study(session, claim.study_id)
    if study is None:
        return Settled.ignored
    if not _finish(session, claim, RunState.cancelled, duration_s=duration_s, reason="cancelled"):
        return Settled.ignored
    return _settle(session, study, claim.discrepancy_id)


def _hopeless(session: Session, study: Study, rate: float, min_failures: int) -> bool:
    """Too many runs lost for good. A failure that will be retried is not counted yet: it
    is no evidence that the study cannot succeed."""
    failed = session.scalar(
        select(func.count())
        .select_from(Run)
        .where(Run.study_id == study.id, Run.state == RunState.abandoned.value,
               Run.discrepancy_id.is_(None))
    )
    limit = max(min_failures, math.ceil(rate * study.n_runs))
    return int(failed or 0) >= limit


def _settle(session: Session, study: Study, discrepancy_id: int | None = None) -> Settled:
    """Close the study when no run of its design can change any more; exactly one caller
    gets ``analyse``. For an investigation's run: queue the investigation again when none
    of its runs can, exactly one caller getting ``investigate`` (the callers hold the
    study's row lock, so each count sees every other settled run)."""
    if discrepancy_id is not None:
        return _settle_investigation(session, discrepancy_id)
    open_runs = session.scalar(
        select(func.count())
        .select_from(Run)
        .where(Run.study_id == study.id, Run.state.not_in([s.value for s in TERMINAL]),
               Run.discrepancy_id.is_(None))
    )
    if open_runs:
        return Settled.open
    res = session.execute(
        update(Study)
        .where(Study.id == study.id, Study.state == StudyState.running.value)
        .values(state=StudyState.analysing.value, **FRESH)
        .execution_options(synchronize_session=False)
    )
    if _rowcount(res) != 1:
        return Settled.ignored
    events.record(session, study.id, "study", StudyState.analysing.value)
    return Settled.analyse


def open_investigation_runs(session: Session, discrepancy_id: int) -> int:
    return int(session.scalar(
        select(func.count()).select_from(Run).where(
            Run.discrepancy_id == discrepancy_id,
            Run.state.not_in([s.value for s in TERMINAL]))) or 0)


def _settle_investigation(session: Session, discrepancy_id: int) -> Settled:
    if _fail_on_lost_run(session, discrepancy_id):
        return Settled.stopped
    if open_investigation_runs(session, discrepancy_id):
        return Settled.open
    res = session.execute(
        update(Discrepancy)
        .where(Discrepancy.id == discrepancy_id,
               Discrepancy.state == DiscrepancyState.waiting.value)
        .values(state=DiscrepancyState.queued.value, started_at=None)
        .execution_options(synchronize_session=False)
    )
    return Settled.investigate if _rowcount(res) == 1 else Settled.ignored


LOST = (RunState.abandoned, RunState.cancelled)
"""Run states that end a run without a result, for good."""


def _fail_on_lost_run(session: Session, discrepancy_id: int) -> bool:
    """A live investigation one of whose runs ended without a result for good (attempts
    spent, or cancelled) fails at once, with that run's number and reason; its other open
    runs are closed. Why at once and not when the batch has settled: the workflow cannot
    go on without the lost simulation, so the rest of the batch (minutes each on DEM) would
    be computed for nothing. True when this call failed it."""
    lost = session.execute(
        select(Run.run_no, Run.state, Run.reason)
        .where(Run.discrepancy_id == discrepancy_id, Run.state.in_([s.value for s in LOST]))
        .order_by(Run.finished_at, Run.run_no).limit(1)
    ).first()
    if lost is None:
        return False
    run_no, state, reason = lost
    error = {"type": "RunFailed", "field": "runs", "run_no": int(run_no),
             "message": f"run {run_no} of the investigation was {state}: "
                        f"{reason or 'no reason given'}",
             "hint": f"GET /studies/{{id}}/runs/{run_no} has its log tail; fix the cause "
                     "and post the investigation again"}
    res = session.execute(
        update(Discrepancy)
        .where(Discrepancy.id == discrepancy_id,
               Discrepancy.state.in_([s.value for s in LIVE_DISCREPANCY]))
        .values(state=DiscrepancyState.failed.value, finished_at=utcnow(), error=error)
        .execution_options(synchronize_session=False)
    )
    if _rowcount(res) != 1:
        return False
    close_investigation_runs(session, discrepancy_id,
                             f"the investigation failed: run {run_no} was {state}")
    return True


def close_investigation_runs(session: Session, discrepancy_id: int, reason: str) -> None:
    """An investigation that finished (done or failed) needs none of its open runs: queued
    ones are cancelled at once, failed ones (waiting for their retry) abandoned, running
    ones told to stop (their holders end them cancelled)."""
    open_runs = list(session.scalars(select(Run).where(
        Run.discrepancy_id == discrepancy_id,
        Run.state.not_in([s.value for s in TERMINAL]))))
    for run in open_runs:
        if run.state == RunState.running.value:
            run.cancel_requested = True
            continue
        run.state = (RunState.cancelled if run.state == RunState.queued.value
                     else RunState.abandoned).value
        run.reason, run.finished_at = reason, utcnow()
        events.record(session, run.study_id, "run", run.state, run.run_no)
    session.flush()


def fail_investigations(session: Session, study_id: int, message: str) -> None:
    """The study's live investigations fail with ``message`` (their runs were closed)."""
    session.execute(
        update(Discrepancy)
        .where(Discrepancy.study_id == study_id,
               Discrepancy.state.in_([s.value for s in LIVE_DISCREPANCY]))
        .values(state=DiscrepancyState.failed.value, finished_at=utcnow(),
                error={"type": "Cancelled", "field": None, "message": message, "hint": None})
        .execution_options(synchronize_session=False)
    )


def _close_open_runs(session: Session, study_id: int, reason: str) -> None:
    """Queued runs become cancelled, failed ones abandoned (their retry will find them so
    and not run); running ones are told to stop and end cancelled through their worker."""
    for old, new in ((RunState.queued, RunState.cancelled), (RunState.failed, RunState.abandoned)):
        run_nos = session.scalars(
            select(Run.run_no).where(Run.study_id == study_id, Run.state == old.value)
        ).all()
        values: dict[str, Any] = {"state": new.value, "finished_at": utcnow()}
        if new is RunState.cancelled:
            values["reason"] = reason
        session.execute(
            update(Run)
            .where(Run.study_id == study_id, Run.state == old.value)
            .values(**values)
            .execution_options(synchronize_session=False)
        )
        for no in run_nos:
            events.record(session, study_id, "run", new.value, no)
    session.execute(
        update(Run)
        .where(Run.study_id == study_id, Run.state == RunState.running.value)
        .values(cancel_requested=True)
        .execution_options(synchronize_session=False)
    )


def stop_study(session: Session, study: Study, reason: str) -> None:
    res = session.execute(
        update(Study)
        .where(Study.id == study.id, Study.state == StudyState.running.value)
        .values(state=StudyState.stopped.value, stop_reason=reason, finished_at=utcnow())
        .execution_options(synchronize_session=False)
    )
    if _rowcount(res) == 1:
        _close_open_runs(session, study.id, f"study stopped: {reason}")
        fail_investigations(session, study.id, f"the study was stopped: {reason}")
        events.record(session, study.id, "study", StudyState.stopped.value)


def cancel_study(session: Session, study_id: int) -> bool:
    """Cancel a study that is still running; ``False`` when it had already finished."""
    study = _lock_study(session, study_id)
    if study is None:
        return False
    res = session.execute(
        update(Study)
        .where(
            Study.id == study_id,
            Study.state.in_([StudyState.running.value, StudyState.analysing.value]),
        )
        .values(
            state=StudyState.cancelled.value,
            cancel_requested=True,
            stop_reason="cancelled on request",
            finished_at=utcnow(),
        )
        .execution_options(synchronize_session=False)
    )
    if _rowcount(res) != 1:
        return False
    _close_open_runs(session, study_id, "cancelled")
    fail_investigations(session, study_id, "the study was cancelled")
    events.record(session, study_id, "study", StudyState.cancelled.value)
    return True


def cancel_run(session: Session, study_id: int, run_no: int) -> Settled | None:
    """Cancel one run: a queued or failed run at once, a running one through its worker.

    ``None`` when there was nothing to cancel; ``Settled.analyse`` when this was the last open
    run, and the caller enqueues the analysis as a worker would.
    """
    study = _lock_study(session, study_id)
    if study is None:
        return None
    run = session.scalar(
        select(Run).where(Run.study_id == study_id, Run.run_no == run_no).with_for_update()
    )
    if run is None or run.state in [s.value for s in TERMINAL]:
        return None
    if run.state == RunState.running.value:
        run.cancel_requested = True
        return Settled.open
    run.state = RunState.cancelled.value
    run.reason = "cancelled"
    run.finished_at = utcnow()
    events.record(session, study_id, "run", RunState.cancelled.value, run_no)
    session.flush()
    return _settle(session, study, run.discrepancy_id)


def reopen_analysis(session: Session, study_id: int) -> bool:
    """A finished study goes back to ``analysing`` for a new analysis; ``False`` otherwise."""
    res = session.execute(
        update(Study)
        .where(
            Study.id == study_id,
            Study.state.in_([StudyState.done.value, StudyState.stopped.value]),
        )
        .values(state=StudyState.analysing.value, **FRESH)
        .execution_options(synchronize_session=False)
    )
    if _rowcount(res) != 1:
        return False
    events.record(session, study_id, "study", StudyState.analysing.value)
    return True


# Run states an engineer may send back to the queue by hand; a cancelled run was stopped on
# purpose and a completed one has its result.
RETRYABLE_BY_HAND = (RunState.failed, RunState.abandoned)
# Study states a manual retry can reopen; a cancelled study stays cancelled, and an
# ``analysing`` one would have its new result overwritten by the analysis in flight.
REOPENABLE = (StudyState.running, StudyState.done, StudyState.stopped)


class RetryRefused(Exception):
    """Why a run cannot be retried by hand (the API answers 409 with it)."""


@dataclass(frozen=True)
class Requeued:
    run_id: int
    run_no: int
    document: dict[str, Any]
    nonce: str | None


def retry_run(session: Session, study_id: int, run_no: int) -> Requeued | None:
    """Send a failed or abandoned run back to ``queued`` (the cause was fixed by hand).

    The study goes back to ``running`` if it had finished, so the run can be claimed and
    the study settles, and is analysed, again when it ends. Attempts start from zero: the
    run gets the whole automatic retry budget again. ``queued_at`` is now, so the sweeper's
    grace period counts from the retry. ``None`` when there is no such run. The caller sends
    the run's task after the commit; if it crashes in between, the sweeper sends it.
    """
    study = _lock_study(session, study_id)
    if study is None:
        return None
    run = session.scalar(
        select(Run)
        .where(Run.study_id == study_id, Run.run_no == run_no)
        .with_for_update()
        .execution_options(populate_existing=True)
    )
    if run is None:
        return None
    if run.state not in [s.value for s in RETRYABLE_BY_HAND]:
        raise RetryRefused(f"the run is {run.state}; only a failed or abandoned run is retried")
    if run.discrepancy_id is not None:
        # an investigation's run: its investigation must still wait for it; the study's
        # own state is not the run's business
        if study.cancel_requested or session.scalar(
                select(Discrepancy.state).where(Discrepancy.id == run.discrepancy_id)
        ) != DiscrepancyState.waiting.value:
            raise RetryRefused("the run's discrepancy investigation no longer waits for it; "
                               "post a new investigation")
    elif study.state not in [s.value for s in REOPENABLE] or study.cancel_requested:
        raise RetryRefused(f"the study is {study.state}; its runs cannot be retried now")
    elif study.state != StudyState.running.value:
        study.state = StudyState.running.value
        study.stop_reason = None
        study.finished_at = None
        events.record(session, study_id, "study", StudyState.running.value)
    run.state = RunState.queued.value
    run.attempts = 0
    run.claim_token = None
    run.lease_expires_at = None
    run.cancel_requested = False
    run.queued_at = utcnow()
    run.started_at = run.finished_at = None
    run.duration_s = None
    run.result = None
    run.reason = None
    events.record(session, study_id, "run", RunState.queued.value, run_no)
    session.flush()
    return Requeued(
        run_id=run.id, run_no=run.run_no, document=study.document, nonce=study.task_nonce
    )


_RUNS = Run.__table__.c
SHOWN_RUN = (_RUNS.run_no, _RUNS.std_order, _RUNS.block, _RUNS.point_type, _RUNS.factors,
             _RUNS.coded, _RUNS.state, _RUNS.attempts, _RUNS.worker, _RUNS.queued_at,
             _RUNS.started_at, _RUNS.finished_at, _RUNS.duration_s, _RUNS.result, _RUNS.reason,
             _RUNS.log_tail, _RUNS.scheduler_state, _RUNS.scheduler_reason,
             _RUNS.discrepancy_id, _RUNS.variant)
"""The columns a run's read model shows, read by Core selects on the API's hot GETs."""


def shown_runs(
    conn: Connection, study_id: int, owner: str | None
) -> list[Row[*tuple[Any, ...]]] | None:
    """A study's runs in run order (:data:`SHOWN_RUN`), in one query joined to the study
    for its owner; None when the study is missing or (``owner`` given) another owner's."""
    params: dict[str, Any] = {"study_id": study_id}
    if owner is not None:
        params["owner"] = owner
    rows = list(conn.execute(_shown_runs(owner is not None), params))
    if rows:
        return rows
    return [] if conn.scalar(_study_seen(owner is not None), params) is not None else None


@functools.cache
def _shown_runs(by_owner: bool) -> Any:
    """Built once (constructing a select per request cost more CPU than running it)."""
    studies = Study.__table__.c
    stmt = (
        select(*SHOWN_RUN)
        .join_from(Run.__table__, Study.__table__, studies.id == _RUNS.study_id)
        .where(_RUNS.study_id == bindparam("study_id"))
        .order_by(_RUNS.run_no)
    )
    return stmt.where(studies.owner == bindparam("owner")) if by_owner else stmt


@functools.cache
def _study_seen(by_owner: bool) -> Any:
    studies = Study.__table__.c
    stmt = select(studies.id).where(studies.id == bindparam("study_id"))
    return stmt.where(studies.owner == bindparam("owner")) if by_owner else stmt
