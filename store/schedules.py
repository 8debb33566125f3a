"""Recurring studies: cron expressions in a named time zone, fired by one beat process.

Fire times are computed in the schedule's own zone (01:00 Europe/Berlin stays 01:00 across
daylight-saving changes) and stored in UTC. A schedule remembers only its *next* fire time;
when beat was down over several windows, the stored time is in the past and fires once, and
the next one is computed from now, so a missed week does not start seven studies at once.
Claiming a due schedule is a conditional UPDATE on that stored time, so two beats (a
mistake, but a possible one) still fire a window once.
"""

from __future__ import annotations

from collections.abc import Sequence
from datetime import datetime
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

from croniter import CroniterBadCronError, CroniterBadDateError, croniter
from sqlalchemy import select, update
from sqlalchemy.engine import CursorResult
from sqlalchemy.orm import Session

from solver.errors import InputError
from store.tables import Schedule, utcnow


def check_cron(cron: str, timezone: str) -> None:
    """Raise :class:`InputError` naming the field when either is invalid."""
    try:
        ZoneInfo(timezone)
    except (ZoneInfoNotFoundError, ValueError):
        raise InputError(
            f"unknown time zone {timezone!r}", field="timezone", hint="an IANA name, e.g. UTC"
        ) from None
    if len(cron.split()) != 5 or not croniter.is_valid(cron):
        raise InputError(
            f"not a cron expression: {cron!r}",
            field="cron",
            hint="five fields: minute hour day-of-month month day-of-week, e.g. '0 1 * * *'",
        )


def next_fire(cron: str, timezone: str, after: datetime) -> datetime:
    """The first fire time strictly after ``after`` (aware), in UTC."""
    tz = ZoneInfo(timezone)
    try:
        it = croniter(cron, after.astimezone(tz))
    except CroniterBadCronError as err:  # pragma: no cover - check_cron ran before
        raise InputError(str(err), field="cron") from None
    nxt: datetime = it.get_next(datetime)
    return nxt.astimezone(ZoneInfo("UTC"))


def fire_times(cron: str, timezone: str, after: datetime, count: int) -> list[datetime]:
    """The first ``count`` fire times strictly after ``after`` (aware), in UTC, computed as
    :func:`next_fire` computes one (in the schedule's zone), so what the dashboard lists is
    what beat will fire. Fewer when the expression stops firing (no such date)."""
    tz = ZoneInfo(timezone)
    try:
        it = croniter(cron, after.astimezone(tz))
    except CroniterBadCronError as err:  # pragma: no cover - check_cron ran before
        raise InputError(str(err), field="cron") from None
    utc = ZoneInfo("UTC")
    out: list[datetime] = []
    try:
        for _ in range(count):
            out.append(it.get_next(datetime).astimezone(utc))
    except CroniterBadDateError:
        pass
    return out


def due(session: Session, now: datetime | None = None) -> Sequence[Schedule]:
    now = now or utcnow()
    return session.scalars(
        select(Schedule)
        .where(Schedule.enabled.is_(True), Schedule.next_fire_at <= now)
        .order_by(Schedule.next_fire_at)
    ).all()


def claim_window(session: Session, schedule: Schedule, now: datetime | None = None) -> bool:
    """Move the schedule past ``now``; ``True`` for the one caller that should fire it."""
    now = now or utcnow()
    seen = schedule.next_fire_at
    res = session.execute(
        update(Schedule)
        .where(Schedule.id == schedule.id, Schedule.next_fire_at == seen)
        .values(
            next_fire_at=next_fire(schedule.cron, schedule.timezone, now), last_fired_at=now
        )
        .execution_options(synchronize_session=False)
    )
    return isinstance(res, CursorResult) and res.rowcount == 1
