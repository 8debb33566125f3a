"""Analysis and optimum (the CLI's JSON contract), the HTML report, measured data."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, File, Request, Response, UploadFile, status
from fastapi.responses import HTMLResponse
from sqlalchemy import select
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from api.access import not_found, owned_study
from api.deps import PrincipalDep, SessionDep, SettingsDep
from api.idempotent import IdempotencyHeader, Keyed
from api.params import StudyId
from api.routing import AuthFirstRoute
from api.schemas import AnalysisOut, MeasurementOut
from solver.data.results import ResultsTable, results_from_rows
from solver.errors import InputError
from solver.study import study_from_mapping
from solver.textfiles import csv_table, decode_text
from store.idempotency import content_digest
from store.keys import Principal
from store.rundirs import REPORT_FILE, study_dir
from store.settings import Settings
from store.tables import Analysis, Measurement

router = APIRouter(prefix="/studies/{study_id}", tags=["results"], route_class=AuthFirstRoute)


@router.get("/analysis", response_model=AnalysisOut, summary="The latest analysis and optimum")
def get_analysis(study_id: StudyId, who: PrincipalDep, session: SessionDep) -> AnalysisOut:
    owned_study(session, who, study_id)
    row = session.scalar(
        select(Analysis)
        .where(Analysis.study_id == study_id)
        .order_by(Analysis.id.desc())
        .limit(1)
    )
    if row is None:
        raise not_found("analysis")
    return AnalysisOut(
        id=row.id,
        status=row.status,
        runs_used=row.runs_used,
        created_at=row.created_at,
        result=row.result,
        error=row.error,
    )


@router.get("/report.html", response_class=HTMLResponse, summary="The HTML report")
def get_report(
    study_id: StudyId, who: PrincipalDep, session: SessionDep, settings: SettingsDep
) -> HTMLResponse:
    owned_study(session, who, study_id)
    path = study_dir(settings.runs_root, study_id) / REPORT_FILE
    if not path.is_file():
        raise not_found("report")
    return HTMLResponse(path.read_text(encoding="utf-8"))


@router.post(
    "/measurements",
    status_code=status.HTTP_201_CREATED,
    response_model=MeasurementOut,
    summary="Upload field measurements (CSV: factor and response columns, as results)",
)
async def upload_measurements(
    study_id: StudyId,
    request: Request,
    who: PrincipalDep,
    session: SessionDep,
    settings: SettingsDep,
    response: Response,
    file: Annotated[UploadFile | None, File(description="the CSV")] = None,
    idempotency_key: IdempotencyHeader = None,
) -> MeasurementOut:
    """The body is read here; checking and storing it (database and CSV parsing) run in the
    thread pool, so one upload never stalls the event loop that serves every other request."""
    if file is not None:
        data, filename = await file.read(), file.filename or "measurements.csv"
    elif request.headers.get("content-type", "").startswith("text/csv"):
        data, filename = await request.body(), "measurements.csv"
    else:
        data, filename = None, ""
    # The request, for its key: the file's name and a digest of its bytes (the multipart
    # framing differs from one send to the next).
    keyed = Keyed.of(who.owner, idempotency_key, "measurement",
                     f"/studies/{study_id}/measurements",
                     {"filename": filename,
                      "sha256": None if data is None else content_digest(data)})
    return await run_in_threadpool(_store_measurement, session, settings, response, who,
                                   study_id, data, filename, keyed)


def _store_measurement(
    session: Session, settings: Settings, response: Response, who: Principal, study_id: int,
    data: bytes | None, filename: str, keyed: Keyed,
) -> MeasurementOut:
    if (done := keyed.replay(session, response, _answer)) is not None:
        return done
    row = owned_study(session, who, study_id)
    if data is None:
        raise InputError(
            "send the CSV as multipart form field 'file' or as a text/csv body",
            field="measurements",
        )
    text = decode_text(data, "measurements")
    header, rows = csv_table(text, "measurements")
    study = study_from_mapping(row.document)
    try:
        table = results_from_rows(header, rows, study, source=filename)
    except InputError as err:
        field = (err.field or "results").replace("results", "measurements", 1)
        raise InputError(err.message, field=field, hint=err.hint) from None

    def create() -> MeasurementOut:
        m = Measurement(
            study_id=study_id,
            filename=filename[:255],
            csv_text=text,
            n_rows=len(rows),
            summary=_summary(table),
        )
        session.add(m)
        session.flush()
        keyed.remember(session, settings, m.id, status.HTTP_201_CREATED)
        return _measurement_out(m)

    return keyed.once(session, response, create, _answer)


def _measurement_out(m: Measurement) -> MeasurementOut:
    return MeasurementOut(
        id=m.id, filename=m.filename, n_rows=m.n_rows, summary=m.summary, uploaded_at=m.uploaded_at
    )


def _answer(session: Session, measurement_id: int) -> MeasurementOut | None:
    """A replayed upload's data set, or None when it was deleted (with its study) since."""
    m = session.get(Measurement, measurement_id)
    return _measurement_out(m) if m is not None else None


@router.get("/measurements", response_model=list[MeasurementOut], summary="Measured data sets")
def list_measurements(
    study_id: StudyId, who: PrincipalDep, session: SessionDep
) -> list[MeasurementOut]:
    owned_study(session, who, study_id)
    rows = session.scalars(
        select(Measurement).where(Measurement.study_id == study_id).order_by(Measurement.id)
    )
    return [_measurement_out(m) for m in rows]


def _summary(table: ResultsTable) -> dict[str, Any]:
    """Per response: how many rows have a value, and their mean (for a quick look)."""
    out: dict[str, Any] = {}
    for name, values in table.responses.items():
        seen = values[~np.isnan(values)]
        out[name] = {"n": int(seen.size), "mean": float(seen.mean()) if seen.size else None}
    return out
