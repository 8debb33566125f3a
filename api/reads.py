"""Reads on the hot paths (a study, a page of studies, a study's runs): one thread hop, Core
selects, and the answer serialised once.

Polling clients make these the most frequent requests, so their cost per request is what
limits an API process (docs/service.md, Load). Measured with cProfile under load, most of
a small GET's CPU time went to three things this module avoids:

- a sync route with the session dependency crosses to the thread pool several times (the
  session's opening and closing, the handler, the response's validation): here the
  ``async`` handler does all database work in one call on the pool;
- the ORM (a Session, identity map, instance state per row): here the rows are read by Core
  selects on a plain connection (read-only: on SQLite it never waits for a writer, on
  PostgreSQL it runs in autocommit), and the read models take the rows as they come;
- FastAPI's answer for a ``response_model`` (the model dumped to a dict, validated again,
  encoded again, then ``json.dumps``): here the read model, validated once when it is
  built, is serialised straight to JSON bytes by pydantic. The routes keep their
  ``response_model`` for the OpenAPI document.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from fastapi import Response
from pydantic import BaseModel, TypeAdapter
from sqlalchemy import Connection
from starlette.concurrency import run_in_threadpool

from store.db import engine_for
from store.settings import Settings

T = TypeVar("T")


async def read(settings: Settings, work: Callable[[Connection], T]) -> T:
    """``work(connection)`` on the thread pool, on a read-only connection of its own."""

    def run() -> T:
        with engine_for(settings.database_url, readonly=True).connect() as conn:
            return work(conn)

    return await run_in_threadpool(run)


def json_answer(model: BaseModel, status_code: int = 200) -> Response:
    """``model`` (already validated) as the JSON answer, serialised once."""
    return Response(
        model.__pydantic_serializer__.to_json(model), status_code=status_code,
        media_type="application/json",
    )


_LISTS: dict[type[BaseModel], TypeAdapter[Any]] = {}


def json_list(item: type[BaseModel], models: list[Any]) -> Response:
    """A list of read models of one type as the JSON answer, serialised once."""
    adapter = _LISTS.get(item)
    if adapter is None:
        adapter = _LISTS[item] = TypeAdapter(list[item])  # type: ignore[valid-type]
    return Response(adapter.dump_json(models), media_type="application/json")
