"""The tasks: one simulation per run, and the analysis of a finished study.

A delivery first claims its run in the database; everything after depends on holding that
claim, so a duplicate or late delivery does nothing, and a redelivery after the worker died
runs the point again under a new claim and writes the result once.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from pathlib import Path
from typing import Any

from celery import Celery, Task
from celery.exceptions import SoftTimeLimitExceeded, TimeLimitExceeded
from celery.signals import celeryd_init, task_failure
from celery.worker.request import Request
from sqlalchemy import select
from sqlalchemy.exc import DBAPIError, OperationalError, SQLAlchemyError
from sqlalchemy.orm import Session

from solver import pipeline
from solver.data.results import ResultsTable
from solver.discrepancy.variant import point_backend
from solver.errors import DemdoeError
from solver.study import Study, study_from_mapping
from store import analyses, discrepancies
from store import runs as run_store
from store.db import session_scope
from store.dispatch import ANALYSE_TASK, SIMULATE_TASK, enqueue_analysis, time_limits
from store.leases import holder_token
from store.rundirs import REPORT_FILE, attempt_dir, run_dir, study_dir
from store.settings import Settings
from store.states import StudyState
from store.tables import Analysis, Run
from store.tables import Study as StudyRow
from worker import adaptive, procgroup, slurm
from worker.analysis import json_safe, results_table
from worker.holder import Holder, renewing
from worker.lost import releasing_request

log = logging.getLogger("demdoe.worker")

CLAIM_RETRIES = 10  # deliveries retried when the claim meets a database outage
_NODE = [""]  # this worker's node name, set when the worker starts


def _remember_node(sender: Any = None, **_: Any) -> None:
    """The worker's node name (``--hostname``), the one its claims record."""
    _NODE[0] = str(sender)


def register(app: Celery, settings: Settings) -> None:
    url = settings.database_url
    # with Slurm, time spent pending in the cluster's queue must not count as the run's
    base = slurm.watcher_request(settings) if slurm.SlurmSettings().enabled else Request

    # shared=False on every task: Celery's default (shared) registers each decorated task on
    # every app finalized later in the process, the first one's winning by name, so a second
    # app (another settings' worker app, as in the tests) would run the first app's task,
    # bound to the first app's settings and database
    @app.task(
        bind=True,
        shared=False,
        name=SIMULATE_TASK,
        Request=releasing_request(base, lambda run_id, prefix: _release_run(
            app, settings, run_id, prefix)),
        acks_late=True,
        reject_on_worker_lost=True,
        max_retries=CLAIM_RETRIES,  # a claim that meets a database outage; not the run
        autoretry_for=(OperationalError,),
        retry_backoff=True,
        retry_backoff_max=300,
    )
    def simulate_run(self: Task, run_id: int) -> str:
        return _simulate(self, app, settings, url, run_id)

    def on_hard_limit(sender: Any = None, exception: Any = None, args: Any = None,
                      **_: Any) -> None:
        if (
            getattr(sender, "name", None) == SIMULATE_TASK
            and isinstance(exception, TimeLimitExceeded)
            and args
        ):
            _abandon_after_hard_limit(app, settings, int(args[0]), exception, _NODE[0])

    # Celery's hard time limit kills the pool process and acknowledges the message; the
    # main process gets this signal, and ends the run (nothing else would). Filtered by
    # name: the task object here may be a proxy of the one the signal is sent with.
    task_failure.connect(on_hard_limit, weak=False)
    celeryd_init.connect(_remember_node, weak=False)

    @app.task(
        bind=True,
        shared=False,
        name=ANALYSE_TASK,
        Request=releasing_request(Request, lambda study_id, prefix: _release_analysis(
            app, settings, study_id, prefix)),
        acks_late=True,
        reject_on_worker_lost=True,
        autoretry_for=(OperationalError,),
        retry_backoff=True,
        max_retries=5,
    )
    def analyse_study(self: Task, study_id: int) -> str:
        return analyse(url, settings.runs_root, study_id, app=app, settings=settings,
                       node=str(self.request.hostname))

    from worker import discrepancy

    discrepancy.register(app, settings)


