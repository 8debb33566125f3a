"""Errors as the API answers them: every 4xx (and 503) body is ``{"detail": {"field",
"message", "hint"}}``.

The same three keys the CLI prints on one line, for a bad study document (our
:class:`InputError`), a bad request parameter (FastAPI's validation), an HTTP error of the
framework (404 of an unknown path, 405, a body that is not JSON) and a database that is
busy, so a client needs one error parser. Text in an answer is made encodable first: an
error must never fail to be sent because it quotes a lone surrogate.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import OperationalError
from sqlalchemy.exc import TimeoutError as PoolTimeout
from starlette.exceptions import HTTPException as StarletteHTTPException

from solver.errors import DemdoeError

BUSY_RETRY_S = 1
"""Retry-After of a 503 when the database is busy (SQLite locked, pool exhausted)."""


def _safe(value: object) -> str | None:
    if value is None:
        return None
    return str(value).encode("utf-8", "replace").decode("utf-8")


def error_body(field: object, message: object, hint: object = None) -> dict[str, Any]:
    return {"detail": {"field": _safe(field), "message": _safe(message), "hint": _safe(hint)}}


def _loc(loc: Sequence[object]) -> str:
    parts = [str(p) for p in loc]
    if parts and parts[0] in ("body", "query", "path", "header", "cookie"):
        parts = parts[1:] or parts
    return ".".join(parts)


_FIELD_OF_STATUS = {400: "body", 404: "path", 405: "method", 413: "body"}


def install(app: FastAPI) -> None:
    @app.exception_handler(DemdoeError)
    async def _demdoe_error(_: Request, err: DemdoeError) -> JSONResponse:
        return JSONResponse(status_code=422, content=error_body(err.field, err.message, err.hint))

    @app.exception_handler(RequestValidationError)
    async def _validation_error(_: Request, err: RequestValidationError) -> JSONResponse:
        errors = list(err.errors())
        first = errors[0] if errors else {"loc": (), "msg": "invalid request"}
        extra = len(errors) - 1
        body = error_body(
            _loc(first.get("loc", ())) or "body",
            str(first.get("msg", "invalid")).removeprefix("Value error, "),
            f"{extra} more problem(s) in the request" if extra else None,
        )
        return JSONResponse(status_code=422, content=body)

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(_: Request, err: StarletteHTTPException) -> JSONResponse:
        detail = err.detail
        if isinstance(detail, Mapping) and "message" in detail:
            body = error_body(detail.get("field"), detail.get("message"), detail.get("hint"))
        else:
            body = error_body(_FIELD_OF_STATUS.get(err.status_code), detail)
        return JSONResponse(status_code=err.status_code, content=body, headers=err.headers)

    @app.exception_handler(OperationalError)
    @app.exception_handler(PoolTimeout)
    async def _busy(_: Request, err: Exception) -> JSONResponse:
        return busy_response()


def busy_response() -> JSONResponse:
    """503 with ``Retry-After``: the database cannot take the request now (never a hang)."""
    return JSONResponse(
        status_code=503,
        content=error_body("database", "the database is busy", "retry after a moment"),
        headers={"Retry-After": str(BUSY_RETRY_S)},
    )
