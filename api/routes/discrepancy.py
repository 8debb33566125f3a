"""The discrepancy investigation of a study: queue it, read it (``demdoe.discrepancy/1``).

The request is checked as the CLI checks its options (measured data against the study,
stated noise, effect names, held-out settings, a backend with effects) before anything is
stored: a bad request is 422 naming the field and leaves no row. Its largest batch of runs
(solver/discrepancy/budget.py) must fit the owner's queue quota: 422 when it is larger
than the quota, 429 when the owner's queued runs leave too little of it. The measured data are
the body's CSV text, or else the study's uploaded measurements (the latest, or the one
named by ``measurement_id``).

The investigation's simulations are runs of the study on its own backend (synthetic or
the DEM model), listed with its other runs (``discrepancy_id`` set); ``runs`` here counts
them by state while it goes on.

Every investigation stays stored: ``GET /studies/{id}/discrepancies`` lists them (newest
first, with state and verdict), ``.../discrepancies/{n}`` is one, and
``.../discrepancies/{n}/report.html`` its report page, rendered from its stored document by
the report's one discrepancy renderer (``solver/report/discrepancy_section.py``, as
``demdoe discrepancy --report`` writes it).
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any

from fastapi import APIRouter, Body, HTTPException, Query, Response, status
from fastapi.responses import HTMLResponse
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy import select
from sqlalchemy.orm import Session

from api import quotas
from api.access import not_found, owned_study
from api.deps import PrincipalDep, SessionDep, SettingsDep, TasksDep
from api.idempotent import IdempotencyHeader, Keyed
from api.params import MAX_ID, DiscrepancyId, Offset, StudyId
from api.routing import AuthFirstRoute
from solver.discrepancy import Options, measured_from_text
from solver.discrepancy.budget import batches, largest
from solver.discrepancy.search import DEFAULT_SEARCH, Search
from solver.discrepancy.simulators import effect_simulator
from solver.discrepancy.workflow import plan
from solver.errors import InputError
from solver.study import study_from_mapping
from solver.study.text import Label, Storable
from store import discrepancies
from store.keys import Principal
from store.rundirs import study_dir
from store.tables import Discrepancy, Measurement
from store.tables import Study as StudyRow

router = APIRouter(prefix="/studies/{study_id}", tags=["discrepancy"],
                   route_class=AuthFirstRoute)
REPORT = "discrepancy.html"  # as worker/discrepancy.py writes it


class DiscrepancyIn(BaseModel):
    model_config = ConfigDict(extra="forbid")

    measured: Storable | None = Field(
        default=None, description="measured CSV text; default: the study's uploaded "
        "measurements")
    measurement_id: int | None = Field(default=None, ge=1, le=MAX_ID,
                                       description="which upload to use")
    effects: list[Label] | None = Field(default=None, max_length=64,
                                        description="candidates (default all)")
    seeds: int = Field(default=2, ge=1, le=64, description="seeds per simulated setting")
    holdout: int | None = Field(default=None, ge=0, le=10_000,
                                description="settings held out")
    noise: dict[Label, float] | None = Field(default=None, max_length=64,
                                             description="stated measurement SD per response")
    calibration: Search = Field(
        default=DEFAULT_SEARCH, description="how step 3 searches the named effect's strength: "
        "batched = a grid then its parabola's vertex (two batches of runs), brent = one run "
        "batch per step of a bounded Brent search")


class DiscrepancyOut(BaseModel):
    id: int
    state: str
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    result: dict[str, Any] | None = Field(description="the demdoe.discrepancy/1 document")
    error: dict[str, Any] | None
    wait_reason: str | None = Field(
        default=None, description="why it waits with none of its runs queued: its next "
        "batch would pass the owner's queue quota (it is tried again as runs start)")
    runs: dict[str, int] = Field(
        default_factory=dict, description="the investigation's runs (runs of the study with "
        "its discrepancy_id) by state; state 'waiting' while they are simulated")

    @classmethod
    def of(cls, row: Discrepancy, session: Session | None = None) -> DiscrepancyOut:
        counts = discrepancies.run_counts(session, [row.id])[row.id] if session else {}
        return cls(id=row.id, state=row.state, created_at=row.created_at,
                   started_at=row.started_at, finished_at=row.finished_at, result=row.result,
                   error=row.error, wait_reason=row.wait_reason, runs=counts)


class DiscrepancySummary(BaseModel):
    """One investigation in the study's list: what was asked and what it concluded, without
    the document (``GET .../discrepancies/{id}`` has it)."""

    id: int
    state: str
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    verdict: str | None = Field(description="named | ambiguous | none, once done")
    effect: str | None = Field(description="the named effect")
    ambiguous_between: list[str] | None
    reason: str | None
    seeds: int | None
    holdout: int | None
    effects: list[str] | None = Field(description="the candidates asked for (null: all)")
    error: dict[str, Any] | None
    runs: dict[str, int]
    report: bool = Field(description="whether .../report.html has a page (a done one)")

    @classmethod
    def of(cls, row: Discrepancy, runs: dict[str, int]) -> DiscrepancySummary:
        result, request = row.result or {}, row.request or {}
        return cls(id=row.id, state=row.state, created_at=row.created_at,
                   started_at=row.started_at, finished_at=row.finished_at,
                   verdict=result.get("verdict"), effect=result.get("effect"),
                   ambiguous_between=result.get("ambiguous_between"),
                   reason=result.get("reason"), seeds=request.get("seeds"),
                   holdout=request.get("holdout"), effects=request.get("effects"),
                   error=row.error, runs=runs, report=row.result is not None)


class DiscrepancyPage(BaseModel):
    items: list[DiscrepancySummary]
    total: int
    limit: int
    offset: int


def _measured_text(session: SessionDep, study_id: int, body: DiscrepancyIn) -> str:
    if body.measured is not None:
        return body.measured
    query = select(Measurement).where(Measurement.study_id == study_id)
    if body.measurement_id is not None:
        query = query.where(Measurement.id == body.measurement_id)
    m = session.scalar(query.order_by(Measurement.id.desc()).limit(1))
    if m is None:
        field = "measurement_id" if body.measurement_id is not None else "measured"
        raise InputError("the study has no such measured data", field=field,
                         hint="send measured (CSV text) or POST /studies/{id}/measurements")
    return m.csv_text


@router.post("/discrepancy", status_code=status.HTTP_202_ACCEPTED,
             response_model=DiscrepancyOut,
             summary="Queue a discrepancy investigation (simulation against measurement)")
def post_discrepancy(study_id: StudyId, who: PrincipalDep, session: SessionDep,
                     settings: SettingsDep, tasks: TasksDep, response: Response,
                     body: Annotated[DiscrepancyIn | None, Body()] = None,
                     idempotency_key: IdempotencyHeader = None) -> DiscrepancyOut:
    body = body or DiscrepancyIn()
    keyed = Keyed.of(who.owner, idempotency_key, "discrepancy investigation",
                     f"/studies/{study_id}/discrepancy", body.model_dump(mode="json"))
    if (done := keyed.replay(session, response, _answer)) is not None:
        return done
    row = owned_study(session, who, study_id)
    study = study_from_mapping(row.document)
    text = _measured_text(session, study_id, body)
    measured = measured_from_text(text, study)
    options = Options(effects=body.effects, seeds=body.seeds, holdout=body.holdout,
                      noise=body.noise, calibration=body.calibration)
    checked = plan(measured, effect_simulator(study), options)
    quotas.check_investigation(session, settings, who.owner,
                               largest(batches(study, measured, checked, options)))
    request = {"measured": text, **body.model_dump(exclude={"measured", "measurement_id"})}

    def create() -> DiscrepancyOut:
        item = discrepancies.create(session, study_id, request)
        keyed.remember(session, settings, item.id, status.HTTP_202_ACCEPTED)
        session.commit()  # a worker must find the row its message names
        discrepancies.enqueue(tasks, settings, item.id)
        return DiscrepancyOut.of(item)

    return keyed.once(session, response, create, _answer)


def _answer(session: Session, discrepancy_id: int) -> DiscrepancyOut | None:
    """A replayed request's investigation as it is now, or None when deleted since."""
    item = session.get(Discrepancy, discrepancy_id)
    return DiscrepancyOut.of(item, session) if item is not None else None


