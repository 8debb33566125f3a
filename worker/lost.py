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
    # stopped (a revoke, a lost broker connection) is not a death to recover from here.
    return isinstance(exc, SystemExit | KeyboardInterrupt) and not (
        getattr(request, "_already_cancelled", False)
        or getattr(request, "_already_revoked", False)
    )


def releasing_request(base: type[Request], release: Release) -> type[Request]:
    """``base`` whose failure handler first calls ``release`` when the pool process died."""

    class ReleasingRequest(base):
        def on_failure(self, exc_info: Any, send_failed_event: bool = True,
                       return_ok: bool = False) -> Any:
            exc = getattr(exc_info, "exception", None)
            exc = getattr(exc, "exc", exc)  # ExceptionWithTraceback
            pid = self.worker_pid
            if isinstance(exc, BaseException) and pid and self.args and _process_lost(self, exc):
                try:
                    release(int(self.args[0]), holder_prefix(self.hostname, int(pid)))
                except Exception:  # the lease still ends it
                    log.exception("%s[%s]: could not free the dead process's claim",
                                  self.name, self.id)
            return super().on_failure(exc_info, send_failed_event=send_failed_event,
                                      return_ok=return_ok)

    return ReleasingRequest
