"""Putting work on the queues, by task name: the one contract between API, beat and worker.

The API and the beat process send tasks without importing the worker's code, so this module
holds the names, the queues and the deterministic task id of a run. Messages carry only ids;
documents and results stay in the database and run directories (nothing large in Redis).
"""

from __future__ import annotations

import contextlib
import secrets
from collections.abc import Callable, Iterable
from typing import Any

from celery import Celery
from kombu.exceptions import KombuError
from kombu.exceptions import OperationalError as KombuOperationalError
from sqlalchemy.orm import Session

from solver.backends import get_backend
from solver.design import DesignMatrix, build_design
from solver.study import Study, study_from_mapping
from store.db import session_scope
from store.settings import Settings
from store.studies import store_study

SIMULATE_TASK = "demdoe.simulate_run"
ANALYSE_TASK = "demdoe.analyse_study"


def run_task_id(prefix: str, study_id: int, run_no: int, nonce: str | None) -> str:
    """One id per (deployment, study, run): revoking and tracing a run need no lookup table.

    The queue prefix is part of it because revokes are broadcast to every worker on the
    broker: without it, cancelling study 12 of one deployment would drop study 12's runs
    of another deployment sharing the Redis. The study's random ``task_nonce`` is part of
    it because workers remember revoked ids: a study that got the id of a deleted one (a
    database made anew, or SQLite before AUTOINCREMENT) must not meet its revokes. Studies
    stored before the nonce existed have none and keep the old form.
    """
    if nonce:
        return f"{prefix}-study-{study_id}-{nonce}-run-{run_no}"
    return f"{prefix}-study-{study_id}-run-{run_no}"


def new_task_nonce() -> str:
    return secrets.token_hex(4)


def analysis_task_id(prefix: str, study_id: int) -> str:
    return f"{prefix}-study-{study_id}-analysis"


def client(settings: Settings) -> Celery:
    """A Celery app used only to send (no task code is imported)."""
    app = Celery("demdoe-client", broker=settings.redis_url)
    app.conf.broker_transport_options = {
        "visibility_timeout": settings.broker_visibility_timeout_s
    }
    app.conf.broker_connection_retry_on_startup = True
    app.conf.control_exchange = f"{settings.queue_prefix}.control"  # as the workers'
    # A broker that does not answer fails a send within seconds (BrokerUnavailable below),
    # instead of holding the request while kombu retries.
    app.conf.broker_connection_timeout = 2.0
    app.conf.task_publish_retry_policy = {
        "max_retries": 2, "interval_start": 0, "interval_step": 0.2, "interval_max": 0.5
    }
    return app


class BrokerUnavailable(Exception):
    """The study is stored (committed) but its runs could not be sent: the broker did not
    answer. Not an error for the client: beat's sweeper sends the runs once the broker is
    back (after ``sweep_grace_s``); the API answers 202."""

    def __init__(self, study_id: int, cause: BaseException) -> None:
        super().__init__(f"study {study_id} stored; its runs wait for the broker: {cause}")
        self.study_id = study_id


def time_limits(settings: Settings, document: dict[str, object]) -> tuple[float, float, float]:
    """(run limit, Celery soft limit, Celery hard limit) in seconds for a study's runs.

    The run limit comes from the backend (the fidelity decides how long a run may take) and
    is capped by ``max_time_limit_s``; the worker enforces it on the run's process group.
    Celery's limits sit above it, as a guard against a stuck worker, and all of them are
    below the broker's visibility timeout (checked by :class:`Settings`).
    """
    backend = get_backend(study_from_mapping(document))
    run_limit = min(backend.time_limit_s, settings.max_time_limit_s)
    soft = run_limit + settings.soft_margin_s
    return run_limit, soft, soft + settings.soft_margin_s


