"""Re-sending work that lost its message: the beat process's second periodic job.

First, runs and analyses whose lease expired (their holder died or went silent, see
``store/runs.py`` and ``store/analyses.py``) are taken back: sent again, or, when that
was their last attempt, a run is abandoned and a study's analysis ends with the reason.

With the Slurm backend (``DEMDOE_SLURM_ENABLED``, the setting that makes the workers submit
runs as jobs; without it there are no jobs of ours, so nothing is looked for), each sweep then
cancels the jobs whose run is no longer held by the claim that submitted them
(``worker/slurm.py``): a job outlives its dead watcher, and a run never claimed again would
leave it computing. A beat that cannot ask Slurm (its commands missing from its PATH, the
controller down) says so once, again when the error changes or Slurm answers again, and
otherwise once every :data:`SLURM_WARNING_REPEAT`: the cause lasts, and a line every round
(``beat_interval_s``) would bury the log.

``store/sweep.py`` finds runs queued, and studies analysing, for longer than
``sweep_grace_s``. Such work is normal while its message waits in a long queue, so before
re-sending, the sweeper looks for a live message with the task's (deterministic) id: in the
queue's Redis lists (every priority) or among the messages a worker holds unacknowledged
(reserved, running, or waiting for redelivery after its worker died). Only work with no live
message is sent again.

For a run or an unclaimed analysis, a message a worker has held for longer than the grace
does not count: a live worker claims its work the moment it takes its message (prefetch
1, ``acks_late``), so a run still ``queued`` (or ``failed`` past its retry's countdown), or
an analysis nobody claimed, whose message was handed out that long ago was taken by a
worker that died before its claim. Redis would hand that
message out again only after the visibility timeout (7.5 h by default), so the run would
wait that long; the sweeper sends it again and drops the dead holder's entry (as it does
for a run whose lease it took back), so Redis does not hand out a stale copy later. A
holder that was only slow finds its entry gone when it acknowledges (a no-op) and its
delivery is one more duplicate, which the claim makes harmless.

The check and the send are not atomic: a message a worker is taking off the list at that
instant is in neither place, and a second sweeper would race the first. A duplicate is
harmless: the run's claim (a conditional UPDATE) lets one delivery write the result, a
delivery of a finished run does nothing, and the analysis stores a result only when it moves
the study from ``analysing`` to ``done``. The tests send such duplicates on purpose.
"""

from __future__ import annotations

import json
import logging
import math
import subprocess
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import redis
from celery import Celery

from solver.errors import DemdoeError
from store import analyses as analysis_claims
from store import discrepancies as investigations
from store import idempotency
from store import runs as run_store
from store import sweep as waiting
from store.db import session_scope
from store.dispatch import analysis_task_id, enqueue_analysis, enqueue_runs, run_task_id
from store.settings import Settings
from store.tables import utcnow
from worker import slurm

log = logging.getLogger("demdoe.sweeper")

# kombu's Redis transport: priority 0 lives in the queue's own key, the others in
# ``<queue>\x06\x16<priority>``; unacknowledged messages in one hash for the whole broker.
_PRIORITY_SEP = "\x06\x16"
_PRIORITY_STEPS = (0, 3, 6, 9)
_UNACKED_KEY = "unacked"
_UNACKED_INDEX_KEY = "unacked_index"  # delivery tag -> when it was handed out (unix s)


@dataclass
class Swept:
    """What one sweep sent again: (study id, run no) pairs and study ids."""

    runs: list[tuple[int, int]] = field(default_factory=list)
    analyses: list[int] = field(default_factory=list)
    requeued: list[tuple[int, int]] = field(default_factory=list)  # lease expired, sent again
    abandoned: list[tuple[int, int]] = field(default_factory=list)  # lease expired, attempts spent
    discrepancies: list[int] = field(default_factory=list)  # investigations sent again
    analyses_requeued: list[int] = field(default_factory=list)  # analysis lease expired
    jobs_cancelled: list[str] = field(default_factory=list)  # Slurm jobs whose claim is gone
    analyses_failed: list[int] = field(default_factory=list)  # ... with its attempts spent


