"""The discrepancy investigation task: the CLI's ``demdoe discrepancy`` on stored input,
its simulations ordinary runs of the study.

Each delivery replays the whole workflow on the investigation's runs stored so far
(:class:`solver.discrepancy.replay.Replay`). When the workflow needs a simulation that is
not stored, the replay stops with the batch it lacks; the batch is queued as runs of the
study tagged with the investigation (``runs.discrepancy_id``, ``point_type``
``discrepancy``, ``block`` the batch's number, ``variant`` the effects and seed), the
investigation waits, and the task ends. Those runs are claimed, leased, retried and swept
like any run, on the study's own backend; the last of them to settle queues the
investigation again (store/runs.py), whose next replay gets one batch further. Nothing
lives in a worker between batches: a worker killed mid-investigation loses at most the
run it held, which the lease gives back.

The request was validated by the API before it was stored (the same checks the workflow
makes first), so what fails here is a simulation or a bug; either is stored as the
investigation's error, never left ``running``. The result goes in the database, and the
HTML section to ``discrepancy.html`` in the study's directory.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
from celery import Celery, Task
from sqlalchemy import select
from sqlalchemy.exc import OperationalError

from solver.design.coding import to_coded
from solver.discrepancy import Options, investigate, measured_from_text
from solver.discrepancy.replay import Pending, Point, Replay
from solver.discrepancy.simulators import effect_simulator
from solver.errors import DemdoeError
from solver.report.discrepancy_section import discrepancy_report_html
from solver.study import Study, study_from_mapping
from store import discrepancies
from store.db import session_scope
from store.dispatch import enqueue_runs
from store.rundirs import REPORT_FILE, study_dir
from store.settings import Settings
from store.states import RunState, StudyState
from store.tables import Run
from store.tables import Study as StudyRow
from worker.analysis import json_safe, results_table

log = logging.getLogger("demdoe.worker")
REPORT = "discrepancy.html"


def options_from_request(request: dict[str, Any]) -> Options:
    """The workflow's options from a stored request (keys as the REST body's)."""
    # a request stored before ``calibration`` existed was started with Brent's search: its
    # replays must go on asking for the same runs
    return Options(effects=request.get("effects"), seeds=int(request.get("seeds", 2)),
                   holdout=request.get("holdout"), noise=request.get("noise"),
                   calibration=request.get("calibration", "brent"))


def register(app: Celery, settings: Settings) -> None:
    @app.task(bind=True, shared=False, name=discrepancies.DISCREPANCY_TASK, acks_late=True,
              reject_on_worker_lost=True, autoretry_for=(OperationalError,),
              retry_backoff=True, max_retries=5)
    def investigate_discrepancy(self: Task, discrepancy_id: int) -> str:
        return run(app, settings, discrepancy_id)


def replay_of(study: Study, stored: list[discrepancies.StoredRun]
              ) -> tuple[Replay, set[Point]]:
    """The stored runs as the replay's simulator, and the points whose runs are open."""
    names = [f.name for f in study.factors]
    done: dict[Point, dict[str, float]] = {}
    failed: dict[Point, str] = {}
    open_points: set[Point] = set()
    for r in stored:
        point = Point.of([r.factors[n] for n in names], r.variant.get("effects") or {},
                         int(r.variant.get("seed", 0)))
        if r.state == RunState.completed.value and r.result is not None:
            done[point] = r.result
        elif r.state in (RunState.abandoned.value, RunState.cancelled.value):
            failed[point] = r.reason or r.state
        else:
            open_points.add(point)
    failed = {p: why for p, why in failed.items() if p not in done and p not in open_points}
    return Replay(effect_simulator(study), done, failed), open_points


def run(app: Celery, settings: Settings, discrepancy_id: int) -> str:
    url, runs_root = settings.database_url, settings.runs_root
    with session_scope(url) as session:
        row = discrepancies.claim(session, discrepancy_id)
        if row is None:
            return "skipped"
        request, study_id = dict(row.request), row.study_id
        study_row = session.get(StudyRow, study_id)
        document = study_row.document if study_row is not None else None
        stored = discrepancies.stored_runs(session, discrepancy_id)
    result: dict[str, Any] | None = None
    error: dict[str, Any] | None = None
    try:
        if document is None:
            raise DemdoeError("the study is gone", field="study")
        study = study_from_mapping(document)
        measured = measured_from_text(str(request["measured"]), study)
        replay, open_points = replay_of(study, stored)
        try:
            doc = investigate(study, measured, replay, options_from_request(request))
        except Pending as pending:
            new = [p for p in pending.points if p not in open_points]
            return queue_batch(app, settings, discrepancy_id, study, new)
        doc["runs"] = len(stored)  # the runs it took (simulations: what it asked for)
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


def queue_batch(app: Celery, settings: Settings, discrepancy_id: int, study: Study,
                points: list[Point]) -> str:
    """The replay's missing simulations as the investigation's next runs, then sent."""
    names = [f.name for f in study.factors]
    rows = []
    for p in points:
        coded = to_coded(np.array([p.settings]), study.factors)[0]
        rows.append((dict(zip(names, p.settings, strict=True)),
                     {n: float(c) for n, c in zip(names, coded, strict=True)}, p.variant()))
    with session_scope(settings.database_url) as session:
        added = discrepancies.add_runs(session, discrepancy_id, rows,
                                       max_queued=settings.max_queued_runs)
    if added is None:  # another delivery holds it, or the study was cancelled
        return "skipped"
    if added.runs:
        enqueue_runs(app, settings, added.study_id, added.runs, added.document,
                     nonce=added.nonce)
    if added.resend:
        discrepancies.enqueue(app, settings, discrepancy_id)
    if points and not added.runs:
        log.info("discrepancy %s: %d run(s) wait for the owner's queue quota",
                 discrepancy_id, len(points))
        return "quota"
    log.info("discrepancy %s: %d run(s) queued", discrepancy_id, len(added.runs))
    return f"waiting:{len(added.runs)}"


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
        runs = list(session.scalars(select(Run).where(Run.study_id == study_id,
                                                      Run.discrepancy_id.is_(None))))
        session.expunge_all()
    try:
        study = study_from_mapping(document)
        _analyse_and_report(study, results_table(study, runs),
                            study_dir(runs_root, study_id) / REPORT_FILE, result)
    except DemdoeError:  # an analysis that fails has no report to add to
        log.info("study %s has no report to add the discrepancy to", study_id)
