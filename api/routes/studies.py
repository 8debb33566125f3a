"""Studies: create (from the CLI's document), preview, list, get, cancel, delete, clone."""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from typing import Annotated, Any

from fastapi import APIRouter, Body, HTTPException, Query, Response, status
from sqlalchemy import Connection, Row, select
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from api import documents, quotas, reads
from api.access import not_found, owned_study
from api.deps import PrincipalDep, SessionDep, SettingsDep, TasksDep
from api.estimates import study_cost
from api.idempotent import IdempotencyHeader, Keyed
from api.params import Offset, StudyId
from api.routing import AuthFirstRoute
from api.schemas import CloneIn, DesignQualityOut, PreviewOut, StudyOut, StudyPage
from solver.design import (
    DesignMatrix,
    runsheet_columns,
    runsheet_rows,
    study_design_quality,
)
from solver.study import Study
from store import runs as run_store
from store.db import session_scope
from store.dispatch import BrokerUnavailable, enqueue_analysis, revoke_runs, submit_study
from store.rundirs import study_dir
from store.settings import Settings
from store.states import RunState, StudyState
from store.studies import progress, progress_many, shown_page, shown_study
from store.tables import Run
from store.tables import Study as StudyRow

BROKER_DOWN = (
    "stored while the task broker (Redis) is unreachable: beat's sweeper sends its runs "
    "when the broker is back"
)

router = APIRouter(prefix="/studies", tags=["studies"], route_class=AuthFirstRoute)

DocumentBody = Annotated[dict[str, Any], Body(description="the study document, as for the CLI")]
def study_out(session: Session | Connection, row: StudyRow | Row[*tuple[Any, ...]]) -> StudyOut:
    return StudyOut.of(row, progress(session, row).as_dict())


def studies_out(
    session: Session | Connection, rows: Sequence[StudyRow | Row[*tuple[Any, ...]]]
) -> list[StudyOut]:
    """A page of studies with their progress, from one query for all of them."""
    found = progress_many(session, rows)
    return [StudyOut.of(r, found[r.id].as_dict()) for r in rows]


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=StudyOut,
    summary="Create a study and queue its runs",
    responses={202: {"model": StudyOut, "description": BROKER_DOWN}},
)
async def create_study(
    document: DocumentBody,
    who: PrincipalDep,
    settings: SettingsDep,
    tasks: TasksDep,
    response: Response,
    idempotency_key: IdempotencyHeader = None,
) -> StudyOut:
    # Comments, not a docstring (FastAPI would publish it). The whole creation is one call
    # on the thread pool, in a session of its own committed when it returns (before the
    # answer is sent, as the request's session dependency did): as a sync route with that
    # dependency it crossed to the pool four times (the session's opening and closing, the
    # handler, the answer's check).
    def work() -> StudyOut:
        with session_scope(settings.database_url) as session:
            keyed = Keyed.of(who.owner, idempotency_key, "study", "/studies", document)
            if (done := keyed.replay(session, response, _answer)) is not None:
                return done
            study, design = documents.parse_designed(document, settings)
            return _create(tasks, settings, who.owner, study, session, response, keyed,
                           design)

    return await run_in_threadpool(work)


@router.post(
    "/preview",
    response_model=PreviewOut,
    summary="The design a document would run, without storing anything",
)
async def preview(document: DocumentBody, who: PrincipalDep, settings: SettingsDep) -> PreviewOut:
    # one call on the thread pool (as a sync route: two, the handler and the answer's check)
    return await run_in_threadpool(_preview, document, settings)


def _preview(document: dict[str, Any], settings: Settings) -> PreviewOut:
    """The preview's answer: the document's design, run sheet, cost and quality."""
    study, design = documents.parse_designed(document, settings)  # one design for all below
    cost = study_cost(study, design)
    order, quality = study_design_quality(study, design.coded)
    return PreviewOut(
        n_runs=design.n_runs,
        columns=runsheet_columns(study),
        rows=runsheet_rows(design, study),
        estimated_run_s=cost.run_s if cost else None,
        estimated_core_hours=cost.core_hours if cost else None,
        notes=list(design.notes),
        quality=DesignQualityOut.model_validate({"model": order, **quality.to_dict()}),
    )


@router.get("", response_model=StudyPage, summary="List studies (paginated)")
async def list_studies(
    who: PrincipalDep,
    settings: SettingsDep,
    state: StudyState | None = None,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    offset: Offset = 0,
) -> Response:
    # Answered as the bytes pydantic would write for the page, with each study's stored
    # document JSON spliced in (StudyOut.json_of); the response model stays the documented
    # one. A comment, not a docstring: FastAPI would publish that in the OpenAPI document.
    def page(conn: Connection) -> bytes:
        rows, total = shown_page(conn, None if who.is_admin else who.owner,
                                 None if state is None else state.value, limit, offset)
        found = progress_many(conn, rows)
        items = [StudyOut.json_of(r, found[r.id].as_dict()) for r in rows]
        return StudyPage.json_of(items, total, limit, offset)

    return reads.answer(await reads.read(settings, page))


@router.get("/{study_id}", response_model=StudyOut, summary="A study, its state and progress")
async def get_study(study_id: StudyId, who: PrincipalDep, settings: SettingsDep) -> Response:
    # answered as list_studies's items are
    def one(conn: Connection) -> bytes:
        found = shown_study(conn, study_id, None if who.is_admin else who.owner)
        if found is None:
            raise not_found("study")
        row, done = found
        return StudyOut.json_of(row, done.as_dict())

    return reads.answer(await reads.read(settings, one))


