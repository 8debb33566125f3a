"""Liveness (the process answers) and readiness (it can do its job: DB, Redis, solver)."""

from __future__ import annotations

from typing import Any

import redis
from fastapi import APIRouter
from fastapi.responses import JSONResponse
from sqlalchemy import text

from api.deps import SettingsDep
from store.db import engine_for
from store.settings import Settings

router = APIRouter(tags=["health"])


@router.get("/health", summary="Liveness: the API process is up")
def health() -> dict[str, str]:
    return {"status": "ok"}


def _check_db(settings: Settings) -> dict[str, Any]:
    try:
        with engine_for(settings.database_url).connect() as conn:
            conn.execute(text("SELECT 1"))
        return {"ok": True}
    except Exception as err:  # a short reason, no host or credentials from the URL
        return {"ok": False, "error": f"{type(err).__name__}: the database does not answer"}


def _check_redis(settings: Settings) -> dict[str, Any]:
    try:
        client = redis.Redis.from_url(
            settings.redis_url, socket_timeout=2, socket_connect_timeout=2
        )
        try:
            client.ping()
        finally:
            client.close()
        return {"ok": True}
    except Exception as err:
        return {"ok": False, "error": f"{type(err).__name__}: the broker does not answer"}


def _check_solver(settings: Settings) -> dict[str, Any]:
    """The binary the runs will use, found as the runs find it (``DEMDOE_LIGGGHTS`` or the
    cached build for the current sources: :func:`solver.dem.binary.liggghts_binary`)."""
    from solver.dem.binary import liggghts_binary
    from solver.errors import SimulationError

    try:
        path: str | None = str(liggghts_binary())
        error = None
    except SimulationError as err:
        path, error = None, err.one_line()
    found = path is not None
    return {
        "ok": found or not settings.require_solver,
        "found": found,
        "path": path,
        "required": settings.require_solver,
        **({"error": error} if error else {}),
    }


@router.get("/ready", summary="Readiness: database, Redis and the solver binary")
def ready(settings: SettingsDep) -> JSONResponse:
    checks = {
        "database": _check_db(settings),
        "redis": _check_redis(settings),
        "solver": _check_solver(settings),
    }
    ok = all(c["ok"] for c in checks.values())
    return JSONResponse(
        status_code=200 if ok else 503, content={"status": "ok" if ok else "not ready", **checks}
    )
