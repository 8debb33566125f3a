"""The API's response and request bodies, kept apart from the tables.

A table can gain a column without the API changing, and the API never leaks a column it did
not mean to publish (claim tokens, key hashes).
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy import Row

from api.estimates import ScheduleCost
from solver.study.text import Cron, Label, Name
from store import schedules
from store.states import shown_state
from store.tables import Run, Schedule
from store.tables import Study as StudyRow


class ProgressOut(BaseModel):
    counts: dict[str, int] = Field(description="runs per state")
    total: int
    percent_done: float
    elapsed_s: float
    estimated_remaining_s: float | None


class StudyOut(BaseModel):
    id: int
    name: str
    owner: str
    state: str
    n_runs: int
    stop_reason: str | None
    schedule_id: int | None
    created_at: datetime
    finished_at: datetime | None
    progress: ProgressOut
    document: dict[str, Any]

    @classmethod
    def of(cls, row: StudyRow | Row[*tuple[Any, ...]], progress: dict[str, Any],
           document: dict[str, Any] | None = None) -> StudyOut:
        """From an ORM row or a Core row of ``store.studies.SHOWN`` (the hot reads);
        ``document`` in place of the row's (:meth:`json_of`'s empty one)."""
        return cls(
            id=row.id,
            name=row.name,
            owner=row.owner,
            state=row.state,
            n_runs=row.n_runs,
            stop_reason=row.stop_reason,
            schedule_id=row.schedule_id,
            created_at=row.created_at,
            finished_at=row.finished_at,
            progress=ProgressOut(**progress),
            document=row.document if document is None else document,
        )

    @classmethod
    def json_of(cls, row: Row[*tuple[Any, ...]], progress: dict[str, Any]) -> bytes:
        """The answer's bytes for a Core row of ``store.studies.SHOWN``: exactly pydantic's
        JSON of :meth:`of`, with the row's stored ``document_json`` (store/answers.py)
        spliced in where pydantic would have written the document again.

        ``document`` is the model's last field, so the model with an empty document ends
        in ``"document":{}}``, and the stored text takes the ``{}``'s place. A row without
        that text (stored where it could not be written, or by code before migration 0011
        since) takes the old path: its decoded document through pydantic, as before.
        """
        if row.document_json is None:
            return _to_json(cls.of(row, progress))
        head = _to_json(cls.of(row, progress, document={}))
        if not head.endswith(_EMPTY_LAST):  # a field after the document: say so, loudly
            raise AssertionError("StudyOut.document is no longer the last field")
        return b"".join((head[:-3], row.document_json.encode(), b"}"))


_EMPTY_LAST = b'"document":{}}'


def _to_json(model: BaseModel) -> bytes:
    """Pydantic's JSON of ``model``: what FastAPI answers for it as a response model."""
    return model.__pydantic_serializer__.to_json(model)


class StudyPage(BaseModel):
    items: list[StudyOut]
    total: int
    limit: int
    offset: int

    @classmethod
    def json_of(cls, items: list[bytes], total: int, limit: int, offset: int) -> bytes:
        """The page's bytes from its studies' (:meth:`StudyOut.json_of`): pydantic's JSON
        of the page without them, ``{"items":[],...}``, with them between the brackets."""
        empty = _to_json(cls(items=[], total=total, limit=limit, offset=offset))
        if not empty.startswith(b'{"items":[]'):  # a field before the items: say so
            raise AssertionError("StudyPage.items is no longer the first field")
        return b"".join((empty[:10], b",".join(items), empty[10:]))


class RunOut(BaseModel):
    run_no: int
    std_order: int
    block: int
    point_type: str
    factors: dict[str, float]
    coded: dict[str, float]
    state: str
    attempts: int
    worker: str | None
    queued_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    duration_s: float | None
    result: dict[str, float] | None
    reason: str | None
    log_tail: str | None
    scheduler_state: str | None = Field(
        default=None,
        description="the cluster scheduler's state of the run's job (Slurm: PENDING, RUNNING, "
        "COMPLETED ...); null when a worker runs it itself. A run whose job is still "
        "waiting there is shown queued",
    )
    scheduler_reason: str | None = Field(
        default=None, description="why the scheduler holds the job (e.g. Resources, JobHeldUser)"
    )
    discrepancy_id: int | None = Field(
        default=None, description="the discrepancy investigation the run simulates for "
        "(point_type 'discrepancy', block its batch); null for a run of the design")
    variant: dict[str, Any] | None = Field(
        default=None, description="an investigation's run: the effects on and the seed")

    @classmethod
    def of(cls, r: Run | Row[*tuple[Any, ...]]) -> RunOut:
        """From an ORM row or a Core row of ``store.runs.SHOWN_RUN`` (the hot reads)."""
        return cls(
            run_no=r.run_no,
            std_order=r.std_order,
            block=r.block,
            point_type=r.point_type,
            factors=r.factors,
            coded=r.coded,
            state=shown_state(r.state, r.scheduler_state),
            attempts=r.attempts,
            worker=r.worker,
            queued_at=r.queued_at,
            started_at=r.started_at,
            finished_at=r.finished_at,
            duration_s=r.duration_s,
            result=r.result,
            reason=r.reason,
            log_tail=r.log_tail,
            scheduler_state=r.scheduler_state,
            scheduler_reason=r.scheduler_reason,
            discrepancy_id=r.discrepancy_id,
            variant=r.variant,
        )


class PredictionVarianceOut(BaseModel):
    min: float | None
    mean: float | None = Field(description="over a uniform sample of the region")
    max: float | None
    region: dict[str, Any] = Field(description="shape (cube or sphere) and radius, coded units")


