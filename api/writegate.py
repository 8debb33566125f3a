"""A bounded number of writing requests at once; past it, 503 with Retry-After, not a hang.

A writing request holds a thread of the pool while it waits for the database: on SQLite
only one transaction writes at a time, and 64 clients creating studies filled the pool
with requests waiting for the lock, so reads queued behind them and clients timed out.
Requests that may write (every method but GET, HEAD and OPTIONS; a preview does not) take
one of a few slots; one that cannot get a slot within ``DEMDOE_WRITE_WAIT_S`` is answered
503 with ``Retry-After`` at once, and reads keep the rest of the pool.
"""

from __future__ import annotations

import asyncio
import json

from starlette.types import ASGIApp, Receive, Scope, Send

from api.errors import BUSY_RETRY_S, error_body

READS = ("GET", "HEAD", "OPTIONS")
NON_WRITING_POSTS = ("/studies/preview",)
"""POSTs that store nothing (a preview only validates and designs): no slot needed."""


def default_slots(database_url: str) -> int:
    """SQLite has one writer at a time (a few slots keep the next ones ready); PostgreSQL
    writes in parallel up to its connection pool."""
    return 4 if database_url.startswith("sqlite") else 16


class WriteGate:
    def __init__(self, app: ASGIApp, slots: int, wait_s: float) -> None:
        self.app = app
        self.wait_s = wait_s
        self._slots = asyncio.Semaphore(slots)

    @property
    def full(self) -> bool:
        """Every slot is taken: the next writing request waits (what a test waits for)."""
        return self._slots.locked()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if (
            scope["type"] != "http"
            or scope["method"] in READS
            or scope.get("path") in NON_WRITING_POSTS
        ):
            await self.app(scope, receive, send)
            return
        try:
            await asyncio.wait_for(self._slots.acquire(), timeout=self.wait_s)
        except TimeoutError:
            await self._busy(send)
            return
        try:
            await self.app(scope, receive, send)
        finally:
            self._slots.release()

    async def _busy(self, send: Send) -> None:
        body = error_body(
            "database",
            "the service is busy with other changes",
            f"retry after {BUSY_RETRY_S} s",
        )
        await send(
            {
                "type": "http.response.start",
                "status": 503,
                "headers": [
                    (b"content-type", b"application/json"),
                    (b"retry-after", str(BUSY_RETRY_S).encode()),
                ],
            }
        )
        await send({"type": "http.response.body", "body": json.dumps(body).encode()})