def expire_leases(app: Celery, settings: Settings, now: datetime) -> Swept:
    """Runs whose lease expired: re-queued and sent at once, or abandoned when the attempt
    that went silent was their last (``attempts > max_retries``); each in its own
    transaction, so one that fails does not hold back the others.

    Before a run is sent again, the silent holder's unacknowledged message is dropped from
    Redis: handed out again after the visibility timeout it would take the claim from the
    attempt then running (see :func:`drop_held`)."""
    swept = Swept()
    with session_scope(settings.database_url, readonly=True) as session:
        expired = waiting.expired_leases(session, now)
    for run in expired:
        final = run.attempts > settings.max_retries
        reason = (
            f"lease expired: the worker holding attempt {run.attempts} stopped renewing it"
            + ("; no attempts left" if final else "; queued again")
        )
        with session_scope(settings.database_url) as session:
            settled = run_store.expire_lease(
                session,
                run.run_id,
                run.token,
                final=final,
                reason=reason,
                max_failure_rate=settings.max_failure_rate,
                min_failures_to_stop=settings.min_failures_to_stop,
                now=now,
            )
        if settled is run_store.Settled.ignored:  # a heartbeat came in, or another sweeper
            continue
        key = (run.study_id, run.run_no)
        if final:
            swept.abandoned.append(key)
            log.warning("study %s run %s: %s", run.study_id, run.run_no, reason)
            if settled is run_store.Settled.analyse:
                enqueue_analysis(app, settings, run.study_id)
            if settled is run_store.Settled.investigate and run.discrepancy_id is not None:
                investigations.enqueue(app, settings, run.discrepancy_id)
            continue
        task_id = run_task_id(settings.queue_prefix, run.study_id, run.run_no, run.nonce)
        _drop_held_of(settings, {task_id})
        enqueue_runs(app, settings, run.study_id, [(run.run_id, run.run_no)], run.document,
                     nonce=run.nonce)
        swept.requeued.append(key)
        log.warning("study %s run %s: %s", run.study_id, run.run_no, reason)
    expire_analyses(app, settings, now, swept)
    return swept


def expire_analyses(app: Celery, settings: Settings, now: datetime, swept: Swept) -> None:
    """Analyses whose lease expired: sent again (the silent holder's held message dropped
    first, as for runs), or, past ``max_retries`` claims, the study ends ``done`` with an
    analysis error saying why; each in its own transaction."""
    with session_scope(settings.database_url, readonly=True) as session:
        expired = analysis_claims.expired(session, now)
    for study_id, token in expired:
        with session_scope(settings.database_url) as session:
            outcome = analysis_claims.expire(session, study_id, token,
                                             max_retries=settings.max_retries, now=now)
        if outcome is None:  # a heartbeat came in, or another sweeper took it
            continue
        if outcome == "failed":
            swept.analyses_failed.append(study_id)
            log.error("study %s: its analysis's lease expired on the last attempt; the "
                      "study ends with the analysis failed", study_id)
            continue
        _drop_held_of(settings, {analysis_task_id(settings.queue_prefix, study_id)})
        enqueue_analysis(app, settings, study_id)
        swept.analyses_requeued.append(study_id)
        log.warning("study %s: its analysis's lease expired; sent again", study_id)


def _task_id(raw: bytes | str) -> str | None:
    try:
        payload: Any = json.loads(raw)
    except (ValueError, TypeError):
        return None
    if isinstance(payload, list) and payload:  # unacked entries: [message, exchange, key]
        payload = payload[0]
    headers = payload.get("headers") if isinstance(payload, dict) else None
    task_id = headers.get("id") if isinstance(headers, dict) else None
    return task_id if isinstance(task_id, str) else None


def _queue_keys(queues: Iterable[str]) -> Iterator[str]:
    for q in queues:
        for pri in _PRIORITY_STEPS:
            yield q if pri == 0 else f"{q}{_PRIORITY_SEP}{pri}"


@dataclass
class Messages:
    """This deployment's messages on the broker, by task id: waiting in a queue, or held
    unacknowledged by a worker (each delivery tag with the time it was handed out)."""

    waiting: set[str] = field(default_factory=set)
    held: dict[str, list[tuple[bytes, float]]] = field(default_factory=dict)

    def all_ids(self) -> set[str]:
        return self.waiting | set(self.held)

    def live(self, task_id: str, held_since: float | None = None) -> bool:
        """Whether a message may still start the task: one waits in a queue, or a worker
        took one (with ``held_since``: at or after that time)."""
        if task_id in self.waiting:
            return True
        return any(held_since is None or at >= held_since for _, at in self.held.get(task_id, ()))

    def stale_tags(self, task_id: str, before: float) -> list[bytes]:
        return [tag for tag, at in self.held.get(task_id, ()) if at < before]


