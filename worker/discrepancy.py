"""The discrepancy investigation task: the CLI's ``demdoe discrepancy`` on stored input.

The request was validated by the API before it was stored (the same checks the workflow
makes first), so what fails here is the simulator or a bug; either is stored as the
investigation's error, never left ``running``. The result goes in the database, and the
HTML section to ``discrepancy.html`` in the study's directory.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from celery import Celery, Task
from sqlalchemy import select
from sqlalchemy.exc import OperationalError

from solver.discrepancy import Options, investigate, measured_from_text
from solver.discrepancy.simulators import effect_simulator
from solver.errors import DemdoeError
from solver.report.discrepancy_section import discrepancy_report_html
from solver.study import study_from_mapping
from store import discrepancies
from store.db import session_scope
from store.rundirs import REPORT_FILE, study_dir
from store.settings import Settings
from store.states import StudyState
from store.tables import Run
from store.tables import Study as StudyRow
from worker.analysis import json_safe, results_table

log = logging.getLogger("demdoe.worker")
REPORT = "discrepancy.html"


def options_from_request(request: dict[str, Any]) -> Options:
    """The workflow's options from a stored request (keys as the REST body's)."""
    return Options(effects=request.get("effects"), seeds=int(request.get("seeds", 2)),
                   holdout=request.get("holdout"), noise=request.get("noise"))


def register(app: Celery, settings: Settings) -> None:
    @app.task(bind=True, name=discrepancies.DISCREPANCY_TASK, acks_late=True,
              reject_on_worker_lost=True, autoretry_for=(OperationalError,),
              retry_backoff=True, max_retries=5)
    def investigate_discrepancy(self: Task, discrepancy_id: int) -> str:
        return run(settings.database_url, settings.runs_root, discrepancy_id)


def run(url: str, runs_root: Path, discrepancy_id: int) -> str:
    with session_scope(url) as session:
        row = discrepancies.claim(session, discrepancy_id)
        if row is None:
            return "skipped"
        request, study_id = dict(row.request), row.study_id
        study_row = session.get(StudyRow, study_id)
        document = study_row.document if study_row is not None else None
    result: dict[str, Any] | None = None
    error: dict[str, Any] | None = None
    try:
        if document is None:
            raise DemdoeError("the study is gone", field="study")
        study = study_from_mapping(document)
        measured = measured_from_text(str(request["measured"]), study)
        doc = investigate(study, measured, effect_simulator(study),
                          options_from_request(request))
        result = json_safe(doc)
        out = study_dir(runs_root, study_id)
        out.mkdir(parents=True, exist_ok=True)
        (out / REPORT).write_text(discrepancy_report_html(study, doc), encoding="utf-8")
    except DemdoeError as err:
        error = {"type": type(err).__name__, **err.as_dict()}
    except Exception as err:  # a bug must not leave the investigation running
        log.exception("discrepancy %s failed", discrepancy_id)
        error = {"type": type(err).__name__, "field": None, "message": str(err), "hint": None}
    with session_scope(url) as session:
        if not discrepancies.finish(session, discrepancy_id, result=result, error=error):
            return "skipped"
    if result is not None:
        add_to_study_report(url, runs_root, study_id, result)
    return "ok" if error is None else "error"


def add_to_study_report(url: str, runs_root: Path, study_id: int,
                        result: dict[str, Any]) -> None:
    """Render the study's report again with the discrepancy section, when the study has
    been analysed (the analysis task adds the latest investigation from then on)."""
    from worker.tasks import _analyse_and_report  # the analysis task's own report path

    with session_scope(url, readonly=True) as session:
        row = session.get(StudyRow, study_id)
        if row is None or row.state != StudyState.done.value:
            return
        document = row.document
        runs = list(session.scalars(select(Run).where(Run.study_id == study_id)))
        session.expunge_all()
    try:
        study = study_from_mapping(document)
        _analyse_and_report(study, results_table(study, runs),
                            study_dir(runs_root, study_id) / REPORT_FILE, result)
    except DemdoeError:  # an analysis that fails has no report to add to
        log.info("study %s has no report to add the discrepancy to", study_id)
