"""Idempotency keys of creating requests: a retry answers what the first request created.

A client that lost the answer of a creating POST (the API killed after its commit, a
dropped connection) cannot tell whether the study (schedule, upload, ...) exists. With an
``Idempotency-Key`` header it sends the same request again: the key row is written in the
transaction that stores what the request creates, so after a crash either both exist (the
retry gets it back) or neither (the retry creates it); ``api/idempotent.py`` is the
routes' one use of it. The key is remembered per owner, with a hash of the request (path
and canonical JSON body): the same key with another request is refused, never answered
with something that was not asked for.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import delete, select, update
from sqlalchemy.orm import Session

from solver.errors import InputError
from store.tables import IdempotencyKey, utcnow

HEADER = "Idempotency-Key"
MAX_KEY_CHARS = 255


def check_key(key: str) -> str:
    """The key as given, if it is 1..255 printable ASCII characters (a UUID fits)."""
    if not 1 <= len(key) <= MAX_KEY_CHARS or not all(" " <= c <= "~" for c in key):
        raise InputError(
            f"the key must be 1 to {MAX_KEY_CHARS} printable ASCII characters",
            field=HEADER,
            hint="send a random UUID, one per request you mean to make once",
        )
    return key


def content_digest(data: bytes) -> str:
    """sha256 of a body that is not JSON (an uploaded CSV), to put in :func:`request_hash`."""
    return hashlib.sha256(data).hexdigest()


def request_hash(path: str, body: Any) -> str:
    """sha256 of the path and the body as canonical JSON (sorted keys, no spaces), so a
    retry that serialises the same document differently still matches."""
    text = json.dumps({"path": path, "body": body}, sort_keys=True, separators=(",", ":"),
                      ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class Claim:
    """A keyed request: who sent it, its key and its hash."""

    owner: str
    key: str
    hash: str


def previous(session: Session, claim: Claim, now: datetime | None = None) -> IdempotencyKey | None:
    """The live row of this owner's key, or None; an expired one is deleted (the key is
    new again)."""
    now = now or utcnow()
    row = session.scalar(
        select(IdempotencyKey).where(
            IdempotencyKey.owner == claim.owner, IdempotencyKey.key == claim.key
        )
    )
    if row is not None and row.expires_at <= now:
        session.delete(row)
        session.flush()
        return None
    return row


def remember(
    session: Session, claim: Claim, resource: str, resource_id: int, status_code: int,
    ttl_s: float,
) -> None:
    """Store the key with what it made (``resource``: "study", "schedule", ...), in the
    caller's transaction, the one that stores it.

    The flush meets the unique (owner, key) constraint: a concurrent request with the same
    key that committed first makes it raise ``IntegrityError`` (the caller's replay).
    """
    now = utcnow()
    session.add(
        IdempotencyKey(
            owner=claim.owner, key=claim.key, request_hash=claim.hash, resource=resource,
            resource_id=resource_id, status_code=status_code, created_at=now,
            expires_at=now + timedelta(seconds=ttl_s),
        )
    )
    session.flush()


def set_status(session: Session, claim: Claim, status_code: int) -> None:
    """The first answer's status, when known only after the commit (202: broker down)."""
    session.execute(
        update(IdempotencyKey)
        .where(IdempotencyKey.owner == claim.owner, IdempotencyKey.key == claim.key)
        .values(status_code=status_code)
    )


def purge(session: Session, now: datetime | None = None) -> int:
    """Delete the expired keys; returns how many."""
    result = session.execute(
        delete(IdempotencyKey).where(IdempotencyKey.expires_at <= (now or utcnow()))
    )
    return int(getattr(result, "rowcount", 0) or 0)
