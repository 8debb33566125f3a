"""Routes that authenticate before they read the request body.

FastAPI parses a JSON body before it resolves dependencies, so a request without a key and
with a broken body was answered 422 (and a caller without a key learnt how the body is
checked). Routes of this class that depend on the caller resolve the caller first: no key,
no parsing, 401.
"""

from __future__ import annotations

from collections.abc import Callable, Coroutine
from typing import Any

from fastapi import Request, Response
from fastapi.dependencies.models import Dependant
from fastapi.routing import APIRoute

from api.deps import caller, get_principal


def _needs_principal(dependant: Dependant) -> bool:
    return any(
        d.call is get_principal or _needs_principal(d) for d in dependant.dependencies
    )


class AuthFirstRoute(APIRoute):
    """An API route whose caller is authenticated before its body is parsed."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()
        if not _needs_principal(self.dependant):
            return handler

        async def authenticated(request: Request) -> Response:
            await caller(request)
            return await handler(request)

        return authenticated
