"""The holder's side of a claim (a run's or an analysis's): renew its lease, learn of a
cancel or a lost claim.

``procgroup.execute`` calls :class:`Holder` every poll. It renews the lease every
``heartbeat_s`` (a conditional write that also proves the claim is still ours) and reads
the run's state every poll: a cancel stops the run, and so does a claim taken by another
delivery (this process was presumed dead): the superseded holder stops at once instead of
computing to the end beside the new one. A database that does not answer
(``OperationalError``) is not a reason to kill a simulation that may have run for hours:
the holder keeps the run going and backs off, doubling up to a quarter of the lease; if
the outage outlasts the lease, the sweeper takes the run back and the next poll that gets
through finds the claim lost.

A run polls from ``procgroup.execute``'s loop; an analysis computes in this process with
no loop of its own, so :func:`renewing` calls the holder from a thread while it runs.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable, Iterator
from typing import Protocol

from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session

from store.db import session_scope
from store.leases import Poll
from store.settings import Settings

log = logging.getLogger("demdoe.worker")


class Leased(Protocol):
    """A claim with a lease: ``store.runs.Claim`` and ``store.analyses.AnalysisClaim``."""

    @property
    def label(self) -> str: ...

    def renew(self, session: Session, lease_s: float) -> bool: ...

    def check(self, session: Session) -> Poll: ...


class Holder:
    def __init__(
        self,
        settings: Settings,
        claim: Leased,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.settings = settings
        self.claim = claim
        self.clock = clock
        self.lost = False  # the claim went to another delivery: write nothing
        self.db_errors = 0
        start = clock()
        self._next_beat = start + settings.heartbeat_interval_s
        self._next_check = start
        self._backoff = settings.cancel_poll_s

    def __call__(self) -> bool:
        """``True`` when the run must stop now (cancelled, or the claim was lost)."""
        now = self.clock()
        if now < self._next_check:
            return False
        url = self.settings.database_url
        try:
            if now >= self._next_beat:
                with session_scope(url) as session:
                    renewed = self.claim.renew(session, self.settings.lease_s)
                self._next_beat = now + self.settings.heartbeat_interval_s
                if not renewed:
                    self.lost = True
                    return True
            with session_scope(url, readonly=True) as session:
                state = self.claim.check(session)
        except OperationalError as err:
            self.db_errors += 1
            log.warning(
                "%s: the database did not answer the poll (%s); the work goes on, "
                "next try in %g s", self.claim.label, type(err).__name__, self._backoff
            )
            self._next_check = now + self._backoff
            self._backoff = min(2 * self._backoff, self.settings.lease_s / 4)
            return False
        self._backoff = self.settings.cancel_poll_s
        if state is Poll.lost:
            self.lost = True
            return True
        return state is Poll.cancel


@contextlib.contextmanager
def renewing(holder: Holder, poll_s: float) -> Iterator[Holder]:
    """Call ``holder`` every ``poll_s`` from a thread while the block runs (work with no
    poll loop of its own). The thread dies with the process, so a killed holder's lease
    runs out; it stops by itself once the claim is lost."""
    done = threading.Event()

    def keep() -> None:
        while not done.wait(poll_s):
            if holder() and holder.lost:
                return

    thread = threading.Thread(target=keep, name="lease-holder", daemon=True)
    thread.start()
    try:
        yield holder
    finally:
        done.set()
        thread.join(timeout=poll_s + 1)
