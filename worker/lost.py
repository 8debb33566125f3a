"""Giving up a dead pool process's claim at once, in the worker's main process.

When a pool process dies under a task (``kill -9``, the OOM killer), Celery's main process
sees a ``WorkerLostError`` and, with ``reject_on_worker_lost``, puts the message back at
once; it sends no ``task_failure`` for it. The claim the dead process held would stay
until its lease ran out, and the redelivery would find the work held under a live lease
(a claim is never taken from a live lease, ``store.runs.claim``) and do nothing, leaving
the work to the sweeper. So the task's request class, in the main process and before the
message is put back, frees the claim whose token names the dead process (node and pid,
``store/leases.py``): the redelivery then claims it as new work. A database that does not
answer here costs only time: the lease runs out and the sweeper takes the work back.

Celery also stops a pool process's task itself, with ``Request.cancel``, in two cases: a
cold shutdown (``SIGQUIT``, or ``SIGTERM`` with ``REMAP_SIGTERM=SIGQUIT`` as deploy/k8s
drains a worker) and a lost broker connection. Both leave the message unacknowledged, to be
delivered again; the claim is given up there too, or the redelivery would meet the
cancelled holder's live lease and do nothing (the drained run would wait for its lease and
the sweeper). A revoke (the study cancelled) is neither and keeps its claim.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from billiard.exceptions import WorkerLostError
from celery.worker.request import Request

from store.leases import holder_prefix

log = logging.getLogger("demdoe.worker")

Release = Callable[[int, str], None]  # (the task's first argument, the holder's prefix)


def _process_lost(request: Any, exc: BaseException) -> bool:
    if isinstance(exc, WorkerLostError):
        return True
    # Billiard >= 4.3 may report the child's exit as SystemExit; a child Celery itself
    # stopped is not a death to recover from here: a cancel (cold shutdown, lost broker
    # connection) gave its claim up already, and a revoke keeps it.
    return isinstance(exc, SystemExit | KeyboardInterrupt) and not (
        getattr(request, "_already_cancelled", False)
        or getattr(request, "_already_revoked", False)
    )


def releasing_request(base: type[Request], release: Release) -> type[Request]:
    """``base`` that calls ``release`` when the pool process died, or when Celery cancelled
    its task (cold shutdown, lost broker connection), before its message is handed out again."""

    class ReleasingRequest(base):
        def _release(self) -> None:
            pid = self.worker_pid
            if not (pid and self.args):
                return
            try:
                release(int(self.args[0]), holder_prefix(self.hostname, int(pid)))
            except Exception:  # the lease still ends it
                log.exception("%s[%s]: could not free the dead process's claim",
                              self.name, self.id)

        def cancel(self, pool: Any, signal: Any = None, emit_retry: bool = True) -> Any:
            started = bool(self.time_start)
            done = super().cancel(pool, signal=signal, emit_retry=emit_retry)
            if started:  # its pool process was told to stop; the message will come again
                self._release()
            return done

        def on_failure(self, exc_info: Any, send_failed_event: bool = True,
                       return_ok: bool = False) -> Any:
            exc = getattr(exc_info, "exception", None)
            exc = getattr(exc, "exc", exc)  # ExceptionWithTraceback
            if isinstance(exc, BaseException) and _process_lost(self, exc):
                self._release()
            return super().on_failure(exc_info, send_failed_event=send_failed_event,
                                      return_ok=return_ok)

    return ReleasingRequest
