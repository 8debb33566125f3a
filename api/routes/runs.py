"""Runs of a study: factors, state, attempts, timing, failure and log tail, result, files."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, status
from fastapi.responses import StreamingResponse
from sqlalchemy import Connection, select

from api import quotas, reads
from api.access import not_found, owned_study
from api.deps import PrincipalDep, SessionDep, SettingsDep, TasksDep
from api.params import RunNo, StudyId
from api.routing import AuthFirstRoute
from api.schemas import RunOut
from store import discrepancies
from store import runs as run_store
from store.dispatch import enqueue_analysis, enqueue_runs, revoke_runs
from store.rundirs import files_dir, zip_members, zip_stream
from store.tables import Run

router = APIRouter(prefix="/studies/{study_id}/runs", tags=["runs"], route_class=AuthFirstRoute)


def _run(session: SessionDep, study_id: int, run_no: int) -> Run:
    run = session.scalar(select(Run).where(Run.study_id == study_id, Run.run_no == run_no))
    if run is None:
        raise not_found("run")
    return run


@router.get("", response_model=list[RunOut], summary="All runs of a study, in run order")
async def list_runs(study_id: StudyId, who: PrincipalDep, settings: SettingsDep) -> list[RunOut]:
    def runs(conn: Connection) -> list[RunOut]:
        rows = run_store.shown_runs(conn, study_id, None if who.is_admin else who.owner)
        if rows is None:
            raise not_found("study")
        return [RunOut.of(r) for r in rows]

    return await reads.read(settings, runs)


@router.get("/{run_no}", response_model=RunOut, summary="One run")
def get_run(study_id: StudyId, run_no: RunNo, who: PrincipalDep, session: SessionDep) -> RunOut:
    owned_study(session, who, study_id)
    return RunOut.of(_run(session, study_id, run_no))


@router.post("/{run_no}/cancel", response_model=RunOut, summary="Cancel one run")
def cancel_run(
    study_id: StudyId,
    run_no: RunNo,
    who: PrincipalDep,
    session: SessionDep,
    settings: SettingsDep,
    tasks: TasksDep,
) -> RunOut:
    nonce = owned_study(session, who, study_id).task_nonce
    discrepancy_id = _run(session, study_id, run_no).discrepancy_id
    settled = run_store.cancel_run(session, study_id, run_no)
    if settled is None:
        raise HTTPException(
            status.HTTP_409_CONFLICT,
            detail={"field": "state", "message": "the run has already finished", "hint": None},
        )
    session.commit()
    revoke_runs(tasks, settings, study_id, [run_no], nonce=nonce)
    if settled is run_store.Settled.analyse:
        enqueue_analysis(tasks, settings, study_id)
    if settled is run_store.Settled.investigate and discrepancy_id is not None:
        discrepancies.enqueue(tasks, settings, discrepancy_id)
    session.expire_all()
    return RunOut.of(_run(session, study_id, run_no))


@router.post(
    "/{run_no}/retry",
    status_code=status.HTTP_202_ACCEPTED,
    response_model=RunOut,
    summary="Queue a failed or abandoned run again (its cause was fixed by hand)",
)
def retry_run(
    study_id: StudyId,
    run_no: RunNo,
    who: PrincipalDep,
    session: SessionDep,
    settings: SettingsDep,
    tasks: TasksDep,
) -> RunOut:
    """The study reopens if it had finished, and is analysed again when the run ends.

    The task is sent after the commit, so a worker never gets a run still marked failed; a
    crash in between leaves the run queued without a message, which beat's sweeper re-sends.
    """
    owned_study(session, who, study_id)
    _run(session, study_id, run_no)
    quotas.check_new_runs(session, settings, who.owner, 1, new_study=False)
    try:
        requeued = run_store.retry_run(session, study_id, run_no)
    except run_store.RetryRefused as err:
        raise HTTPException(
            status.HTTP_409_CONFLICT,
            detail={
                "field": "state",
                "message": str(err),
                "hint": "only a failed or abandoned run of a study not cancelled is retried",
            },
        ) from None
    if requeued is None:
        raise not_found("run")
    session.commit()
    enqueue_runs(
        tasks, settings, study_id, [(requeued.run_id, requeued.run_no)], requeued.document,
        nonce=requeued.nonce,
    )
    session.expire_all()
    return RunOut.of(_run(session, study_id, run_no))


@router.get(
    "/{run_no}/files.zip",
    response_class=StreamingResponse,
    summary="The run's directory (deck, logs, result) as a zip",
)
def run_files(
    study_id: StudyId, run_no: RunNo, who: PrincipalDep, session: SessionDep, settings: SettingsDep
) -> StreamingResponse:
    owned_study(session, who, study_id)
    _run(session, study_id, run_no)
    # The latest attempt's files (the one that completed, for a completed run); the earlier
    # attempts' directories stay on the server (store/rundirs.py).
    directory = files_dir(settings.runs_root, study_id, run_no)
    if directory is None:
        raise not_found("run directory")
    size = sum(p.stat().st_size for p in zip_members(directory))
    if size > settings.max_zip_bytes:
        raise HTTPException(
            status.HTTP_413_CONTENT_TOO_LARGE,
            detail={
                "field": "files.zip",
                "message": f"the run directory holds {size} bytes, more than the "
                f"{settings.max_zip_bytes} a zip is sent for",
                "hint": "DEMDOE_MAX_ZIP_BYTES sets the cap; or fetch the files on the server",
            },
        )
    name = f"study-{study_id}-run-{run_no}"
    return StreamingResponse(
        zip_stream(directory, name),
        media_type="application/zip",
        headers={"Content-Disposition": f'attachment; filename="{name}.zip"'},
    )
