"""The tasks: one simulation per run, and the analysis of a finished study.

A delivery first claims its run in the database; everything after depends on holding that
claim, so a duplicate or late delivery does nothing, and a redelivery after the worker died
runs the point again under a new claim and writes the result once.
"""

from __future__ import annotations

import logging
import uuid
from pathlib import Path
from typing import Any

from celery import Celery, Task
from celery.exceptions import SoftTimeLimitExceeded
from sqlalchemy import select
from sqlalchemy.exc import OperationalError

from solver import pipeline
from solver.backends import get_backend
from solver.data.results import ResultsTable
from solver.errors import DemdoeError
from solver.study import Study, study_from_mapping
from store import runs as run_store
from store.db import session_scope
from store.dispatch import ANALYSE_TASK, SIMULATE_TASK, enqueue_analysis, time_limits
from store.rundirs import REPORT_FILE, run_dir, study_dir
from store.settings import Settings
from store.states import StudyState
from store.tables import Analysis, Run
from store.tables import Study as StudyRow
from worker import procgroup
from worker.analysis import json_safe, results_table

log = logging.getLogger("demdoe.worker")


def register(app: Celery, settings: Settings) -> None:
    url = settings.database_url

    @app.task(
        bind=True,
        name=SIMULATE_TASK,
        acks_late=True,
        reject_on_worker_lost=True,
        max_retries=None,
        autoretry_for=(OperationalError,),
        retry_backoff=True,
        retry_backoff_max=300,
    )
    def simulate_run(self: Task, run_id: int) -> str:
        return _simulate(self, app, settings, url, run_id)

    @app.task(
        bind=True,
        name=ANALYSE_TASK,
        acks_late=True,
        reject_on_worker_lost=True,
        autoretry_for=(OperationalError,),
        retry_backoff=True,
        max_retries=5,
    )
    def analyse_study(self: Task, study_id: int) -> str:
        return analyse(url, settings.runs_root, study_id)


def _simulate(task: Task, app: Celery, settings: Settings, url: str, run_id: int) -> str:
    token = uuid.uuid4().hex
    with session_scope(url) as session:
        claim = run_store.claim(session, run_id, token=token, worker=str(task.request.hostname))
    if claim is None:
        return "skipped"
    directory = run_dir(settings.runs_root, claim.study_id, claim.run_no)

    def should_stop() -> bool:
        with session_scope(url, readonly=True) as s:
            return run_store.cancel_wanted(s, claim.run_id)

    run_limit = settings.max_time_limit_s
    try:
        backend = get_backend(study_from_mapping(claim.document))
        run_limit, _, _ = time_limits(settings, claim.document)

        def job(d: Any) -> dict[str, float]:
            return backend.run(dict(claim.factors), d, None)

        outcome = procgroup.execute(
            job,
            directory,
            time_limit_s=run_limit,
            should_stop=should_stop,
            poll_s=settings.cancel_poll_s,
        )
    except DemdoeError as err:  # the stored document no longer builds a backend
        outcome = procgroup.Outcome("error", 0.0, message=err.one_line(), retryable=False)
    except SoftTimeLimitExceeded:
        outcome = procgroup.Outcome(
            "timeout", run_limit, message="Celery soft time limit reached; the run was stopped"
        )
    with session_scope(url) as session:
        if outcome.kind == "ok":
            assert outcome.result is not None
            settled = run_store.complete(session, claim, outcome.result, outcome.duration_s)
        elif outcome.kind == "cancelled":
            settled = run_store.cancelled(session, claim, outcome.duration_s)
        else:
            final = not outcome.retryable or claim.attempt > settings.max_retries
            settled = run_store.fail(
                session,
                claim,
                reason=outcome.message,
                log_tail=outcome.log_tail,
                final=final,
                duration_s=outcome.duration_s,
                max_failure_rate=settings.max_failure_rate,
                min_failures_to_stop=settings.min_failures_to_stop,
            )
    if settled is run_store.Settled.analyse:
        enqueue_analysis(app, settings, claim.study_id)
    if outcome.kind in ("error", "crashed", "timeout") and settled is run_store.Settled.open:
        final = not outcome.retryable or claim.attempt > settings.max_retries
        if not final:
            countdown = settings.retry_backoff_s * 2 ** (claim.attempt - 1)
            raise task.retry(countdown=countdown, max_retries=None)
    log.info("run %s of study %s: %s (%s)", claim.run_no, claim.study_id, outcome.kind, settled)
    return f"{outcome.kind}:{settled.value}"


def _analyse_and_report(study: Study, table: ResultsTable, report: Path) -> dict[str, Any]:
    """``analyze_and_optimize``'s JSON contract, plus the HTML report from the same fit.

    The steps are those of :func:`solver.pipeline.analyze_and_optimize`, taken one by one to
    keep the fitted models for the report's plots. A report that fails is logged and
    skipped: the analysis itself is what the study is for.
    """
    analysis = pipeline.analyze(study, table)
    optimum = pipeline.optimize(study, table, analysis)
    doc = {**pipeline.analysis_document(study, analysis), **optimum}
    try:
        pipeline.write_report(report, study, table, analysis, doc, optimum)
    except Exception:
        log.exception("the HTML report of %s failed", report.parent.name)
    return doc


def analyse(url: str, runs_root: Path, study_id: int) -> str:
    """Analyse and optimise with the completed runs; the result (or the error) is stored.

    Only a study in ``analysing`` is analysed, and only once per entry into that state, so
    a re-sent analysis message (the sweeper's) cannot add a second result.
    """
    with session_scope(url) as session:
        row = session.get(StudyRow, study_id)
        if row is None:
            return "missing"
        if row.state != StudyState.analysing.value:  # a duplicate of a finished analysis
            return "skipped"
        document = row.document
        runs = list(session.scalars(select(Run).where(Run.study_id == study_id)))
        session.expunge_all()
    study = study_from_mapping(document)
    report_path = study_dir(runs_root, study_id) / REPORT_FILE
    used = sum(1 for r in runs if r.state == "completed")
    result: dict[str, Any] | None = None
    error: dict[str, Any] | None = None
    try:
        table = results_table(study, runs)
        result = json_safe(_analyse_and_report(study, table, report_path))
    except DemdoeError as err:
        error = {"type": type(err).__name__, **err.as_dict()}
    except Exception as err:  # a bug in the analysis must not leave the study hanging
        log.exception("analysis of study %s failed", study_id)
        error = {"type": type(err).__name__, "field": None, "message": str(err), "hint": None}
    with session_scope(url) as session:
        # Only the delivery that moves the study to ``done`` stores its result: two
        # deliveries (a re-sent message) may both compute, one analysis is kept.
        if not run_store.finish_analysis(session, study_id, ok=error is None):
            return "skipped"
        session.add(
            Analysis(
                study_id=study_id,
                status="ok" if error is None else "error",
                runs_used=used,
                result=result,
                error=error,
            )
        )
    return "ok" if error is None else "error"
