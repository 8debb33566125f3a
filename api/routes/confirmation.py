"""Confirmation against measured data: an uploaded data set (runs near or at the optimum)
against the models' prediction intervals at its settings.

The models are fitted again from the study's stored runs by the analysis' own pipeline (the
same table and fit the worker stores), and each measured setting is checked by
:func:`solver.optimize.confirmation.confirm_table` (``demdoe confirm``'s check): the
prediction, its interval for the number of runs measured there, the measured mean, inside
or outside, the t test's p. Nothing is stored; nothing is computed here.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException, status
from pydantic import BaseModel, Field
from sqlalchemy import select

from api.access import not_found, owned_study
from api.deps import PrincipalDep, SessionDep
from api.params import MeasurementId, StudyId
from api.routing import AuthFirstRoute
from solver import pipeline
from solver.data.results import results_from_rows
from solver.optimize.confirmation import confirm_table
from solver.rsm.jsonable import json_safe
from solver.study import study_from_mapping
from solver.textfiles import csv_table
from store.results import results_table
from store.tables import Analysis, Measurement, Run

router = APIRouter(prefix="/studies/{study_id}", tags=["results"], route_class=AuthFirstRoute)


class ConfirmationOut(BaseModel):
    measurement_id: int
    filename: str
    runs_used: int = Field(description="the study's completed runs the models are fitted on")
    confidence: float
    points: list[dict[str, Any]] = Field(
        description="per measured setting: point, rows (the data set's run ids pooled), m, "
        "and per response value, pi_low, pi_high, measured_n, measured_mean, "
        "measured_std_dev, measured_pi_low, measured_pi_high (the interval for the runs "
        "measured), inside, difference, p_value, consistent; or error for a setting outside "
        "the factor box")


@router.get("/measurements/{measurement_id}/confirmation", response_model=ConfirmationOut,
            summary="A measured data set against the models' prediction intervals")
def get_confirmation(study_id: StudyId, measurement_id: MeasurementId, who: PrincipalDep,
                     session: SessionDep) -> ConfirmationOut:
    row = owned_study(session, who, study_id)
    m = session.get(Measurement, measurement_id)
    if m is None or m.study_id != study_id:
        raise not_found("measurement")
    fitted = session.scalar(select(Analysis.id).where(Analysis.study_id == study_id,
                                                      Analysis.status == "ok").limit(1))
    if fitted is None:
        raise HTTPException(
            status.HTTP_409_CONFLICT,
            detail={"field": "state", "message": f"the study is {row.state} and has no "
                    "analysis yet; its models are what the data are confirmed against",
                    "hint": "wait for the analysis"})
    study = study_from_mapping(row.document)
    runs = list(session.scalars(select(Run).where(Run.study_id == study_id,
                                                  Run.discrepancy_id.is_(None))))
    analysis = pipeline.analyze(study, results_table(study, runs))
    header, rows = csv_table(m.csv_text, "measurements")
    measured = results_from_rows(header, rows, study, source=m.filename)
    doc = json_safe(confirm_table(study, analysis.models(), measured))
    return ConfirmationOut(measurement_id=m.id, filename=m.filename,
                           runs_used=sum(r.state == "completed" for r in runs), **doc)