def enqueue_runs(
    app: Celery,
    settings: Settings,
    study_id: int,
    runs: Iterable[tuple[int, int]],
    document: dict[str, object],
    *,
    nonce: str | None,
    limits: tuple[float, float, float] | None = None,
) -> int:
    """Send one simulation task per (run id, run no); returns how many were sent.
    ``limits`` are :func:`time_limits` of ``document``, when the caller has them already.

    The messages of a study go to Redis in one pipeline (kombu's publish batch): sent one by
    one, a 17-run study waited for 17 round trips, which was half of ``POST /studies``'s
    time under load. A batch that fails part-way is what a loop failing part-way was: the
    runs not sent stay queued in the database and beat's sweeper sends them.
    """
    _, soft, hard = limits if limits is not None else time_limits(settings, document)
    messages = _RunMessages(app, settings, study_id, nonce, soft, hard)
    sent = 0
    with app.producer_or_acquire() as producer:  # one connection for the whole study
        batch = getattr(producer, "batch", None)  # kombu >= 5.7
        try:
            with batch() if batch is not None else contextlib.nullcontext():
                for run_id, run_no in runs:
                    messages.send(producer, run_id, run_no)
                    sent += 1
        except KombuError as err:
            if isinstance(err, KombuOperationalError):
                raise
            raise KombuOperationalError(f"sending the runs failed: {err}") from err
    return sent


class _RunMessages:
    """A study's run messages, each what ``app.send_task(SIMULATE_TASK, args=[run_id],
    task_id=..., queue=..., soft_time_limit=..., time_limit=..., declare=[])`` sends.

    ``send_task`` per run spent most of its time on what is the same for every run of a
    study: its options and routing, the message's headers, a result object nobody reads
    (docs/service.md, "Where a creation's API CPU goes"). Where ``send_task`` adds nothing
    of its own per message (:meth:`is_plain`: the API's and beat's client app), the message is
    built once per study by Celery's ``create_task_message`` and copied for each run with
    what differs (the task id, the run id and their echoes ``root_id``, ``argsrepr`` and
    ``correlation_id``), then sent by Celery's own ``send_task_message`` (its routing,
    retry policy and signals); elsewhere (a worker's task sending runs) it is
    ``send_task``. tests/service/test_creation.py compares each message with
    ``send_task``'s for the same run.
    """

    def __init__(self, app: Celery, settings: Settings, study_id: int, nonce: str | None,
                 soft: float, hard: float) -> None:
        self.app, self.settings, self.study_id, self.nonce = app, settings, study_id, nonce
        self.soft, self.hard = soft, hard
        self.plain = self.is_plain(app)
        if self.plain:
            # The message as send_task builds it: the sending thread's reply_to,
            # ignore_result unset (None), the other arguments at their defaults.
            self.headers, self.properties, self.body, _ = app.amqp.create_task_message(
                "", SIMULATE_TASK, [], None, reply_to=app.thread_oid, time_limit=hard,
                soft_time_limit=soft, ignore_result=None,
            )
            self.backend, self.send_message = app.backend, app.amqp.send_task_message

    @staticmethod
    def is_plain(app: Celery) -> bool:
        """Whether ``send_task`` would add nothing per message: no task of that name
        registered in ``app`` (its options would be merged in; the same look-up as
        ``send_task``'s), no task routes, not inside a worker's task (its ids would be
        the messages' root and parent), no task-sent events."""
        return (
            app._tasks.get(SIMULATE_TASK) is None
            and not app.amqp.routes
            and app.current_worker_task is None
            and not app.conf.task_send_sent_event
        )

    def send(self, producer: Any, run_id: int, run_no: int) -> None:
        task_id = run_task_id(self.settings.queue_prefix, self.study_id, run_no, self.nonce)
        queue = self.settings.simulation_queue
        # Sent to the queue by name (Redis needs no declared binding for that; workers
        # declare what they consume): declaring it for every message was a tenth of a
        # creation's CPU time.
        if not self.plain:
            self.app.send_task(
                SIMULATE_TASK, args=[run_id], task_id=task_id, queue=queue,
                soft_time_limit=self.soft, time_limit=self.hard, producer=producer,
                declare=[],
            )
            return
        args = [run_id]
        # repr, not Celery's saferepr (a fifth of this method's time): the same text for a
        # list of one int, which saferepr neither shortens nor nests
        headers = {**self.headers, "id": task_id, "root_id": task_id, "argsrepr": repr(args)}
        properties = {**self.properties, "correlation_id": task_id}
        body = (args, *self.body[1:])
        self.backend.on_task_call(producer, task_id)  # as send_task's (no-op without results)
        with producer.connection._reraise_as_library_errors():
            self.send_message(producer, SIMULATE_TASK, (headers, properties, body, None),
                              queue=queue, declare=[])


