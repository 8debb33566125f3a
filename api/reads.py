"""Reads on the hot paths (a study, a page of studies, a study's runs): one thread hop and
Core selects.

Polling clients make these the most frequent requests, so their cost per request is what
limits an API process (docs/service.md, Load). Measured with cProfile under load, most of
a small GET's CPU time went to two things this module avoids:

- a sync route with the session dependency crosses to the thread pool several times (the
  session's opening and closing, the handler, the response's validation): here the
  ``async`` handler does all database work in one call on the pool;
- the ORM (a Session, identity map, instance state per row): here the rows are read by Core
  selects on a plain connection (read-only: on SQLite it never waits for a writer, on
  PostgreSQL it runs in autocommit), and the read models take the rows as they come.

A study's answer is built here as bytes (``StudyOut.json_of``): its stored document is
passed on as pydantic's JSON of it, stored beside it (store/answers.py), instead of
decoded and encoded again (about 230 us per 2 kB document). Other answers are left to
FastAPI: for a ``response_model`` it checks the model (an instance of that model passes at
once) and dumps it straight to JSON bytes in pydantic's core; doing that here instead
saved about 2 us of some 10-20 us per answer (timeit, FastAPI 0.168).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TypeVar

from fastapi import Response
from sqlalchemy import Connection
from starlette.concurrency import run_in_threadpool

from store.db import engine_for
from store.settings import Settings

T = TypeVar("T")


@contextmanager
def reading(settings: Settings) -> Iterator[Connection]:
    """A read-only connection (rolled back when done): on SQLite it never takes or waits
    for the write lock, on PostgreSQL it runs in autocommit."""
    with engine_for(settings.database_url, readonly=True).connect() as conn:
        yield conn


async def read(settings: Settings, work: Callable[[Connection], T]) -> T:
    """``work(connection)`` on the thread pool, on a read-only connection of its own."""

    def run() -> T:
        with reading(settings) as conn:
            return work(conn)

    return await run_in_threadpool(run)


def answer(body: bytes) -> Response:
    """A 200 of JSON bytes built as FastAPI would have built them from the route's
    ``response_model`` (the same body and ``content-type``), which it sends as they are."""
    return Response(content=body, media_type="application/json")
