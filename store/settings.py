"""Service settings from the environment (``DEMDOE_*``), one object for API, worker and beat.

The style follows fastapi/full-stack-fastapi-template: a pydantic-settings class with typed
fields and checks across fields, so a misconfigured deployment fails at start with a named
variable instead of half-working (e.g. a broker visibility timeout below the hard time limit
would make Redis hand a long run to a second worker while the first is still on it).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Self

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="DEMDOE_", env_file=None, extra="ignore")

    database_url: str = Field(
        default="sqlite:///./demdoe.db",
        description="SQLAlchemy URL; sqlite (embedded, WAL) or postgresql+psycopg",
    )
    redis_url: str = "redis://127.0.0.1:6379/0"
    runs_root: Path = Field(default=Path("./runs"), description="one directory per (study, run)")
    queue_prefix: str = Field(
        default="demdoe", description="prefix of the Celery queue names (isolates deployments)"
    )
    # Time limits (seconds). A run's own limit comes from its backend (the fidelity); these
    # bound it so the broker's visibility timeout can be set above every possible hard limit.
    max_time_limit_s: float = Field(default=6 * 3600.0, gt=0)
    soft_margin_s: float = Field(default=30.0, ge=0, description="soft limit before the hard")
    visibility_timeout_s: float | None = Field(
        default=None, description="Redis visibility timeout; default 1.25 x max_time_limit_s"
    )
    max_retries: int = Field(default=2, ge=0, le=20, description="retries of a transient failure")
    retry_backoff_s: float = Field(default=5.0, ge=0)
    max_failure_rate: float = Field(
        default=0.3, gt=0, le=1, description="share of runs failed that stops a study"
    )
    min_failures_to_stop: int = Field(default=3, ge=1)
    worker_concurrency: int = Field(default=1, ge=1)
    cancel_poll_s: float = Field(default=0.5, gt=0)
    max_upload_bytes: int = Field(default=1 << 20, gt=0, description="request body limit")
    max_runs_per_study: int = Field(default=2000, ge=1)
    require_solver: bool = Field(
        default=True, description="readiness fails when the LIGGGHTS binary is missing "
        "(DEMDOE_LIGGGHTS, or the cached build of scripts/build_liggghts.sh)"
    )
    beat_interval_s: float = Field(default=15.0, gt=0)
    sweep_grace_s: float = Field(
        default=300.0,
        gt=0,
        description="how long a queued run or an analysing study may go without a live "
        "message before beat's sweeper sends it again (must cover sending a whole study)",
    )
    lease_s: float = Field(
        default=120.0,
        gt=0,
        description="how long a running run's claim lasts without a heartbeat; the sweeper "
        "re-queues (or abandons) a run whose lease expired",
    )
    heartbeat_s: float | None = Field(
        default=None, gt=0, description="lease renewal interval; default lease_s / 4"
    )
    result_write_retries: int = Field(
        default=6, ge=0, le=20, description="tries of a run's final result write on a "
        "database error, with doubling backoff (the simulation is not re-run)"
    )
    result_write_backoff_s: float = Field(default=1.0, ge=0)
    data_root: Path | None = Field(
        default=None,
        description="the only directory REST study documents may name files in (surrogate "
        "fits); unset: no file paths accepted over REST",
    )

    # Per-owner quotas of the API (429 with Retry-After past them) and its other limits.
    max_running_studies: int = Field(
        default=20, ge=1, description="studies one owner may have running at once"
    )
    max_queued_runs: int = Field(
        default=5000, ge=1, description="runs one owner may have queued at once"
    )
    max_event_streams: int = Field(
        default=8, ge=1, description="event streams one owner may hold open (per API process)"
    )
    min_schedule_interval_s: float = Field(
        default=300.0, ge=0, description="a schedule may fire at most once in this time"
    )
    max_schedule_core_hours_per_week: float | None = Field(
        default=None, gt=0, description="a schedule whose estimated cost (core-hours per "
        "firing x firings in a week) passes this is refused; unset: no cap",
    )
    max_zip_bytes: int = Field(
        default=1 << 30, gt=0, description="largest run directory files.zip sends"
    )
    api_docs: bool = Field(default=True, description="serve /docs and /redoc")
    dashboard_dir: Path | None = Field(
        default=None, description="the dashboard's built bundle, served at /; unset: "
        "frontend/dist of the source checkout (an installed package has none: the API image "
        "sets this to the bundle its first stage built)",
    )
    max_concurrent_writes: int | None = Field(
        default=None, ge=1, description="writing requests at once (default: 4 on SQLite, 16)"
    )
    write_wait_s: float = Field(
        default=5.0, gt=0, description="how long a writing request waits for a slot (then 503)"
    )
    idempotency_ttl_s: float = Field(
        default=24 * 3600.0,
        gt=0,
        description="how long an Idempotency-Key of POST /studies is remembered (a retry "
        "after it creates anew); beat's sweeper deletes expired keys",
    )

    @model_validator(mode="after")
    def _visibility_above_hard_limit(self) -> Self:
        vt = self.broker_visibility_timeout_s
        hard = self.max_time_limit_s + 2 * self.soft_margin_s  # the largest Celery hard limit
        if vt <= hard:
            raise ValueError(
                f"DEMDOE_VISIBILITY_TIMEOUT_S ({vt:g}) must exceed the largest hard time limit "
                f"({hard:g} = DEMDOE_MAX_TIME_LIMIT_S + 2 x DEMDOE_SOFT_MARGIN_S), or Redis "
                "re-delivers runs that are still running"
            )
        return self

    @property
    def heartbeat_interval_s(self) -> float:
        return self.heartbeat_s or self.lease_s / 4

    @property
    def broker_visibility_timeout_s(self) -> float:
        return self.visibility_timeout_s or 1.25 * self.max_time_limit_s

    @property
    def simulation_queue(self) -> str:
        return f"{self.queue_prefix}.simulation"

    @property
    def analysis_queue(self) -> str:
        return f"{self.queue_prefix}.analysis"


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process's settings, read once from the environment."""
    return Settings()
