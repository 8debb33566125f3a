"""The beat process: fires due schedules from the database, and sweeps lost work.

One loop, no Celery beat: the schedules live in the database (created over REST), and each
window is claimed with a conditional UPDATE before its study is created, so a restart, a
slow tick or a second beat by mistake still starts one study per window.
"""

from __future__ import annotations

import logging
import threading
from datetime import datetime
from zoneinfo import ZoneInfo

from celery import Celery

from solver.errors import DemdoeError
from solver.study import study_from_mapping
from store import schedules
from store.db import session_scope
from store.dispatch import BrokerUnavailable, submit_study
from store.settings import Settings
from store.tables import Schedule, utcnow
from worker.sweeper import sweep

log = logging.getLogger("demdoe.beat")

NAME_CHARS = 200  # studies.name


def tick(app: Celery, settings: Settings, now: datetime | None = None) -> list[int]:
    """Fire every due schedule once; the ids of the studies started.

    Each schedule fires in a transaction of its own (claim its window, store its study),
    so one that fails rolls back alone, is marked with the reason (``last_error``, shown
    by the API) and has its window moved on, and every other schedule still fires.
    """
    now = now or utcnow()
    with session_scope(settings.database_url, readonly=True) as session:
        due = [(s.id, s.next_fire_at) for s in schedules.due(session, now)]
    started: list[int] = []
    for sched_id, seen in due:
        try:
            sid = _fire(app, settings, sched_id, now)
        except Exception as err:  # this schedule's fault (or the store's): mark it, go on
            if isinstance(err, DemdoeError):
                reason = err.one_line()
            else:
                reason = f"{type(err).__name__}: {(str(err).splitlines() or [''])[0]}"
            log.error("schedule %s: cannot start a study: %s", sched_id, reason)
            _mark_failed(settings, sched_id, seen, now, reason)
            continue
        if sid is not None:
            log.info("schedule %s fired: study %s", sched_id, sid)
            started.append(sid)
    return started


def _fire(app: Celery, settings: Settings, sched_id: int, now: datetime) -> int | None:
    """Claim the schedule's window and store its study in one transaction; ``None`` when
    another beat took the window (or the schedule went away)."""
    with session_scope(settings.database_url) as session:
        sched = session.get(Schedule, sched_id)
        if sched is None or not schedules.claim_window(session, sched, now):
            return None
        local = now.astimezone(ZoneInfo(sched.timezone)).strftime("%Y-%m-%d %H:%M")
        study = study_from_mapping(sched.template)
        sched.last_error = None
        # The study's name column is as long as the schedule's: keep the time, cut the name.
        name = f"{sched.name[: NAME_CHARS - len(local) - 1]} {local}"
        try:
            return submit_study(
                app, settings, sched.owner, study, schedule_id=sched_id, name=name,
                session=session,
            )
        except BrokerUnavailable as err:  # stored: the sweeper sends it when Redis is back
            log.warning("schedule %s: %s", sched_id, err)
            return err.study_id


def _mark_failed(
    settings: Settings, sched_id: int, seen: datetime | None, now: datetime, reason: str
) -> None:
    """Record why the window failed and move the window on (unless a beat already did), so
    a broken schedule neither fails every tick nor blocks the others."""
    try:
        with session_scope(settings.database_url) as session:
            sched = session.get(Schedule, sched_id)
            if sched is None:
                return
            if sched.next_fire_at == seen:
                schedules.claim_window(session, sched, now)
            sched.last_error = reason[:2000]
    except Exception:  # the database itself is failing: the next tick tries again
        log.exception("schedule %s: could not record its failure", sched_id)


def run_forever(app: Celery, settings: Settings, stop: threading.Event) -> None:
    """Tick at once (a window missed while down fires now, once), then every interval.

    Each round also sweeps (``worker/sweeper.py``): work that lost its message in a crash is
    sent again. The two jobs fail separately, so a broken schedule never stops the sweep.
    """
    while not stop.is_set():
        for job in (tick, sweep):
            try:
                job(app, settings)
            except Exception:  # a database or broker hiccup must not end the beat process
                log.exception("beat: %s failed", job.__name__)
        stop.wait(settings.beat_interval_s)