@router.post("/{study_id}/cancel", response_model=StudyOut, summary="Cancel a running study")
def cancel_study(
    study_id: StudyId,
    who: PrincipalDep,
    session: SessionDep,
    settings: SettingsDep,
    tasks: TasksDep,
) -> StudyOut:
    row = owned_study(session, who, study_id)
    queued = session.scalars(
        select(Run.run_no).where(Run.study_id == study_id, Run.state == RunState.queued.value)
    ).all()
    run_store.cancel_study(session, study_id)
    session.commit()
    revoke_runs(tasks, settings, study_id, queued, nonce=row.task_nonce)
    session.refresh(row)
    return study_out(session, row)


@router.delete(
    "/{study_id}", status_code=status.HTTP_204_NO_CONTENT, summary="Cancel and delete a study"
)
def delete_study(
    study_id: StudyId,
    who: PrincipalDep,
    session: SessionDep,
    settings: SettingsDep,
    tasks: TasksDep,
) -> Response:
    row = owned_study(session, who, study_id)
    all_runs = session.scalars(select(Run.run_no).where(Run.study_id == study_id)).all()
    nonce = row.task_nonce
    run_store.cancel_study(session, study_id)
    session.commit()
    revoke_runs(tasks, settings, study_id, all_runs, nonce=nonce)
    session.delete(row)
    session.commit()
    shutil.rmtree(study_dir(settings.runs_root, study_id), ignore_errors=True)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.post(
    "/{study_id}/clone",
    status_code=status.HTTP_201_CREATED,
    response_model=StudyOut,
    summary="A new study from this one's document with changes merged in",
    responses={202: {"model": StudyOut, "description": BROKER_DOWN}},
)
def clone_study(
    study_id: StudyId,
    body: CloneIn,
    who: PrincipalDep,
    session: SessionDep,
    settings: SettingsDep,
    tasks: TasksDep,
    response: Response,
    idempotency_key: IdempotencyHeader = None,
) -> StudyOut:
    # The replay first: a retried clone gets its study even if the source was deleted since
    # (the key is the caller's own, so this reveals nothing of another owner's).
    keyed = Keyed.of(who.owner, idempotency_key, "study", f"/studies/{study_id}/clone",
                     body.model_dump(mode="json"))
    if (done := keyed.replay(session, response, _answer)) is not None:
        return done
    row = owned_study(session, who, study_id)
    doc = documents.merge(row.document, body.changes)
    if body.name:
        doc["name"] = body.name
    study = documents.parse(doc, settings)
    return _create(tasks, settings, who.owner, study, session, response, keyed)


@router.post(
    "/{study_id}/analysis",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=StudyOut,
    summary="Analyse again (e.g. after measured data arrived); the study must be finished",
)
def reanalyse(
    study_id: StudyId,
    who: PrincipalDep,
    session: SessionDep,
    settings: SettingsDep,
    tasks: TasksDep,
) -> StudyOut:
    row = owned_study(session, who, study_id)
    if not run_store.reopen_analysis(session, study_id):
        raise _conflict(f"the study is {row.state}; only a done or stopped study is re-analysed")
    session.commit()
    enqueue_analysis(tasks, settings, study_id)
    session.refresh(row)
    return study_out(session, row)


def _answer(session: Session, study_id: int) -> StudyOut | None:
    """A replayed request's study, or None when it was deleted since."""
    study = session.get(StudyRow, study_id)
    return study_out(session, study) if study is not None else None


def _create(
    tasks: TasksDep,
    settings: SettingsDep,
    owner: str,
    study: Study,
    session: SessionDep,
    response: Response,
    keyed: Keyed,
    design: DesignMatrix | None = None,
) -> StudyOut:
    """Check the owner's quotas, store and send the study (with its key, in one
    transaction) and answer it; a concurrent duplicate that committed first is replayed
    (``api/idempotent.py``). ``design``: the study's, when parsing built it already."""

    def create() -> StudyOut:
        sid = _submit(tasks, settings, owner, study, session, response, keyed, design)
        # Answered from a read-only connection after the commit: read in the request's
        # session it was a second write transaction, which on SQLite queued again behind
        # every writer (py-spy under load: half of a creation's wait for the lock).
        with reads.reading(settings) as conn:
            found = shown_study(conn, sid, None, whole=True)
            if found is None:  # deleted in the instant since its commit
                raise not_found("study")
            row, done = found
            return StudyOut.of(row, done.as_dict())

    return keyed.once(session, response, create, _answer)


def _submit(
    tasks: TasksDep,
    settings: SettingsDep,
    owner: str,
    study: Study,
    session: SessionDep,
    response: Response,
    keyed: Keyed,
    design: DesignMatrix | None = None,
) -> int:
    """Store and send; when the broker is down the study is stored and answered 202: beat's
    sweeper sends its runs once the broker is back (docs/service.md, Recovery)."""

    def within_quotas(s: Session, n_runs: int) -> None:
        quotas.check_new_runs(s, settings, owner, n_runs, new_study=True)

    def remember(s: Session, study_id: int) -> None:
        keyed.remember(s, settings, study_id, status.HTTP_201_CREATED)

    try:
        return submit_study(tasks, settings, owner, study, session=session,
                            before_write=within_quotas, before_commit=remember,
                            design=design)
    except BrokerUnavailable as err:
        response.status_code = status.HTTP_202_ACCEPTED
        if keyed.claim is not None:  # a replay answers what the first request was answered
            keyed.set_status(session, status.HTTP_202_ACCEPTED)
            session.commit()
        return err.study_id


def _conflict(message: str) -> HTTPException:
    return HTTPException(
        status.HTTP_409_CONFLICT, detail={"field": "state", "message": message, "hint": None}
    )