def _simulate(task: Task, app: Celery, settings: Settings, url: str, run_id: int) -> str:
    token = holder_token(str(task.request.hostname), os.getpid())
    slurm_cfg = slurm.SlurmSettings()
    with session_scope(url) as session:
        claim = run_store.claim(
            session, run_id, token=token, worker=str(task.request.hostname),
            lease_s=settings.lease_s,
        )
    if claim is None:  # finished, not wanted, or held by a live holder (a duplicate)
        return "skipped"
    # A directory of this claim's own: an earlier attempt, killed or superseded, may still
    # be writing into its own (store/rundirs.py).
    directory = attempt_dir(settings.runs_root, claim.study_id, claim.run_no, claim.tries)
    should_stop = Holder(settings, claim)

    run_limit = settings.max_time_limit_s
    try:
        # a discrepancy investigation's run: the study's effect simulator, effects and seed
        backend = point_backend(study_from_mapping(claim.document), claim.variant)
        run_limit, _, _ = time_limits(settings, claim.document)

        def job(d: Any) -> dict[str, float]:
            return backend.run(dict(claim.factors), d, None)

        if slurm_cfg.enabled:  # the run is an sbatch job; this task submits and watches
            # a dead attempt's job would compute beside this one's (worker/slurm.py)
            slurm.cancel_stale_jobs(directory.parent, below=claim.tries)
            outcome = slurm.execute(
                claim.document,
                dict(claim.factors),
                directory,
                cores=slurm.backend_cores(backend, dict(claim.factors)),
                time_limit_s=run_limit,
                should_stop=should_stop,
                name=f"demdoe-{claim.study_id}-{claim.run_no}",
                cfg=slurm_cfg,
                on_state=lambda state, reason: _scheduler_state(settings, claim, state, reason),
                variant=claim.variant,
            )
        else:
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
    if should_stop.lost:  # another delivery holds the run now; it writes the result
        log.warning("run %s of study %s: claim lost to another delivery; stopped",
                    claim.run_no, claim.study_id)
        return "superseded"
    outcome = _refuse_non_finite(outcome)
    try:
        settled = _record(settings, claim, outcome)
    except OperationalError:  # every try failed: the lease runs out, the sweeper re-queues
        log.exception("run %s of study %s: outcome not stored", claim.run_no, claim.study_id)
        return "unrecorded"
    if settled is run_store.Settled.analyse:
        enqueue_analysis(app, settings, claim.study_id)
    if settled is run_store.Settled.investigate and claim.discrepancy_id is not None:
        discrepancies.enqueue(app, settings, claim.discrepancy_id)
    if outcome.kind in ("error", "crashed", "timeout") and settled is run_store.Settled.open:
        final = not outcome.retryable or claim.attempt > settings.max_retries
        if not final:
            countdown = settings.retry_backoff_s * 2 ** (claim.attempt - 1)
            raise task.retry(countdown=countdown, max_retries=None)
    log.info("run %s of study %s: %s (%s)", claim.run_no, claim.study_id, outcome.kind, settled)
    return f"{outcome.kind}:{settled.value}"


def _scheduler_state(settings: Settings, claim: run_store.Claim, state: str,
                     reason: str | None) -> None:
    """Store the Slurm job's state on the run (shown queued while the job is pending).

    Best effort: a database that does not answer loses only this display; the run goes on
    and the next change is stored."""
    try:
        with session_scope(settings.database_url) as session:
            run_store.scheduler_update(session, claim, state, reason)
    except OperationalError as err:
        log.warning("run %s: Slurm state %s not stored (%s)", claim.run_no, state,
                    type(err).__name__)
    log.info("run %s of study %s: Slurm job %s%s", claim.run_no, claim.study_id, state,
             f" ({reason})" if reason else "")


def _abandon_after_hard_limit(
    app: Celery, settings: Settings, run_id: int, exc: TimeLimitExceeded, node: str
) -> None:
    reason = (
        f"Celery hard time limit ({exc.args[0] if exc.args else '?'} s) reached: the worker "
        "process was killed and the run abandoned"
    )
    try:
        with session_scope(settings.database_url) as session:
            settled = run_store.abandon_running(
                session,
                run_id,
                worker=node,
                reason=reason,
                max_failure_rate=settings.max_failure_rate,
                min_failures_to_stop=settings.min_failures_to_stop,
            )
            study_id, discrepancy_id = session.execute(
                select(Run.study_id, Run.discrepancy_id).where(Run.id == run_id)).one()
    except Exception:  # the lease still ends the run
        log.exception("run id %s: could not abandon it after the hard time limit", run_id)
        return
    log.error("run id %s: %s (%s)", run_id, reason, settled)
    if settled is run_store.Settled.analyse and study_id is not None:
        enqueue_analysis(app, settings, int(study_id))
    if settled is run_store.Settled.investigate and discrepancy_id is not None:
        discrepancies.enqueue(app, settings, int(discrepancy_id))


