"""A database that does not answer is 503, not 500: the request may simply be tried again.

SQLAlchemy raises ``OperationalError`` for a lost or refused connection (PostgreSQL down or
restarting, SQLite unable to open its file); nothing about the request was wrong and
nothing was stored (the request's transaction rolled back). The answer names no host:
what is unreachable is the operator's business, ``/ready`` tells which part.
"""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from sqlalchemy.exc import OperationalError

RETRY_AFTER_S = 5


def install(app: FastAPI) -> None:
    @app.exception_handler(OperationalError)
    async def _database_unavailable(_: Request, __: OperationalError) -> JSONResponse:
        return JSONResponse(
            status_code=503,
            headers={"Retry-After": str(RETRY_AFTER_S)},
            content={
                "detail": {
                    "field": None,
                    "message": "the database is not available",
                    "hint": f"nothing was stored; try again in {RETRY_AFTER_S} s",
                }
            },
        )