@router.get("/discrepancy", response_model=DiscrepancyOut,
            summary="The latest discrepancy investigation")
def get_discrepancy(study_id: StudyId, who: PrincipalDep, session: SessionDep) -> DiscrepancyOut:
    owned_study(session, who, study_id)
    item = discrepancies.latest(session, study_id)
    if item is None:
        raise not_found("discrepancy")
    return DiscrepancyOut.of(item, session)


@router.get("/discrepancy/report.html", response_class=HTMLResponse,
            summary="The latest investigation's report section")
def get_discrepancy_report(study_id: StudyId, who: PrincipalDep, session: SessionDep,
                           settings: SettingsDep) -> HTMLResponse:
    owned_study(session, who, study_id)
    path = study_dir(settings.runs_root, study_id) / REPORT
    if not path.is_file():
        raise not_found("discrepancy report")
    return HTMLResponse(path.read_text(encoding="utf-8"))


@router.get("/discrepancies", response_model=DiscrepancyPage,
            summary="Every discrepancy investigation of the study, newest first")
def list_discrepancies(study_id: StudyId, who: PrincipalDep, session: SessionDep,
                       limit: Annotated[int, Query(ge=1, le=200)] = 50,
                       offset: Offset = 0) -> DiscrepancyPage:
    owned_study(session, who, study_id)
    rows, total = discrepancies.of_study(session, study_id, limit, offset)
    counts = discrepancies.run_counts(session, [r.id for r in rows])
    return DiscrepancyPage(items=[DiscrepancySummary.of(r, counts[r.id]) for r in rows],
                           total=total, limit=limit, offset=offset)


