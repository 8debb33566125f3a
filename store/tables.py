"""The tables (SQLAlchemy 2 declarative), kept apart from the API's schemas.

Timestamps are stored as UTC and handed back timezone-aware on every backend (SQLite keeps
no zone), so arithmetic on them never mixes naive and aware datetimes.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any, ClassVar

from sqlalchemy import (
    JSON,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
)
from sqlalchemy.engine import Dialect
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, validates

from store.answers import document_json


class UTCDateTime(TypeDecorator[datetime]):
    """A timezone-aware UTC datetime on SQLite and PostgreSQL alike."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetime given to a UTC column")
        return value.astimezone(UTC)

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


def utcnow() -> datetime:
    return datetime.now(UTC)


class Base(DeclarativeBase):
    type_annotation_map: ClassVar[dict[Any, Any]] = {
        dict[str, Any]: JSON,
        list[Any]: JSON,
        datetime: UTCDateTime,
    }


# SQLite AUTOINCREMENT: a deleted newest row's id is never handed out again (migration 0002).
NO_REUSE: dict[str, Any] = {"sqlite_autoincrement": True}


class ApiKey(Base):
    __tablename__ = "api_keys"
    __table_args__ = (NO_REUSE,)
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    prefix: Mapped[str] = mapped_column(String(16), unique=True)
    secret_hash: Mapped[str] = mapped_column(String(64))
    owner: Mapped[str] = mapped_column(String(128), index=True)
    role: Mapped[str] = mapped_column(String(16), default="user")
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    revoked_at: Mapped[datetime | None] = mapped_column(default=None)
    label: Mapped[str | None] = mapped_column(String(200), default=None)
    last_used_at: Mapped[datetime | None] = mapped_column(default=None)
    """Last authentication, to :data:`store.keys.USE_RESOLUTION_S` (not every request)."""


class Schedule(Base):
    __tablename__ = "schedules"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    owner: Mapped[str] = mapped_column(String(128), index=True)
    name: Mapped[str] = mapped_column(String(200))
    template: Mapped[dict[str, Any]] = mapped_column(JSON)
    cron: Mapped[str] = mapped_column(String(120))
    timezone: Mapped[str] = mapped_column(String(64))
    enabled: Mapped[bool] = mapped_column(Boolean, default=True)
    next_fire_at: Mapped[datetime | None] = mapped_column(default=None)
    last_fired_at: Mapped[datetime | None] = mapped_column(default=None)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    last_error: Mapped[str | None] = mapped_column(Text, default=None)

    __table_args__ = (Index("ix_schedules_due", "enabled", "next_fire_at"), NO_REUSE)


class Study(Base):
    __tablename__ = "studies"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    owner: Mapped[str] = mapped_column(String(128), index=True)
    name: Mapped[str] = mapped_column(String(200))
    document: Mapped[dict[str, Any]] = mapped_column(JSON)
    state: Mapped[str] = mapped_column(String(16), index=True)
    n_runs: Mapped[int] = mapped_column(Integer)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    stop_reason: Mapped[str | None] = mapped_column(Text, default=None)
    schedule_id: Mapped[int | None] = mapped_column(
        ForeignKey("schedules.id", ondelete="SET NULL"), default=None, index=True
    )
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    finished_at: Mapped[datetime | None] = mapped_column(default=None)
    task_nonce: Mapped[str | None] = mapped_column(String(16), default=None)
    # The analysis's claim (migration 0009, store/analyses.py): the delivery analysing the
    # study, its lease, and the claims since the study last entered ``analysing``.
    analysis_token: Mapped[str | None] = mapped_column(String(64), default=None)
    analysis_lease_expires_at: Mapped[datetime | None] = mapped_column(default=None)
    analysis_attempts: Mapped[int] = mapped_column(Integer, default=0)
    # The document as the API answers it (migration 0011, store/answers.py), spliced into
    # the hot GETs' answers; NULL where it could not be written (those take the old path).
    document_json: Mapped[str | None] = mapped_column(Text, default=None)

    __table_args__ = (NO_REUSE,)

    @validates("document")
    def _answered_as(self, _key: str, document: dict[str, Any]) -> dict[str, Any]:
        """Every write of the document writes its answer's JSON too, in the same row and
        so the same transaction (creation, re-optimisation's new criteria, any other)."""
        self.document_json = document_json(document)
        return document


