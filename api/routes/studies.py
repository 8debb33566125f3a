"""Studies: create (from the CLI's document), preview, list, get, cancel, delete, clone."""

from __future__ import annotations

import shutil
from typing import Annotated, Any

from fastapi import APIRouter, Body, HTTPException, Query, Response, status
from sqlalchemy import func, select

from api import documents
from api.access import owned_study
from api.deps import PrincipalDep, SessionDep, SettingsDep, TasksDep
from api.schemas import CloneIn, PreviewOut, StudyOut, StudyPage
from solver.backends import SurrogateBackend, get_backend
from solver.design import build_design, runsheet_columns, runsheet_rows
from store import runs as run_store
from store.dispatch import enqueue_analysis, revoke_runs, submit_study
from store.rundirs import study_dir
from store.states import RunState, StudyState
from store.studies import progress
from store.tables import Run
from store.tables import Study as StudyRow

router = APIRouter(prefix="/studies", tags=["studies"])

DocumentBody = Annotated[dict[str, Any], Body(description="the study document, as for the CLI")]


def study_out(session: SessionDep, row: StudyRow) -> StudyOut:
    return StudyOut.of(row, progress(session, row).as_dict())


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=StudyOut,
    summary="Create a study and queue its runs",
)
def create_study(
    document: DocumentBody,
    who: PrincipalDep,
    session: SessionDep,
    settings: SettingsDep,
    tasks: TasksDep,
) -> StudyOut:
    study = documents.parse(document, settings)
    sid = submit_study(tasks, settings, who.owner, study, session=session)
    row = session.get(StudyRow, sid)
    assert row is not None
    return study_out(session, row)


@router.post(
    "/preview",
    response_model=PreviewOut,
    summary="The design a document would run, without storing anything",
)
def preview(document: DocumentBody, who: PrincipalDep, settings: SettingsDep) -> PreviewOut:
    study = documents.parse(document, settings)
    design = build_design(study)
    backend = get_backend(study)
    cost = backend.spec.cost_s if isinstance(backend, SurrogateBackend) else None
    if cost is None and hasattr(backend, "cores"):  # DEM: the measured cost model
        from solver.dem.cost import study_run_estimates  # the DEM model loads on demand

        walls = [e.wall_s for e in study_run_estimates(study)]
        cost = sum(walls) / len(walls)
    return PreviewOut(
        n_runs=design.n_runs,
        columns=runsheet_columns(study),
        rows=runsheet_rows(design, study),
        estimated_run_s=cost,
        notes=list(design.notes),
    )


@router.get("", response_model=StudyPage, summary="List studies (paginated)")
def list_studies(
    who: PrincipalDep,
    session: SessionDep,
    state: StudyState | None = None,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    offset: Annotated[int, Query(ge=0)] = 0,
) -> StudyPage:
    stmt = select(StudyRow)
    if not who.is_admin:
        stmt = stmt.where(StudyRow.owner == who.owner)
    if state is not None:
        stmt = stmt.where(StudyRow.state == state.value)
    total = session.scalar(select(func.count()).select_from(stmt.subquery())) or 0
    rows = session.scalars(stmt.order_by(StudyRow.id.desc()).limit(limit).offset(offset)).all()
    return StudyPage(
        items=[study_out(session, r) for r in rows], total=total, limit=limit, offset=offset
    )


@router.get("/{study_id}", response_model=StudyOut, summary="A study, its state and progress")
def get_study(study_id: int, who: PrincipalDep, session: SessionDep) -> StudyOut:
    return study_out(session, owned_study(session, who, study_id))


@router.post("/{study_id}/cancel", response_model=StudyOut, summary="Cancel a running study")
def cancel_study(
    study_id: int, who: PrincipalDep, session: SessionDep, settings: SettingsDep, tasks: TasksDep
) -> StudyOut:
    row = owned_study(session, who, study_id)
    queued = session.scalars(
        select(Run.run_no).where(Run.study_id == study_id, Run.state == RunState.queued.value)
    ).all()
    run_store.cancel_study(session, study_id)
    session.commit()
    revoke_runs(tasks, settings, study_id, queued)
    session.refresh(row)
    return study_out(session, row)


@router.delete(
    "/{study_id}", status_code=status.HTTP_204_NO_CONTENT, summary="Cancel and delete a study"
)
def delete_study(
    study_id: int, who: PrincipalDep, session: SessionDep, settings: SettingsDep, tasks: TasksDep
) -> Response:
    row = owned_study(session, who, study_id)
    all_runs = session.scalars(select(Run.run_no).where(Run.study_id == study_id)).all()
    run_store.cancel_study(session, study_id)
    session.commit()
    revoke_runs(tasks, settings, study_id, all_runs)
    session.delete(row)
    session.commit()
    shutil.rmtree(study_dir(settings.runs_root, study_id), ignore_errors=True)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.post(
    "/{study_id}/clone",
    status_code=status.HTTP_201_CREATED,
    response_model=StudyOut,
    summary="A new study from this one's document with changes merged in",
)
def clone_study(
    study_id: int,
    body: CloneIn,
    who: PrincipalDep,
    session: SessionDep,
    settings: SettingsDep,
    tasks: TasksDep,
) -> StudyOut:
    row = owned_study(session, who, study_id)
    doc = documents.merge(row.document, body.changes)
    if body.name:
        doc["name"] = body.name
    study = documents.parse(doc, settings)
    sid = submit_study(tasks, settings, who.owner, study, session=session)
    new = session.get(StudyRow, sid)
    assert new is not None
    return study_out(session, new)


@router.post(
    "/{study_id}/analysis",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=StudyOut,
    summary="Analyse again (e.g. after measured data arrived); the study must be finished",
)
def reanalyse(
    study_id: int, who: PrincipalDep, session: SessionDep, settings: SettingsDep, tasks: TasksDep
) -> StudyOut:
    row = owned_study(session, who, study_id)
    if not run_store.reopen_analysis(session, study_id):
        raise _conflict(f"the study is {row.state}; only a done or stopped study is re-analysed")
    session.commit()
    enqueue_analysis(tasks, settings, study_id)
    session.refresh(row)
    return study_out(session, row)


def _conflict(message: str) -> HTTPException:
    return HTTPException(
        status.HTTP_409_CONFLICT, detail={"field": "state", "message": message, "hint": None}
    )