class DesignQualityOut(BaseModel):
    """How well the design supports the model, before any run (solver/design/quality.py)."""

    model: str = Field(description="the model order judged (quadratic for an auto order)")
    n_runs: int
    n_terms: int
    terms: list[str]
    vif: dict[str, float | None] = Field(description="variance inflation factor per term")
    leverage: list[float | None] = Field(description="per run, in standard order")
    d_efficiency: float | None = Field(description="percent")
    condition_number: float | None = Field(description="of X'X in coded units")
    scaled_prediction_variance: PredictionVarianceOut
    g_efficiency: float | None = Field(description="percent (an upper bound)")
    aliased: list[str]
    warnings: list[str]


class PreviewOut(BaseModel):
    n_runs: int
    columns: list[str]
    rows: list[dict[str, Any]]
    estimated_run_s: float | None = Field(
        description="wall time of one run where the backend knows it (surrogate cost_s, "
        "the DEM cost model: the mean over the design)"
    )
    estimated_core_hours: float | None = Field(
        default=None, description="predicted core-hours of the whole study (every run on its "
        "own MPI ranks)"
    )
    notes: list[str]
    quality: DesignQualityOut


class CloneIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    changes: dict[str, Any] = Field(
        default_factory=dict,
        description="merged into the document: mappings recursively, anything else replaced",
    )
    name: Name | None = Field(default=None, min_length=1)


class AnalysisOut(BaseModel):
    id: int
    status: str
    runs_used: int
    created_at: datetime
    result: dict[str, Any] | None
    error: dict[str, Any] | None


class MeasurementOut(BaseModel):
    id: int
    filename: str
    n_rows: int
    summary: dict[str, Any]
    uploaded_at: datetime


class ScheduleIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: Name = Field(min_length=1)
    cron: Cron = Field(description="five-field cron expression, e.g. '0 1 * * *'")
    timezone: Label = Field(default="UTC", description="IANA time zone the cron is read in")
    template: dict[str, Any] = Field(description="the study document to start each time")
    enabled: bool = True


class SchedulePatch(BaseModel):
    model_config = ConfigDict(extra="forbid")
    enabled: bool | None = None
    cron: Cron | None = None
    timezone: Label | None = None
    name: Name | None = Field(default=None, min_length=1)


class ScheduleEstimateOut(BaseModel):
    """The cost model's estimate of a schedule (the same as the study preview's)."""

    run_s: float = Field(description="predicted wall time of one run, mean over the design")
    core_hours_per_firing: float = Field(description="predicted core-hours of one study")
    firings_per_week: int = Field(description="times the cron fires in the coming week")
    core_hours_per_day: float
    core_hours_per_week: float

    @classmethod
    def of(cls, cost: ScheduleCost) -> ScheduleEstimateOut:
        return cls(
            run_s=cost.per_firing.run_s,
            core_hours_per_firing=cost.per_firing.core_hours,
            firings_per_week=cost.firings_per_week,
            core_hours_per_day=cost.core_hours_per_day,
            core_hours_per_week=cost.core_hours_per_week,
        )


FIRINGS_SHOWN = 5
"""Fire times a schedule's read model lists (the dashboard shows them)."""
MAX_PREVIEW_FIRINGS = 50


class CronPreviewIn(BaseModel):
    """A cron expression and zone to check and expand before a schedule is made of them."""

    model_config = ConfigDict(extra="forbid")
    cron: Cron = Field(description="five-field cron expression, e.g. '0 1 * * *'")
    timezone: Label = Field(default="UTC", description="IANA time zone the cron is read in")
    count: int = Field(default=FIRINGS_SHOWN, ge=1, le=MAX_PREVIEW_FIRINGS)
    template: dict[str, Any] | None = Field(
        default=None, description="the study document the schedule would start: the answer "
        "then has its estimate, and a cost past the weekly cap is refused as creating is")


class CronPreviewOut(BaseModel):
    cron: str
    timezone: str
    next_firings: list[datetime] = Field(description="fire times strictly after now, UTC")
    estimate: ScheduleEstimateOut | None = Field(
        default=None, description="the template's cost per firing and at the cron's rate "
        "(null without a template, for a backend with no cost model, or for a template the "
        "study preview refuses)")


class ScheduleOut(BaseModel):
    id: int
    name: str
    owner: str
    cron: str
    timezone: str
    enabled: bool
    next_fire_at: datetime | None
    last_fired_at: datetime | None
    created_at: datetime
    template: dict[str, Any]
    last_error: str | None = Field(
        default=None,
        description="why the last window failed to start a study; null after a success",
    )
    estimate: ScheduleEstimateOut | None = Field(
        default=None,
        description="predicted cost per firing and at the cron's rate, where the backend "
        "has a cost model (answered by create, get and patch; null in the listing)",
    )
    next_firings: list[datetime] = Field(
        default_factory=list,
        description=f"the next {FIRINGS_SHOWN} fire times (UTC), the stored next one first; "
        "empty while disabled",
    )

    @classmethod
    def of(cls, s: Schedule, cost: ScheduleCost | None = None) -> ScheduleOut:
        firings: list[datetime] = []
        if s.enabled and s.next_fire_at is not None:
            firings = [s.next_fire_at, *schedules.fire_times(
                s.cron, s.timezone, s.next_fire_at, FIRINGS_SHOWN - 1
            )]
        return cls(
            next_firings=firings,
            id=s.id,
            name=s.name,
            owner=s.owner,
            cron=s.cron,
            timezone=s.timezone,
            enabled=s.enabled,
            next_fire_at=s.next_fire_at,
            last_fired_at=s.last_fired_at,
            created_at=s.created_at,
            template=s.template,
            last_error=s.last_error,
            estimate=ScheduleEstimateOut.of(cost) if cost is not None else None,
        )