def enqueue_analysis(app: Celery, settings: Settings, study_id: int) -> None:
    app.send_task(
        ANALYSE_TASK,
        args=[study_id],
        task_id=analysis_task_id(settings.queue_prefix, study_id),
        queue=settings.analysis_queue,
    )


def revoke_runs(
    app: Celery, settings: Settings, study_id: int, run_nos: Iterable[int], *, nonce: str | None
) -> None:
    """Drop queued messages of these runs (workers also refuse them via the DB claim)."""
    ids = [run_task_id(settings.queue_prefix, study_id, n, nonce) for n in run_nos]
    if ids:
        app.control.revoke(ids)


def submit_study(
    app: Celery,
    settings: Settings,
    owner: str,
    study: Study,
    *,
    schedule_id: int | None = None,
    name: str | None = None,
    session: Session | None = None,
    before_write: Callable[[Session, int], None] | None = None,
    before_commit: Callable[[Session, int], None] | None = None,
    design: DesignMatrix | None = None,
) -> int:
    """Store the study and its runs, commit, then enqueue one task per run.

    ``before_write(session, n_runs)`` checks what the study's transaction must see first
    (an API request's quotas), right before the first write: on SQLite its read takes the
    write lock, so the design and the checks that need no database are done before it.
    ``before_commit(session, study_id)`` writes what must be stored in the study's own
    transaction (an API request's idempotency key): both or neither survive a crash.
    ``design`` is the study's own (:func:`build_design`), when the caller built it already.

    ``session``, when given (an API request's), is committed here. The commit comes first so
    that a worker never receives a run it cannot find. A crash between the two leaves runs
    queued in the database without a message; beat's sweeper (``worker/sweeper.py``) sends
    them after ``sweep_grace_s``. A broker that does not answer is that case too:
    :class:`BrokerUnavailable` says the study is stored and will be sent later.
    """
    # Everything that can refuse the study runs before the first write, on the document as
    # it will be stored (the stored JSON is what workers and the sweeper read back): an
    # error here is the user's 4xx with nothing stored.
    get_backend(study)
    stored = study.model_dump(mode="json", exclude_defaults=False)  # once: limits and row
    limits = time_limits(settings, stored)
    design = design if design is not None else build_design(study)
    with contextlib.ExitStack() as stack:
        if session is None:
            session = stack.enter_context(session_scope(settings.database_url))
        if before_write is not None:
            before_write(session, design.n_runs)
        new = store_study(
            session,
            owner,
            study,
            max_runs=settings.max_runs_per_study,
            schedule_id=schedule_id,
            name=name,
            design=design,
            task_nonce=(nonce := new_task_nonce()),
            document=stored,
        )
        study_id, document, runs = new.row.id, new.row.document, new.runs
        if before_commit is not None:
            before_commit(session, study_id)
        session.commit()
    try:
        enqueue_runs(app, settings, study_id, runs, document, nonce=nonce, limits=limits)
    except (KombuOperationalError, ConnectionError, OSError) as err:
        raise BrokerUnavailable(study_id, err) from err
    return study_id
