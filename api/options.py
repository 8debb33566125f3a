"""``OPTIONS`` answered for every path the API serves: 204 with ``Allow`` listing its methods.

Without it an ``OPTIONS`` request is 405 (no route declares the method), which tells a
client nothing about what the path accepts.
"""

from __future__ import annotations

from starlette.routing import Match, Router
from starlette.types import ASGIApp, Receive, Scope, Send


class AllowOptions:
    def __init__(self, app: ASGIApp, router: Router) -> None:
        self.app = app
        self.router = router

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["method"] != "OPTIONS":
            await self.app(scope, receive, send)
            return
        probe = dict(scope)
        methods: set[str] = set()
        for method in ("GET", "POST", "PUT", "PATCH", "DELETE"):
            probe["method"] = method
            for route in self.router.routes:
                match, _ = route.matches(probe)
                if match is Match.FULL:
                    methods.add(method)
                    break
        if not methods:
            await self.app(scope, receive, send)
            return
        if "GET" in methods:
            methods.add("HEAD")
        allow = ", ".join(sorted(methods | {"OPTIONS"}))
        await send(
            {
                "type": "http.response.start",
                "status": 204,
                "headers": [(b"allow", allow.encode())],
            }
        )
        await send({"type": "http.response.body", "body": b""})
