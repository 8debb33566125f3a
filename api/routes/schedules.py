"""Schedules: a study template started on a cron expression in a time zone."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Response, status
from pydantic import ValidationError
from sqlalchemy import select
from sqlalchemy.orm import Session

from api import documents, quotas
from api.access import owned_schedule
from api.cron import check_schedule_cron
from api.deps import PrincipalDep, SessionDep, SettingsDep
from api.estimates import ScheduleCost, schedule_cost
from api.idempotent import IdempotencyHeader, Keyed
from api.params import ScheduleId
from api.routes.studies import studies_out
from api.routing import AuthFirstRoute
from api.schemas import (
    CronPreviewIn,
    CronPreviewOut,
    ScheduleEstimateOut,
    ScheduleIn,
    ScheduleOut,
    SchedulePatch,
    StudyOut,
)
from solver.errors import DemdoeError
from solver.study import study_from_mapping
from store import schedules
from store.settings import Settings
from store.tables import Schedule, utcnow
from store.tables import Study as StudyRow

router = APIRouter(prefix="/schedules", tags=["schedules"], route_class=AuthFirstRoute)


@router.post("", status_code=status.HTTP_201_CREATED, response_model=ScheduleOut)
def create_schedule(
    body: ScheduleIn, who: PrincipalDep, session: SessionDep, settings: SettingsDep,
    response: Response, idempotency_key: IdempotencyHeader = None,
) -> ScheduleOut:
    keyed = Keyed.of(who.owner, idempotency_key, "schedule", "/schedules",
                     body.model_dump(mode="json"))
    if (done := keyed.replay(session, response, _answer)) is not None:
        return done
    check_schedule_cron(body.cron, body.timezone, settings.min_schedule_interval_s)
    study = documents.parse(body.template, settings)
    cost = schedule_cost(study, body.cron, body.timezone)
    quotas.check_schedule_cost(settings, cost)

    def create() -> ScheduleOut:
        row = Schedule(
            owner=who.owner,
            name=body.name,
            template=study.model_dump(mode="json"),
            cron=body.cron,
            timezone=body.timezone,
            enabled=body.enabled,
            next_fire_at=schedules.next_fire(body.cron, body.timezone, utcnow()),
        )
        session.add(row)
        session.flush()
        keyed.remember(session, settings, row.id, status.HTTP_201_CREATED)
        return ScheduleOut.of(row, cost)

    return keyed.once(session, response, create, _answer)


def _answer(session: Session, schedule_id: int) -> ScheduleOut | None:
    """A replayed request's schedule as it is now, or None when it was deleted since."""
    row = session.get(Schedule, schedule_id)
    return ScheduleOut.of(row, _cost(row)) if row is not None else None


@router.post(
    "/preview",
    response_model=CronPreviewOut,
    summary="Check a cron expression and list its next firings",
)
def preview_cron(
    body: CronPreviewIn, who: PrincipalDep, settings: SettingsDep
) -> CronPreviewOut:
    """What creating a schedule of ``cron`` in ``timezone`` would check (422 naming the
    field otherwise), and the fire times it would have; nothing is stored, no database."""
    check_schedule_cron(body.cron, body.timezone, settings.min_schedule_interval_s)
    cost = None
    if body.template is not None:
        cost = _template_cost(body.template, body.cron, body.timezone, settings)
        quotas.check_schedule_cost(settings, cost)  # 422 naming cron, as creating would
    return CronPreviewOut(
        cron=body.cron,
        timezone=body.timezone,
        next_firings=schedules.fire_times(body.cron, body.timezone, utcnow(), body.count),
        estimate=ScheduleEstimateOut.of(cost) if cost is not None else None,
    )


def _template_cost(template: dict[str, Any], cron: str, tz: str,
                   settings: Settings) -> ScheduleCost | None:
    """A template's schedule estimate, None when the template does not parse: the study
    preview names its error (POST /studies/preview); this answer is about the cron."""
    try:
        return schedule_cost(documents.parse(template, settings), cron, tz)
    except (DemdoeError, ValidationError):
        return None


@router.get("", response_model=list[ScheduleOut])
def list_schedules(who: PrincipalDep, session: SessionDep) -> list[ScheduleOut]:
    stmt = select(Schedule).order_by(Schedule.id)
    if not who.is_admin:
        stmt = stmt.where(Schedule.owner == who.owner)
    return [ScheduleOut.of(s) for s in session.scalars(stmt)]


@router.get("/{schedule_id}", response_model=ScheduleOut)
def get_schedule(schedule_id: ScheduleId, who: PrincipalDep, session: SessionDep) -> ScheduleOut:
    row = owned_schedule(session, who, schedule_id)
    return ScheduleOut.of(row, _cost(row))


def _cost(row: Schedule, cron: str | None = None, tz: str | None = None) -> ScheduleCost | None:
    """The stored schedule's estimate (at ``cron``/``tz`` when given), or None when its
    template no longer builds a study (the schedule then shows its ``last_error``)."""
    try:
        study = study_from_mapping(row.template)
        return schedule_cost(study, cron or row.cron, tz or row.timezone)
    except (DemdoeError, ValidationError):
        return None


@router.patch("/{schedule_id}", response_model=ScheduleOut, summary="Enable, disable, re-time")
def patch_schedule(
    schedule_id: ScheduleId,
    body: SchedulePatch,
    who: PrincipalDep,
    session: SessionDep,
    settings: SettingsDep,
) -> ScheduleOut:
    row = owned_schedule(session, who, schedule_id)
    cron = body.cron if body.cron is not None else row.cron
    tz = body.timezone if body.timezone is not None else row.timezone
    check_schedule_cron(cron, tz, settings.min_schedule_interval_s)
    cost = _cost(row, cron, tz)
    if body.enabled if body.enabled is not None else row.enabled:  # off: it costs nothing
        quotas.check_schedule_cost(settings, cost)
    retimed = (cron, tz) != (row.cron, row.timezone)
    row.cron, row.timezone = cron, tz
    if body.name is not None:
        row.name = body.name
    if body.enabled is not None:
        # Re-enabling computes the next window from now: disabled time is not "missed".
        if body.enabled and not row.enabled:
            retimed = True
        row.enabled = body.enabled
    if retimed:
        row.next_fire_at = schedules.next_fire(cron, tz, utcnow())
    session.flush()
    return ScheduleOut.of(row, cost)


@router.delete("/{schedule_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_schedule(schedule_id: ScheduleId, who: PrincipalDep, session: SessionDep) -> Response:
    session.delete(owned_schedule(session, who, schedule_id))
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get(
    "/{schedule_id}/studies", response_model=list[StudyOut], summary="Studies it started"
)
def schedule_history(
    schedule_id: ScheduleId, who: PrincipalDep, session: SessionDep
) -> list[StudyOut]:
    owned_schedule(session, who, schedule_id)
    rows = session.scalars(
        select(StudyRow).where(StudyRow.schedule_id == schedule_id).order_by(StudyRow.id.desc())
    )
    return studies_out(session, list(rows))
