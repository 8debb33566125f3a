"""Request dependencies: settings, a database session, the caller, the task client."""

from __future__ import annotations

import hashlib
import time
from collections.abc import Iterator
from typing import Annotated

from celery import Celery
from fastapi import Depends, HTTPException, Request, status
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from store.db import session_scope
from store.keys import Principal, authenticate, note_use
from store.settings import Settings


async def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


async def get_tasks(request: Request) -> Celery:
    app: Celery = request.app.state.tasks
    return app


def get_session(
    request: Request, settings: Annotated[Settings, Depends(get_settings)]
) -> Iterator[Session]:
    """One session per request; committed when the handler returns without error.

    The dependency is function-scoped (``SessionDep``): its commit runs when the handler
    returns and before the response is sent, so a commit that fails is the client's 500,
    never a 201 for something that does not exist, and a client that reads right after a
    write sees it. Reads (GET) get a reader session that never waits for writers on SQLite.
    """
    readonly = request.method in ("GET", "HEAD")
    with session_scope(settings.database_url, readonly=readonly) as session:
        yield session


def principal_of(request: Request) -> Principal:
    """The key's owner, looked up once per request (kept on ``request.state``); a missing or
    wrong key is 401 (never a hint which part was wrong)."""
    cached: Principal | None = getattr(request.state, "principal", None)
    if cached is not None:
        return cached
    key = request.headers.get("x-api-key")
    authorization = request.headers.get("authorization")
    if key is None and authorization and authorization.lower().startswith("bearer "):
        key = authorization[7:].strip()
    principal = None
    if key and len(key) <= MAX_KEY_CHARS:
        principal = _recent(request, key)
    if principal is None and key and len(key) <= MAX_KEY_CHARS:
        settings: Settings = request.app.state.settings
        with session_scope(settings.database_url, readonly=True) as session:
            principal = authenticate(session, key)
        if principal is not None:
            _remember(request, key, principal)
            note_use(settings.database_url, principal)  # a write at most once a minute
    if principal is None:
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            detail={"field": "X-API-Key", "message": "a valid API key is required", "hint": None},
            headers={"WWW-Authenticate": "Bearer"},
        )
    request.state.principal = principal
    return principal


async def get_principal(request: Request) -> Principal:
    """The caller (see :func:`principal_of`); the OpenAPI declares the key as a security
    scheme (``X-API-Key`` or ``Authorization: Bearer``).

    The trivial dependencies are ``async`` so that they run on the event loop: each sync
    one costs a hop to the thread pool, which was most of a small GET's CPU time.
    """
    return await caller(request)


async def caller(request: Request) -> Principal:
    """:func:`principal_of` without leaving the event loop when the key was just seen."""
    cached: Principal | None = getattr(request.state, "principal", None)
    if cached is not None:
        return cached
    key = request.headers.get("x-api-key")
    if key is not None and len(key) <= MAX_KEY_CHARS and (found := _recent(request, key)):
        request.state.principal = found
        return found
    return await run_in_threadpool(principal_of, request)


MAX_KEY_CHARS = 200
"""Longer than any key we issue; a longer header is refused without a database query."""
KEY_CACHE_S = 2.0
"""How long a checked key is trusted without the database: a revoked key works at most this
much longer, and a client polling many times a second costs one key lookup per period."""
KEY_CACHE_SIZE = 4096


def _recent(request: Request, key: str) -> Principal | None:
    cache: dict[str, tuple[Principal, float]] = getattr(request.app.state, "keys_seen", {})
    hit = cache.get(hashlib.sha256(key.encode()).hexdigest())
    if hit is not None and hit[1] > time.monotonic():
        return hit[0]
    return None


def _remember(request: Request, key: str, principal: Principal) -> None:
    cache: dict[str, tuple[Principal, float]] | None = getattr(
        request.app.state, "keys_seen", None
    )
    if cache is None or len(cache) >= KEY_CACHE_SIZE:
        cache = request.app.state.keys_seen = {}
    cache[hashlib.sha256(key.encode()).hexdigest()] = (
        principal, time.monotonic() + KEY_CACHE_S
    )


SettingsDep = Annotated[Settings, Depends(get_settings)]
SessionDep = Annotated[Session, Depends(get_session, scope="function")]
PrincipalDep = Annotated[Principal, Depends(get_principal)]
TasksDep = Annotated[Celery, Depends(get_tasks)]
