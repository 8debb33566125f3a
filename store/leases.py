"""What a claim's lease is made of, shared by run claims (``store/runs.py``) and analysis
claims (``store/analyses.py``): one concept, one implementation.

A claim is a token written by a conditional UPDATE; its lease is a time by which the
holder must renew it (``worker/holder.py``), and a lease left to run out lets beat's
sweeper take the work back (``worker/sweeper.py``). The token names its holder: a digest
of the worker's node name and the pool process's pid, then a random part. Why: when a
pool process dies (``kill -9``, OOM), Celery's main process knows the dead pid and the
task's argument, not the token; with the prefix it gives up exactly that process's claim
at once (:func:`store.runs.release_lost`), so the redelivery Celery then sends finds the
work free instead of waiting for the lease to run out.
"""

from __future__ import annotations

import hashlib
import uuid
from datetime import datetime, timedelta
from enum import StrEnum

from store.tables import utcnow


def lease_end(lease_s: float | None, now: datetime | None = None) -> datetime | None:
    """When a lease taken or renewed now ends (``None``: no lease)."""
    return (now or utcnow()) + timedelta(seconds=lease_s) if lease_s else None


def holder_prefix(node: str, pid: int) -> str:
    """The part of a claim token that names its holder (12 hex of the node, the pid)."""
    return f"{hashlib.sha256(node.encode()).hexdigest()[:12]}.{pid}."


def holder_token(node: str, pid: int) -> str:
    """A fresh claim token of this holder (53 characters at most; columns hold 64)."""
    return holder_prefix(node, pid) + uuid.uuid4().hex


class Poll(StrEnum):
    """What a holder learns from the store while its work goes on."""

    go = "go"
    cancel = "cancel"  # the work (or its study) was asked to stop
    lost = "lost"  # another delivery holds the claim now (or the work is gone)
