"""API keys: created from the command line or ``POST /keys``, stored as SHA-256 of the secret.

Keys are 32 random bytes, so a fast hash is enough (there is nothing to brute-force the way
a password can be); a short random prefix, stored in clear, finds the row without scanning.
The full key is shown once, at creation.

When a key was last used is kept to a minute (:data:`USE_RESOLUTION_S`): recording every
request would make every read a write; one conditional UPDATE a minute per key and API
process costs nothing next to it.
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import secrets
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime, timedelta

from sqlalchemy import or_, select, update
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session

from store.db import session_scope
from store.tables import ApiKey, utcnow

log = logging.getLogger(__name__)
USE_RESOLUTION_S = 60.0
"""A key's ``last_used_at`` is written at most this often (per API process)."""

ROLES = ("user", "admin")
_SCHEME = "ddk"


@dataclass(frozen=True)
class Principal:
    """Who a request acts for."""

    owner: str
    role: str
    key_prefix: str | None = None
    """The prefix of the key the request came with (which key is "in use")."""
    last_used_at: datetime | None = field(default=None, compare=False)

    @property
    def is_admin(self) -> bool:
        return self.role == "admin"


def _digest(secret: str) -> str:
    return hashlib.sha256(secret.encode()).hexdigest()


def create_key(session: Session, owner: str, role: str = "user", label: str | None = None) -> str:
    """Store a new key for ``owner`` and return it in full (the only time it is seen)."""
    return new_key(session, owner, role, label)[1]


def new_key(
    session: Session, owner: str, role: str = "user", label: str | None = None
) -> tuple[ApiKey, str]:
    """The stored row and the full key (shown once; only its hash is kept)."""
    if role not in ROLES:
        raise ValueError(f"role must be one of {ROLES}")
    if not owner.strip():
        raise ValueError("owner must not be empty")
    prefix = secrets.token_hex(6)
    secret = secrets.token_urlsafe(32)
    row = ApiKey(prefix=prefix, secret_hash=_digest(secret), owner=owner, role=role,
                 label=label)
    session.add(row)
    session.flush()
    return row, f"{_SCHEME}_{prefix}_{secret}"


def prefix_of(key: str) -> str | None:
    """The prefix part of a key as issued (``ddk_<prefix>_<secret>``), else ``None``."""
    parts = key.split("_", 2)
    return parts[1] if len(parts) == 3 and parts[0] == _SCHEME else None


def list_keys(session: Session, owner: str | None) -> Sequence[ApiKey]:
    """Every key of ``owner`` (every key at all for ``None``), oldest first."""
    stmt = select(ApiKey).order_by(ApiKey.id)
    if owner is not None:
        stmt = stmt.where(ApiKey.owner == owner)
    return session.scalars(stmt).all()


def find_key(session: Session, prefix: str) -> ApiKey | None:
    return session.scalar(select(ApiKey).where(ApiKey.prefix == prefix))


def note_use(url: str, principal: Principal, now: datetime | None = None) -> None:
    """Record that ``principal``'s key was used, unless that was recorded under
    :data:`USE_RESOLUTION_S` ago (the common case: no write). Best effort: a busy database
    costs the timestamp, never the request."""
    now = now or utcnow()
    seen = principal.last_used_at
    if principal.key_prefix is None or (
        seen is not None and now - seen < timedelta(seconds=USE_RESOLUTION_S)
    ):
        return
    cutoff = now - timedelta(seconds=USE_RESOLUTION_S)
    try:
        with session_scope(url) as session:
            session.execute(
                update(ApiKey)
                .where(ApiKey.prefix == principal.key_prefix,
                       or_(ApiKey.last_used_at.is_(None), ApiKey.last_used_at < cutoff))
                .values(last_used_at=now)
                .execution_options(synchronize_session=False)
            )
    except SQLAlchemyError as err:  # pragma: no cover - a locked or lost database
        log.warning("could not record the use of key %s: %s", principal.key_prefix, err)


def authenticate(session: Session, key: str) -> Principal | None:
    """The principal of a valid, unrevoked key; ``None`` for anything else."""
    parts = key.split("_", 2)
    if len(parts) != 3 or parts[0] != _SCHEME:
        return None
    row = session.scalar(select(ApiKey).where(ApiKey.prefix == parts[1]))
    if row is None or row.revoked_at is not None:
        return None
    if not hmac.compare_digest(row.secret_hash, _digest(parts[2])):
        return None
    return Principal(owner=row.owner, role=row.role, key_prefix=row.prefix,
                     last_used_at=row.last_used_at)


def revoke_key(session: Session, prefix: str) -> bool:
    row = session.scalar(select(ApiKey).where(ApiKey.prefix == prefix))
    if row is None or row.revoked_at is not None:
        return False
    row.revoked_at = utcnow()
    return True
