"""The ``Idempotency-Key`` of every creating POST: one implementation for all of them.

A route takes the header (:data:`IdempotencyHeader`), makes a :class:`Keyed` of it (owner,
key, and a hash of its path and body) before anything else, and:

- :meth:`Keyed.replay` answers a retry with what the first request created (the same id,
  the first answer's status, ``Idempotent-Replayed: true``), storing nothing; the same key
  with another request is 422, and a key whose creation was deleted since is 409;
- :meth:`Keyed.remember` writes the key in the transaction that stores the new thing, so
  after a crash both exist or neither (``store/idempotency.py``);
- :meth:`Keyed.once` runs the creation; two requests with one key at once both find the
  key new, the unique (owner, key) constraint lets one commit, and the other's
  ``IntegrityError`` (its creation rolled back with it) becomes the replay of the winner.

A request without the header (``Keyed`` of ``None``) creates as before.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Any, TypeVar

from fastapi import Header, HTTPException, Response, status
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from api.errors import error_body
from store import idempotency
from store.settings import Settings

T = TypeVar("T")

IdempotencyHeader = Annotated[
    str | None,
    Header(
        alias=idempotency.HEADER,
        description=(
            "Optional, 1 to 255 printable ASCII characters (a random UUID). A retry with the "
            "same key and the same body answers what the first request created (same id, "
            "the first answer's status, header Idempotent-Replayed: true) and creates "
            "nothing; the same key with another body is 422, and 409 once what it created "
            "was deleted. Keys are per owner and expire after DEMDOE_IDEMPOTENCY_TTL_S (24 h)."
        ),
    ),
]


def refused(code: int, message: str, hint: str) -> HTTPException:
    """A refusal that names the Idempotency-Key header (the API's error body)."""
    return HTTPException(code, detail=error_body(idempotency.HEADER, message, hint)["detail"])


@dataclass(frozen=True)
class Keyed:
    """One creating request's key (``claim`` is ``None`` without the header)."""

    claim: idempotency.Claim | None
    resource: str  # what the route creates: "study", "schedule", ...

    @classmethod
    def of(cls, owner: str, key: str | None, resource: str, path: str, body: Any) -> Keyed:
        if key is None:
            return cls(None, resource)
        key = idempotency.check_key(key)
        return cls(idempotency.Claim(owner, key, idempotency.request_hash(path, body)),
                   resource)

    def replay(self, session: Session, response: Response,
               answer: Callable[[Session, int], T | None]) -> T | None:
        """The first request's answer (``answer`` of its id), or ``None`` if the key is new.

        ``answer`` returns ``None`` when the thing is gone (409), or raises its own refusal
        (an API key's secret, shown once, cannot be answered again)."""
        if self.claim is None:
            return None
        row = idempotency.previous(session, self.claim)
        if row is None:
            return None
        if row.request_hash != self.claim.hash:
            raise refused(status.HTTP_422_UNPROCESSABLE_CONTENT,
                          "the key was used for a different request",
                          "a retry sends the same body; a new request needs a new key")
        done = answer(session, row.resource_id) if row.resource_id is not None else None
        if done is None:
            raise refused(status.HTTP_409_CONFLICT,
                          f"the {self.resource} this key created has been deleted",
                          "send the request with a new key to create it again")
        response.status_code = row.status_code
        response.headers["Idempotent-Replayed"] = "true"
        return done

    def remember(self, session: Session, settings: Settings, resource_id: int,
                 status_code: int) -> None:
        """The key, with what it created, in the transaction that stores it."""
        if self.claim is not None:
            idempotency.remember(session, self.claim, self.resource, resource_id,
                                 status_code, settings.idempotency_ttl_s)

    def set_status(self, session: Session, status_code: int) -> None:
        """The first answer's status, when known only after the commit (202)."""
        if self.claim is not None:
            idempotency.set_status(session, self.claim, status_code)

    def once(self, session: Session, response: Response, create: Callable[[], T],
             answer: Callable[[Session, int], T | None]) -> T:
        """``create()`` (which calls :meth:`remember`), or, when a concurrent request with
        the key committed first, the replay of its answer."""
        try:
            return create()
        except IntegrityError:
            if self.claim is None:
                raise
            session.rollback()
            done = self.replay(session, response, answer)
            if done is None:
                raise
            return done
