"""What a study costs before it runs: the one estimate the preview and schedules show.

Why one place: ``POST /studies/preview`` and a schedule's creation must tell the same
numbers for the same document. A LIGGGHTS study is priced by the measured cost model
(:mod:`solver.dem.cost`: every design point's wall time on its own MPI ranks); a surrogate
study by its declared ``cost_s`` per run on one core. Other backends give no estimate.
A schedule's rate is counted from its cron over the coming week, in its time zone.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timedelta
from zoneinfo import ZoneInfo

from croniter import CroniterBadDateError, croniter

from solver.backends import SurrogateBackend, get_backend
from solver.design import DesignMatrix, build_design
from solver.study import Study
from store.tables import utcnow

WEEK = timedelta(days=7)


@dataclass(frozen=True)
class StudyCost:
    """One study's predicted cost: the mean wall time of a run and the core-hours of all."""

    run_s: float
    core_hours: float


def study_cost(study: Study, design: DesignMatrix | None = None) -> StudyCost | None:
    """The study's estimate, or None when its backend gives none; ``design`` is the
    study's own (:func:`build_design`), when the caller built it already."""
    backend = get_backend(study)
    if isinstance(backend, SurrogateBackend):
        n = (design if design is not None else build_design(study)).n_runs
        return StudyCost(run_s=backend.spec.cost_s, core_hours=n * backend.spec.cost_s / 3600)
    if hasattr(backend, "cores"):  # DEM: the measured cost model
        from solver.dem.cost import study_run_estimates  # the DEM model loads on demand

        runs = study_run_estimates(study)
        if not runs:
            return None
        return StudyCost(run_s=sum(e.wall_s for e in runs) / len(runs),
                         core_hours=sum(e.core_hours for e in runs))
    return None


def firings_per_week(cron: str, timezone: str, now: datetime | None = None) -> int:
    """How often the cron fires in the week from ``now`` (a checked cron and zone)."""
    tz = ZoneInfo(timezone)
    start = (now or utcnow()).astimezone(tz)
    end = start + WEEK
    it = croniter(cron, start)
    n = 0
    try:
        while it.get_next(datetime) <= end:
            n += 1
    except CroniterBadDateError:  # no date left (a cron of one far date)
        pass
    return n


@dataclass(frozen=True)
class ScheduleCost:
    per_firing: StudyCost
    firings_per_week: int

    @property
    def core_hours_per_week(self) -> float:
        return self.per_firing.core_hours * self.firings_per_week

    @property
    def core_hours_per_day(self) -> float:
        return self.core_hours_per_week / 7.0


def schedule_cost(study: Study, cron: str, timezone: str) -> ScheduleCost | None:
    per_firing = study_cost(study)
    if per_firing is None:
        return None
    return ScheduleCost(per_firing, firings_per_week(cron, timezone))
