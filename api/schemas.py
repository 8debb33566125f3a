"""The API's response and request bodies, kept apart from the tables.

A table can gain a column without the API changing, and the API never leaks a column it did
not mean to publish (claim tokens, key hashes).
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from solver.study.text import Cron, Label, Name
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
    def of(cls, row: StudyRow, progress: dict[str, Any]) -> StudyOut:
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
            document=row.document,
        )


class StudyPage(BaseModel):
    items: list[StudyOut]
    total: int
    limit: int
    offset: int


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
    discrepancy_id: int | None = Field(
        default=None, description="the discrepancy investigation the run simulates for "
        "(point_type 'discrepancy', block its batch); null for a run of the design")
    variant: dict[str, Any] | None = Field(
        default=None, description="an investigation's run: the effects on and the seed")

    @classmethod
    def of(cls, r: Run) -> RunOut:
        return cls(
            run_no=r.run_no,
            std_order=r.std_order,
            block=r.block,
            point_type=r.point_type,
            factors=r.factors,
            coded=r.coded,
            state=r.state,
            attempts=r.attempts,
            worker=r.worker,
            queued_at=r.queued_at,
            started_at=r.started_at,
            finished_at=r.finished_at,
            duration_s=r.duration_s,
            result=r.result,
            reason=r.reason,
            log_tail=r.log_tail,
            discrepancy_id=r.discrepancy_id,
            variant=r.variant,
        )


class PreviewOut(BaseModel):
    n_runs: int
    columns: list[str]
    rows: list[dict[str, Any]]
    estimated_run_s: float | None = Field(
        description="wall time of one run where the backend knows it (surrogate cost_s)"
    )
    notes: list[str]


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

    @classmethod
    def of(cls, s: Schedule) -> ScheduleOut:
        return cls(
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
        )