def _investigation(session: Session, who: Principal, study_id: int,
                   discrepancy_id: int) -> tuple[StudyRow, Discrepancy]:
    study = owned_study(session, who, study_id)
    row = discrepancies.one(session, study_id, discrepancy_id)
    if row is None:
        raise not_found("discrepancy")
    return study, row


@router.get("/discrepancies/{discrepancy_id}", response_model=DiscrepancyOut,
            summary="One discrepancy investigation of the study")
def get_one_discrepancy(study_id: StudyId, discrepancy_id: DiscrepancyId, who: PrincipalDep,
                        session: SessionDep) -> DiscrepancyOut:
    _, row = _investigation(session, who, study_id, discrepancy_id)
    return DiscrepancyOut.of(row, session)


@router.get("/discrepancies/{discrepancy_id}/report.html", response_class=HTMLResponse,
            summary="One investigation's report page (self-contained HTML)")
def get_one_discrepancy_report(study_id: StudyId, discrepancy_id: DiscrepancyId,
                               who: PrincipalDep, session: SessionDep) -> HTMLResponse:
    study_row, row = _investigation(session, who, study_id, discrepancy_id)
    if row.result is None:
        raise HTTPException(
            status.HTTP_409_CONFLICT,
            detail={"field": "state", "message": f"the investigation is {row.state}; only a "
                    "done one has a report", "hint": "wait for it to finish"})
    # the report's renderer draws with matplotlib: imported on the first report, not with the API
    from solver.report.discrepancy_section import discrepancy_report_html

    study = study_from_mapping(study_row.document)
    when = row.finished_at or row.created_at
    return HTMLResponse(discrepancy_report_html(study, row.result, generated=when))
