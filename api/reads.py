"""Reads on the hot paths (a study, a page of studies, a study's runs) in one thread hop.

A sync route with the session dependency crosses to the thread pool several times (the
session's opening and closing, the handler, the response's validation); polling clients
make these the most frequent requests, so their ``async`` handlers do all database work in
one call on the pool, in a read-only session (which on SQLite never waits for a writer).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from store.db import session_scope
from store.settings import Settings

T = TypeVar("T")


async def read(settings: Settings, work: Callable[[Session], T]) -> T:
    """``work(session)`` on the thread pool, in a read-only session of its own."""

    def run() -> T:
        with session_scope(settings.database_url, readonly=True) as session:
            return work(session)

    return await run_in_threadpool(run)
