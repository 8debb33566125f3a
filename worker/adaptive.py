"""The adaptive loop in the service: between batches, decide the next one or stop.

An adaptive study starts like any other, with the runs of its initial design. When the
last open run settles, the study goes to ``analysing`` and its analysis task is sent, as
for every study; that task calls :func:`next_step` first. If the loop wants more runs they
are added as the next block (:func:`store.adaptive.add_batch`), the study goes back to
``running`` and their tasks are sent: they are ordinary runs, claimed, retried and swept
like any other. Otherwise the analysis goes on, with the loop's verdict in the result.

Nothing about the loop lives outside the database: the decision is recomputed from the
stored runs (:func:`solver.adaptive.decide` is a pure function of them), so a service that
restarts between batches resumes where it was: a study left in ``analysing`` is re-sent by
the sweeper, runs queued without a message likewise.

The batch size is the number of free simulation slots: the workers' pool sizes (asked of
the workers themselves) minus the runs running now in the whole service; at least one.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
from celery import Celery
from sqlalchemy import func, select

from solver.adaptive import Decision, Observation, decide
from solver.adaptive.loop import actual_points
from solver.adaptive.report import adaptive_section, analysis_study
from solver.data.results import ResultsTable
from solver.design.coding import to_coded
from solver.study import Study
from solver.study.schema import DesignType
from store.adaptive import add_batch
from store.db import session_scope
from store.dispatch import enqueue_runs
from store.settings import Settings
from store.states import RunState, StudyState
from store.tables import Run
from store.tables import Study as StudyRow

log = logging.getLogger("demdoe.adaptive")

INSPECT_TIMEOUT_S = 1.0


def is_adaptive(study: Study) -> bool:
    return study.design.type is DesignType.adaptive


def observations(study: Study, table: ResultsTable) -> list[Observation]:
    """Completed runs as the loop sees them; a run's batch is its block - 1."""
    blocks = table.blocks if table.blocks is not None else np.ones(len(table.run_ids))
    out = []
    for i in range(len(table.run_ids)):
        values = {r.name: float(table.responses[r.name][i]) for r in study.responses}
        if any(np.isnan(v) for v in values.values()):
            continue
        out.append(Observation(tuple(float(v) for v in table.coded[i]), values,
                               int(blocks[i]) - 1))
    return out


def free_slots(app: Celery, settings: Settings) -> int:
    """Simulation slots not busy now: the pool sizes of the workers that consume the
    simulation queue (asked of the workers), minus the runs running in the service."""
    try:
        inspect = app.control.inspect(timeout=INSPECT_TIMEOUT_S)
        queues = inspect.active_queues() or {}
        stats = inspect.stats() or {}
    except Exception:  # no broker reply: one run at a time is always safe
        queues, stats = {}, {}
    slots = 0
    for name, consumed in queues.items():
        if not any(q.get("name") == settings.simulation_queue for q in consumed or []):
            continue
        pool = stats.get(name, {}).get("pool", {})
        slots += int(pool.get("max-concurrency", 0) or 0)
    with session_scope(settings.database_url, readonly=True) as session:
        busy = int(session.scalar(
            select(func.count()).select_from(Run).join(StudyRow, StudyRow.id == Run.study_id)
            .where(Run.state == RunState.running.value,
                   StudyRow.state == StudyState.running.value)) or 0)
    return max(1, slots - busy)


def next_step(app: Celery, settings: Settings, study_id: int, study: Study,
              table: ResultsTable, spent: int, document: dict[str, Any]) -> Decision | None:
    """Queue the next batch (returns ``None``) or return the loop's decision to stop."""
    decision = decide(study, observations(study, table), spent=spent,
                      free=free_slots(app, settings))
    if decision.action == "stop":
        log.info("adaptive study %s stops: %s", study_id, decision.message)
        return decision
    actual = actual_points(study, decision.points)
    names = [f.name for f in study.factors]
    points = []
    for a in actual:
        coded = to_coded(np.array([a[n] for n in names]), study.factors)
        points.append((a, dict(zip(names, (float(v) for v in coded), strict=True))))
    with session_scope(settings.database_url) as session:
        added = add_batch(session, study_id, points)
        nonce = session.scalar(select(StudyRow.task_nonce).where(StudyRow.id == study_id))
    if added:
        enqueue_runs(app, settings, study_id, added, document, nonce=nonce)
        log.info("adaptive study %s: %d run(s) queued (%s)", study_id, len(added),
                 decision.message)
    return None


def final_inputs(study: Study, table: ResultsTable, spent: int,
                 decision: Decision | None = None
                 ) -> tuple[Study, ResultsTable, dict[str, Any]]:
    """What the final analysis of an adaptive study fits: all runs, one block (the
    batches are not blocks of an experiment, just the order the loop asked for them), the
    quadratic model, and the loop's verdict for the result's ``adaptive`` section."""
    if decision is None:
        decision = decide(study, observations(study, table), spent=spent, free=1)
    flat = ResultsTable(table.run_ids, table.actual, table.coded, table.responses, None,
                        table.source, list(table.notes))
    return analysis_study(study), flat, adaptive_section(study, decision, len(table.run_ids))