class Run(Base):
    __tablename__ = "runs"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"))
    run_no: Mapped[int] = mapped_column(Integer)  # run order, 1-based
    std_order: Mapped[int] = mapped_column(Integer)
    block: Mapped[int] = mapped_column(Integer, default=1)
    point_type: Mapped[str] = mapped_column(String(32), default="")
    factors: Mapped[dict[str, Any]] = mapped_column(JSON)  # name -> actual value
    coded: Mapped[dict[str, Any]] = mapped_column(JSON)  # name -> coded value
    state: Mapped[str] = mapped_column(String(16), index=True)
    attempts: Mapped[int] = mapped_column(Integer, default=0)  # since the last manual retry
    tries: Mapped[int] = mapped_column(Integer, default=0)  # every claim; names attempt-<k>
    claim_token: Mapped[str | None] = mapped_column(String(64), default=None)
    worker: Mapped[str | None] = mapped_column(String(200), default=None)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    queued_at: Mapped[datetime] = mapped_column(default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(default=None)
    finished_at: Mapped[datetime | None] = mapped_column(default=None)
    duration_s: Mapped[float | None] = mapped_column(Float, default=None)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None)
    reason: Mapped[str | None] = mapped_column(Text, default=None)
    log_tail: Mapped[str | None] = mapped_column(Text, default=None)
    lease_expires_at: Mapped[datetime | None] = mapped_column(default=None)
    # A run executed by a cluster scheduler (worker/slurm.py): its job's state and reason
    scheduler_state: Mapped[str | None] = mapped_column(String(32), default=None)
    scheduler_reason: Mapped[str | None] = mapped_column(String(200), default=None)
    # A run of a discrepancy investigation (migration 0007): the investigation's id, and
    # what it simulates besides its factors, {"effects": {name: strength}, "seed": n}.
    # None for the runs of the study's design, the only ones its analysis reads.
    discrepancy_id: Mapped[int | None] = mapped_column(Integer, default=None, index=True)
    variant: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None)

    __table_args__ = (
        UniqueConstraint("study_id", "run_no", name="uq_runs_study_run"),
        Index("ix_runs_study_state", "study_id", "state"),
        NO_REUSE,
    )


class Event(Base):
    """Append-only log of state changes; the live-progress stream reads it by id."""

    __tablename__ = "events"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"))
    run_no: Mapped[int | None] = mapped_column(Integer, default=None)
    kind: Mapped[str] = mapped_column(String(16))  # "study" | "run" | "analysis"
    state: Mapped[str] = mapped_column(String(16))
    at: Mapped[datetime] = mapped_column(default=utcnow)

    __table_args__ = (Index("ix_events_study_id", "study_id", "id"), NO_REUSE)


class Analysis(Base):
    __tablename__ = "analyses"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(
        ForeignKey("studies.id", ondelete="CASCADE"), index=True
    )
    status: Mapped[str] = mapped_column(String(16))  # "ok" | "error"
    runs_used: Mapped[int] = mapped_column(Integer)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None)
    error: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)

    __table_args__ = (NO_REUSE,)


class Measurement(Base):
    """Field measurements uploaded for a study (CSV, validated against the study)."""

    __tablename__ = "measurements"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(
        ForeignKey("studies.id", ondelete="CASCADE"), index=True
    )
    filename: Mapped[str] = mapped_column(String(255))
    csv_text: Mapped[str] = mapped_column(Text)
    n_rows: Mapped[int] = mapped_column(Integer)
    summary: Mapped[dict[str, Any]] = mapped_column(JSON)
    uploaded_at: Mapped[datetime] = mapped_column(default=utcnow)

    __table_args__ = (NO_REUSE,)


class Discrepancy(Base):
    """A discrepancy investigation of a study (``POST /studies/{id}/discrepancy``): the
    request as sent (measured CSV text and options), its state, and the
    ``demdoe.discrepancy/1`` document or the error."""

    __tablename__ = "discrepancies"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(
        ForeignKey("studies.id", ondelete="CASCADE"), index=True
    )
    # queued | running | waiting (for its runs) | done | failed
    state: Mapped[str] = mapped_column(String(16))
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None)
    error: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    started_at: Mapped[datetime | None] = mapped_column(default=None)
    finished_at: Mapped[datetime | None] = mapped_column(default=None)
    # why it waits with nothing queued: its next batch would pass the owner's queue quota
    wait_reason: Mapped[str | None] = mapped_column(Text, default=None)

    __table_args__ = (NO_REUSE,)


class IdempotencyKey(Base):
    """A creating request's ``Idempotency-Key`` (studies and their clones, schedules,
    measured data, discrepancy investigations, API keys), stored in the transaction that
    stores what it created, so a client that lost the answer can send the request again
    and get the same thing back instead of a second one.

    Unique per (owner, key): one owner's key never meets another's, and two requests with
    one key at once cannot both commit a study (the loser's IntegrityError is its replay).
    """

    __tablename__ = "idempotency_keys"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    owner: Mapped[str] = mapped_column(String(128))
    key: Mapped[str] = mapped_column(String(255))
    request_hash: Mapped[str] = mapped_column(String(64))  # sha256 of path + canonical body
    # Rows before migration 0009 named their study here; 0009 copied it to resource_id.
    study_id: Mapped[int | None] = mapped_column(
        ForeignKey("studies.id", ondelete="SET NULL"), default=None
    )
    # What the request created (migration 0009): "study", "schedule", "measurement",
    # "discrepancy" or "key", and its id (ids are never reused: a deleted one stays gone).
    resource: Mapped[str] = mapped_column(String(32), default="study")
    resource_id: Mapped[int | None] = mapped_column(Integer, default=None)
    status_code: Mapped[int] = mapped_column(Integer)  # the first answer's, replayed
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    expires_at: Mapped[datetime] = mapped_column(index=True)

    __table_args__ = (
        UniqueConstraint("owner", "key", name="uq_idempotency_owner_key"),
        NO_REUSE,
    )