def broker_messages(client: redis.Redis, queues: Iterable[str], prefix: str) -> Messages:
    """This deployment's messages on the broker (only task ids starting with ``prefix``:
    the unacked hash is shared by every deployment on the Redis). A held message whose
    delivery time is missing from the index counts as handed out now (never stale)."""
    wanted = f"{prefix}-"
    found = Messages()
    for key in _queue_keys(queues):
        for raw in client.lrange(key, 0, -1):
            tid = _task_id(raw)
            if tid and tid.startswith(wanted):
                found.waiting.add(tid)
    scored: Any = client.zrange(_UNACKED_INDEX_KEY, 0, -1, withscores=True)
    since = {_tag(tag): float(at) for tag, at in scored}
    for tag, raw in client.hscan_iter(_UNACKED_KEY):
        tid = _task_id(raw)
        if tid and tid.startswith(wanted):
            found.held.setdefault(tid, []).append((_tag(tag), since.get(_tag(tag), math.inf)))
    return found


def _tag(tag: bytes | str) -> bytes:
    return tag.encode() if isinstance(tag, str) else bytes(tag)


def live_task_ids(client: redis.Redis, queues: Iterable[str], prefix: str) -> set[str]:
    """Task ids of this deployment that a message on the broker still carries."""
    return broker_messages(client, queues, prefix).all_ids()


def drop_held(client: redis.Redis, tags: Iterable[bytes]) -> None:
    """Remove unacknowledged messages whose holder is presumed dead, as kombu's ack would.

    Left in place, Redis hands each out again after the visibility timeout, and a copy of
    a run delivered then takes the claim from the attempt running at that time. A holder
    that was alive after all acknowledges a missing entry: nothing happens."""
    pipe = client.pipeline()
    for tag in tags:
        pipe.zrem(_UNACKED_INDEX_KEY, tag)
        pipe.hdel(_UNACKED_KEY, tag)
    pipe.execute()


def _drop_held_of(settings: Settings, task_ids: set[str]) -> None:
    client = redis.Redis.from_url(settings.redis_url)
    try:
        held = broker_messages(client, (), settings.queue_prefix).held
        drop_held(client, [tag for tid in task_ids for tag, _ in held.get(tid, ())])
    except redis.RedisError:  # the copy stays; the claim still makes it harmless
        log.warning("could not drop the unacknowledged messages of %s", sorted(task_ids))
    finally:
        client.close()


# How often an unchanged "could not look for orphaned Slurm jobs" is logged again.
SLURM_WARNING_REPEAT = timedelta(hours=1)


@dataclass
class _Unanswered:
    """Why the last look for orphaned jobs failed, and when that was last logged."""

    error: str
    logged_at: datetime


# By runs root (a deployment's jobs are under its own; one process may sweep several, as
# the tests do). Only beat's sweeps reach this, from one thread.
_unanswered: dict[Path, _Unanswered] = {}


