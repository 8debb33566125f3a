"""What a schedule's cron expression must be beyond parsing: it fires, and not too often.

croniter accepts expressions that are wrong for a schedule: ``0 0 30 2 *`` parses and never
fires (beat would fail computing its next time), ``1-0 * * * *`` parses as a wrap-around
range nobody means. Both are refused here with the field named, and so is an expression
that fires more often than ``DEMDOE_MIN_SCHEDULE_INTERVAL_S`` allows.
"""

from __future__ import annotations

import itertools
import re
from datetime import datetime, timedelta
from zoneinfo import ZoneInfo

from croniter import CroniterBadDateError, croniter

from solver.errors import InputError
from store import schedules
from store.tables import utcnow

_RANGE = re.compile(r"^(\d+)-(\d+)(?:/\d+)?$")
_SAMPLE_FIRES = 50
"""Fire times looked at for the shortest gap (covers an hour of minutes or a day of hours)."""


def check_schedule_cron(cron: str, timezone: str, min_interval_s: float) -> None:
    """Raise :class:`InputError` (field ``cron`` or ``timezone``) unless the schedule can
    run as written."""
    schedules.check_cron(cron, timezone)
    for part in cron.split():
        for item in part.split(","):
            m = _RANGE.match(item)
            if m and int(m.group(1)) > int(m.group(2)):
                raise InputError(
                    f"the range {item!r} runs backwards",
                    field="cron",
                    hint="write the smaller value first, or two ranges (e.g. 50-59,0-5)",
                )
    tz = ZoneInfo(timezone)
    it = croniter(cron, utcnow().astimezone(tz))
    fires: list[datetime] = []
    try:
        for _ in range(_SAMPLE_FIRES):
            fires.append(it.get_next(datetime))
    except CroniterBadDateError:
        if not fires:
            raise InputError(
                f"{cron!r} never fires (no such date)",
                field="cron",
                hint="check the day of month against the month, e.g. there is no 30 February",
            ) from None
    gaps = [b - a for a, b in itertools.pairwise(fires)]
    if gaps and min(gaps) < timedelta(seconds=min_interval_s):
        raise InputError(
            f"{cron!r} fires every {min(gaps).total_seconds():g} s; a schedule may fire at "
            f"most once every {min_interval_s:g} s",
            field="cron",
            hint="DEMDOE_MIN_SCHEDULE_INTERVAL_S sets the limit",
        )