def _release_run(app: Celery, settings: Settings, run_id: int, prefix: str) -> None:
    """The pool process holding the run died: free its claim now (``worker/lost.py``)."""
    with session_scope(settings.database_url) as session:
        settled = run_store.release_lost(
            session, run_id, prefix, max_retries=settings.max_retries,
            reason="the worker process running it died; queued again",
            max_failure_rate=settings.max_failure_rate,
            min_failures_to_stop=settings.min_failures_to_stop,
        )
        if settled is run_store.Settled.ignored:
            return
        # ``tries`` is still the dead claim's: read in the release's transaction
        study_id, run_no, tries, discrepancy_id = session.execute(
            select(Run.study_id, Run.run_no, Run.tries, Run.discrepancy_id)
            .where(Run.id == run_id)).one()
    log.warning("run id %s: its worker process died; claim given up (%s)", run_id, settled)
    if settled is run_store.Settled.analyse:
        enqueue_analysis(app, settings, int(study_id))
    if settled is run_store.Settled.investigate and discrepancy_id is not None:
        discrepancies.enqueue(app, settings, int(discrepancy_id))
    if slurm.SlurmSettings().enabled:  # its job outlives it: cancel it now (worker/slurm.py)
        slurm.cancel_stale_jobs(run_dir(settings.runs_root, int(study_id), int(run_no)),
                                below=int(tries) + 1)


def _release_analysis(app: Celery, settings: Settings, study_id: int, prefix: str) -> None:
    """The pool process analysing the study died: free its claim now (its message is put
    back by Celery at once; with its attempts spent the study ends with the reason)."""
    with session_scope(settings.database_url) as session:
        outcome = analyses.release_lost(session, study_id, prefix,
                                        max_retries=settings.max_retries)
    if outcome is not None:
        log.warning("study %s: the process analysing it died; claim given up (%s)",
                    study_id, outcome)


def _refuse_non_finite(outcome: procgroup.Outcome) -> procgroup.Outcome:
    """A result with NaN or infinity is the simulation's failure, not a result to store."""
    if outcome.kind != "ok" or outcome.result is None:
        return outcome
    bad = sorted(k for k, v in outcome.result.items() if not math.isfinite(v))
    if not bad:
        return outcome
    return procgroup.Outcome(
        "error",
        outcome.duration_s,
        message=f"the simulation returned a non-finite value for {', '.join(bad)}",
        retryable=False,
    )


def _write_outcome(
    session: Session, settings: Settings, claim: run_store.Claim, outcome: procgroup.Outcome
) -> run_store.Settled:
    if outcome.kind == "ok":
        assert outcome.result is not None
        return run_store.complete(session, claim, outcome.result, outcome.duration_s)
    if outcome.kind == "cancelled":
        return run_store.cancelled(session, claim, outcome.duration_s)
    final = not outcome.retryable or claim.attempt > settings.max_retries
    return run_store.fail(
        session,
        claim,
        reason=outcome.message,
        log_tail=outcome.log_tail,
        final=final,
        duration_s=outcome.duration_s,
        max_failure_rate=settings.max_failure_rate,
        min_failures_to_stop=settings.min_failures_to_stop,
    )


def _record(
    settings: Settings, claim: run_store.Claim, outcome: procgroup.Outcome
) -> run_store.Settled:
    """Store the run's outcome, whatever the database does.

    A lost connection (``OperationalError``: the database restarting, a blip) is retried
    with doubling backoff, ``result_write_retries`` times: the simulation is not run again
    for it. Any other refusal (the store rejecting a value) marks the run abandoned with
    the reason, so it is never left ``running``. When every try failed the error goes up;
    the run's lease then expires and the sweeper re-queues it.
    """
    delay = settings.result_write_backoff_s
    for tries_left in range(settings.result_write_retries, -1, -1):
        try:
            with session_scope(settings.database_url) as session:
                return _write_outcome(session, settings, claim, outcome)
        except OperationalError:
            if tries_left == 0:
                raise
            log.warning("run %s: storing its outcome failed; again in %g s", claim.run_no, delay)
            time.sleep(delay)
            delay = min(2 * delay, 30.0)
        except SQLAlchemyError as err:
            reason = f"the run's result could not be stored: {type(err).__name__}: " + (
                str(err.orig) if isinstance(err, DBAPIError) else str(err)
            ).splitlines()[0]
            log.error("run %s of study %s: %s", claim.run_no, claim.study_id, reason)
            refused = procgroup.Outcome("error", outcome.duration_s, message=reason)
            with session_scope(settings.database_url) as session:
                return _write_outcome(session, settings, claim, refused)
    raise AssertionError("unreachable")  # pragma: no cover


