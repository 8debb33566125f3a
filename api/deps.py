"""Request dependencies: settings, a database session, the caller, the task client."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from celery import Celery
from fastapi import Depends, Header, HTTPException, Request, status
from sqlalchemy.orm import Session

from store.db import session_scope
from store.keys import Principal, authenticate
from store.settings import Settings


def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


def get_tasks(request: Request) -> Celery:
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


def get_principal(
    session: Annotated[Session, Depends(get_session, scope="function")],
    x_api_key: Annotated[str | None, Header()] = None,
    authorization: Annotated[str | None, Header()] = None,
) -> Principal:
    """The key's owner; a missing or wrong key is 401 (never a hint which part was wrong)."""
    key = x_api_key
    if key is None and authorization and authorization.lower().startswith("bearer "):
        key = authorization[7:].strip()
    principal = authenticate(session, key) if key else None
    if principal is None:
        raise HTTPException(
            status.HTTP_401_UNAUTHORIZED,
            detail={"field": "X-API-Key", "message": "a valid API key is required", "hint": None},
            headers={"WWW-Authenticate": "Bearer"},
        )
    return principal


SettingsDep = Annotated[Settings, Depends(get_settings)]
SessionDep = Annotated[Session, Depends(get_session, scope="function")]
PrincipalDep = Annotated[Principal, Depends(get_principal)]
TasksDep = Annotated[Celery, Depends(get_tasks)]