def _slurm_unanswered(root: Path, error: str, now: datetime) -> None:
    """Log that Slurm could not be asked, unless this same error was logged less than
    :data:`SLURM_WARNING_REPEAT` ago (sweep time ``now``)."""
    last = _unanswered.get(root)
    if last is not None and last.error == error and now - last.logged_at < SLURM_WARNING_REPEAT:
        return
    _unanswered[root] = _Unanswered(error, now)
    log.warning("could not look for orphaned Slurm jobs: %s (logged again when this changes, "
                "or in %d min)", error, SLURM_WARNING_REPEAT.total_seconds() // 60)


def cancel_orphan_jobs(settings: Settings, now: datetime) -> list[str]:
    """Cancel the Slurm jobs whose run is no longer held by the claim that submitted them
    (after :func:`expire_leases`, so a lease that ran out this round counts as gone).

    A Slurm command that fails is logged (rate-limited, see the module's docstring): the
    next round tries again, and the job's ``--time`` still bounds it."""

    def held(keys: set[tuple[int, int, int]]) -> set[tuple[int, int, int]]:
        with session_scope(settings.database_url, readonly=True) as session:
            return waiting.held_attempts(session, keys, now)

    try:
        cancelled = slurm.cancel_orphans(settings.runs_root, held)
    except (slurm.SlurmError, OSError, subprocess.SubprocessError) as err:
        _slurm_unanswered(settings.runs_root, str(err), now)
        return []
    if _unanswered.pop(settings.runs_root, None) is not None:
        log.info("Slurm answers again: orphaned Slurm jobs are looked for")
    return cancelled


def sweep(app: Celery, settings: Settings, now: datetime | None = None) -> Swept:
    """Send again the runs and analyses that waited past the grace with no live message."""
    now = now or utcnow()
    swept = expire_leases(app, settings, now)
    # The workers' backend setting: without Slurm there are no jobs of ours to look for,
    # and a beat without Slurm's commands is then as it should be (nothing logged).
    if slurm.SlurmSettings().enabled:
        swept.jobs_cancelled = cancel_orphan_jobs(settings, now)
    cutoff = now - timedelta(seconds=settings.sweep_grace_s)
    with session_scope(settings.database_url) as session:
        investigations.wake_settled(session)
        idempotency.purge(session, now)  # expired Idempotency-Keys (one indexed DELETE)
    with session_scope(settings.database_url, readonly=True) as session:
        # A failed run's retry waits up to the longest backoff before its message is due.
        longest_retry = settings.retry_backoff_s * 2 ** settings.max_retries
        runs = waiting.queued_runs_before(
            session, cutoff, cutoff - timedelta(seconds=longest_retry)
        )
        analyses = waiting.analysing_before(session, cutoff)
        stuck = investigations.waiting_before(
            session, cutoff, now - timedelta(seconds=settings.lease_s))
    if not runs and not analyses and not stuck:
        return swept
    client = redis.Redis.from_url(settings.redis_url)
    try:
        found = broker_messages(
            client, (settings.simulation_queue, settings.analysis_queue), settings.queue_prefix
        )
        # A message held since before this was taken by a worker that never claimed its
        # work: that worker died (see the module's docstring).
        held_since = cutoff.replace(tzinfo=cutoff.tzinfo or UTC).timestamp()
        by_study: dict[int, list[waiting.WaitingRun]] = {}
        stale: list[bytes] = []
        for r in runs:
            tid = run_task_id(settings.queue_prefix, r.study_id, r.run_no, r.nonce)
            if not found.live(tid, held_since):
                by_study.setdefault(r.study_id, []).append(r)
                stale += found.stale_tags(tid, held_since)
        lost_analyses = []
        for study_id in analyses:  # unclaimed (a claimed one has a lease: see above)
            tid = analysis_task_id(settings.queue_prefix, study_id)
            if not found.live(tid, held_since):
                lost_analyses.append(study_id)
                stale += found.stale_tags(tid, held_since)
        if stale:
            try:
                drop_held(client, stale)
            except redis.RedisError:  # the copies stay; the claim makes them harmless
                log.warning("could not drop %d stale unacknowledged message(s)", len(stale))
            else:
                log.warning("dropped %d message(s) held by workers that never claimed them",
                            len(stale))
    finally:
        client.close()
    live = found.all_ids()
    for study_id, lost in by_study.items():
        try:
            enqueue_runs(
                app, settings, study_id, [(r.run_id, r.run_no) for r in lost], lost[0].document,
                nonce=lost[0].nonce,
            )
        except DemdoeError as err:  # the stored document no longer builds a backend
            log.error("study %s: cannot re-send its runs: %s", study_id, err.one_line())
            continue
        swept.runs += [(study_id, r.run_no) for r in lost]
        log.warning("study %s: re-sent %d run(s) that had no message", study_id, len(lost))
    for study_id in lost_analyses:
        enqueue_analysis(app, settings, study_id)
        swept.analyses.append(study_id)
        log.warning("study %s: re-sent its analysis, stuck in analysing", study_id)
    resend_investigations(app, settings, stuck, live, swept)
    return swept


def resend_investigations(app: Celery, settings: Settings,
                          stuck: list[tuple[int, datetime | None]], live: set[str],
                          swept: Swept) -> None:
    """Investigations with no live message: a running one (its worker died, and the
    redelivery found it taken) goes back to queued first, so the new message can claim it."""
    for did, started_at in stuck:
        if investigations.task_id(settings.queue_prefix, did) in live:
            continue
        with session_scope(settings.database_url) as session:
            if not investigations.requeue(session, did, started_at):
                continue  # finished or taken meanwhile
        investigations.enqueue(app, settings, did)
        swept.discrepancies.append(did)
        log.warning("discrepancy %s: re-sent, it had no message", did)