def _analyse_and_report(study: Study, table: ResultsTable, report: Path,
                        discrepancy: dict[str, Any] | None = None) -> dict[str, Any]:
    """``analyze_and_optimize``'s JSON contract, plus the HTML report from the same fit.

    The steps are those of :func:`solver.pipeline.analyze_and_optimize`, taken one by one to
    keep the fitted models for the report's plots. A report that fails is logged and
    skipped: the analysis itself is what the study is for.
    """
    analysis = pipeline.analyze(study, table)
    optimum = pipeline.optimize(study, table, analysis)
    doc = {**pipeline.analysis_document(study, analysis), **optimum}
    try:
        pipeline.write_report(report, study, table, analysis, doc, optimum,
                              discrepancy=discrepancy)
    except Exception:
        log.exception("the HTML report of %s failed", report.parent.name)
    return doc


def analyse(url: str, runs_root: Path, study_id: int, *, app: Celery | None = None,
            settings: Settings | None = None, node: str = "") -> str:
    """Analyse and optimise with the completed runs; the result (or the error) is stored.

    Only a study in ``analysing`` is analysed, and only by the delivery that claimed its
    analysis (``store/analyses.py``): a re-sent message (the sweeper's) or a duplicate
    cannot add a second result, and while the holder renews its lease a duplicate does not
    even compute. An adaptive study first asks its loop for the next batch
    (``worker.adaptive``); with ``app`` and ``settings`` given, a batch is queued and the
    analysis waits for the loop to stop. Without ``settings`` the claim has no lease.
    """
    with session_scope(url) as session:
        row = session.get(StudyRow, study_id)
        if row is None:
            return "missing"
        if row.state != StudyState.analysing.value:  # a duplicate of a finished analysis
            return "skipped"
        claim = analyses.claim(session, study_id, token=holder_token(node, os.getpid()),
                               lease_s=settings.lease_s if settings else None)
        if claim is None:  # another delivery holds it under a live lease
            return "skipped"
        document = row.document
        runs = list(session.scalars(select(Run).where(Run.study_id == study_id,
                                                      Run.discrepancy_id.is_(None))))
        found = discrepancies.latest(session, study_id)
        investigation = found.result if found is not None else None
        session.expunge_all()
    keeper = (renewing(Holder(settings, claim), settings.cancel_poll_s) if settings
              else contextlib.nullcontext())
    with keeper:
        outcome = _analysis_of(study_id, document, runs, investigation, runs_root,
                               app=app, settings=settings)
    if outcome is None:
        return "continued"
    used, result, error = outcome
    with session_scope(url) as session:
        # Only the claim's holder stores its result: if its lease ran out meanwhile (the
        # sweeper sent the analysis again), the delivery now holding the claim does.
        if not analyses.finish(session, study_id, ok=error is None, token=claim.token):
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


def _analysis_of(
    study_id: int, document: dict[str, Any], runs: list[Run],
    investigation: dict[str, Any] | None, runs_root: Path, *,
    app: Celery | None, settings: Settings | None,
) -> tuple[int, dict[str, Any] | None, dict[str, Any] | None] | None:
    """(runs used, result, error) of the study's analysis; ``None`` when an adaptive
    study's loop queued another batch instead."""
    study = study_from_mapping(document)
    decision = None
    if adaptive.is_adaptive(study) and app is not None and settings is not None:
        try:
            decision = adaptive.next_step(app, settings, study_id, study,
                                          results_table(study, runs), len(runs), document)
        except DemdoeError:  # e.g. every run failed: the analysis below reports it
            decision = None
        else:
            if decision is None:
                return None
    report_path = study_dir(runs_root, study_id) / REPORT_FILE
    used = sum(1 for r in runs if r.state == "completed")
    result: dict[str, Any] | None = None
    error: dict[str, Any] | None = None
    try:
        table = results_table(study, runs)
        if adaptive.is_adaptive(study):
            final, flat, section = adaptive.final_inputs(study, table, len(runs), decision)
            result = json_safe({**_analyse_and_report(final, flat, report_path, investigation),
                                "adaptive": section})
        else:
            result = json_safe(_analyse_and_report(study, table, report_path, investigation))
    except DemdoeError as err:
        error = {"type": type(err).__name__, **err.as_dict()}
    except Exception as err:  # a bug in the analysis must not leave the study hanging
        log.exception("analysis of study %s failed", study_id)
        error = {"type": type(err).__name__, "field": None, "message": str(err), "hint": None}
    return used, result, error
