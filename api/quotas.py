"""Per-owner quotas: running studies, queued runs, open event streams (429, Retry-After).

One owner's burst (a script creating studies in a loop, a dashboard opening a stream per
tab) must not take the workers' queues or the API's database connections from everyone
else. Counts of studies and runs come from the database, so they hold across API
processes; the check and the insert are not one transaction, so two requests at the very
same moment may pass one over the limit. Event streams are counted per API process.
"""

from __future__ import annotations

import functools
import weakref
from typing import Any

from fastapi import HTTPException, status
from sqlalchemy import BindParameter, Select, String, bindparam, func, select
from sqlalchemy.orm import Session

from api.estimates import ScheduleCost
from solver.discrepancy.budget import Batch
from solver.errors import InputError
from store.quotas import queued_runs_query
from store.settings import Settings
from store.states import StudyState
from store.tables import Study as StudyRow

RETRY_AFTER_S = 30
"""What a refused caller is told to wait: studies and runs free up at the pace runs end."""


def too_many(field: str, message: str, hint: str, retry_after_s: int = RETRY_AFTER_S) -> Any:
    return HTTPException(
        status.HTTP_429_TOO_MANY_REQUESTS,
        detail={"field": field, "message": message, "hint": hint},
        headers={"Retry-After": str(retry_after_s)},
    )


@functools.cache
def _counts() -> Select[int, int]:
    """The owner's running studies and queued runs in one statement, built once: building
    it on every creation (two subqueries, a join, and their cache key) was about half of
    the check's CPU time (cProfile; docs/service.md, "A creation's API CPU")."""
    owner: BindParameter[str] = bindparam("owner", type_=String)
    running_q = select(func.count()).select_from(StudyRow).where(
        StudyRow.owner == owner,
        StudyRow.state.in_([StudyState.running.value, StudyState.analysing.value]),
    )
    return select(running_q.scalar_subquery(), queued_runs_query(owner).scalar_subquery())


def check_new_runs(session: Session, settings: Settings, owner: str, new_runs: int,
                   *, new_study: bool) -> None:
    """Refuse a new study (or a run queued again) past the owner's quotas.

    Both counts come from one statement (one round trip on every creation)."""
    counts = session.execute(_counts(), {"owner": owner}).one()
    running, queued = int(counts[0] or 0), int(counts[1] or 0)
    if new_study and running >= settings.max_running_studies:
        raise too_many(
            "studies",
            f"{running} studies of yours are running, the most allowed at once",
            "wait for one to finish or cancel one (DEMDOE_MAX_RUNNING_STUDIES)",
        )
    if queued + new_runs > settings.max_queued_runs:
        raise too_many(
            "runs",
            f"{queued} runs of yours are queued; {new_runs} more would pass the "
            f"{settings.max_queued_runs} allowed",
            "wait for queued runs to start (DEMDOE_MAX_QUEUED_RUNS)",
        )


BATCH_FIELD = {"baseline": "seeds", "gap_after": "seeds", "calibration": "seeds",
               "signatures": "effects", "discriminating": "effects"}
"""The request field that makes each of an investigation's batches large."""


def check_investigation(session: Session, settings: Settings, owner: str,
                        batch: Batch) -> None:
    """Refuse an investigation whose largest batch of runs (``batch``, counted from the
    request by solver/discrepancy/budget.py) cannot be queued within the owner's quota.

    An investigation queues one batch at a time, so the batch is what must fit: larger
    than the quota itself it never fits (422 naming the field that makes it large); past
    what the owner's queued runs leave free it fits later (429, as for a new study)."""
    cap = settings.max_queued_runs
    if batch.runs > cap:
        field = BATCH_FIELD[batch.step]
        raise InputError(
            f"the investigation's {batch.step} step may queue {batch.runs} runs at once, "
            f"more than the {cap} an owner may have queued (DEMDOE_MAX_QUEUED_RUNS)",
            field=field,
            hint="fewer candidate effects or seeds (or fewer measured settings)",
        )
    check_new_runs(session, settings, owner, batch.runs, new_study=False)


def check_schedule_cost(settings: Settings, cost: ScheduleCost | None) -> None:
    """Refuse a schedule whose estimated core-hours per week pass the configured cap.

    Not a 429: waiting does not make it cheaper; the cron or the template must change."""
    cap = settings.max_schedule_core_hours_per_week
    if cap is None or cost is None or cost.core_hours_per_week <= cap:
        return
    raise InputError(
        f"the schedule would cost about {cost.core_hours_per_week:.3g} core-hours a week "
        f"({cost.firings_per_week} firings x {cost.per_firing.core_hours:.3g} core-hours), "
        f"more than the {cap:g} allowed",
        field="cron",
        hint="fire less often, or make each study smaller (fewer runs, a lower fidelity); "
        "DEMDOE_MAX_SCHEDULE_CORE_HOURS_PER_WEEK sets the cap",
    )


class StreamSlots:
    """Open event streams per owner in this process. A stream is counted while its body
    iterator lives: released when it ends, or when a response that never started is
    collected."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self._open: dict[str, weakref.WeakSet[Any]] = {}

    def count(self, owner: str) -> int:
        return len(self._open.get(owner, ()))

    def take(self, owner: str, stream: Any) -> None:
        """Count ``stream`` for ``owner``, or raise 429 when the owner holds the limit."""
        if self.count(owner) >= self.limit:
            raise too_many(
                "events",
                f"{self.limit} event streams of yours are open, the most allowed at once",
                "close a stream (one per study is enough; DEMDOE_MAX_EVENT_STREAMS)",
                retry_after_s=5,
            )
        self._open.setdefault(owner, weakref.WeakSet()).add(stream)

    def release(self, owner: str, stream: Any) -> None:
        self._open.get(owner, weakref.WeakSet()).discard(stream)
