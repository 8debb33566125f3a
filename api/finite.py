"""Non-finite numbers refused at the door: a JSON body with ``NaN``, ``Infinity`` or a
number too large for a float (``1e999``) is answered 422 before any route sees it.

Python's JSON parser accepts all three (as ``nan`` and ``inf``), pydantic's JSON-mode dump
turns them into ``null``, and PostgreSQL's JSON type refuses them: a study with an infinite
coefficient was stored, then could not be read back or sent. No quantity this service takes
(factor ranges, coefficients, noise, targets) is meaningfully infinite, so the guard applies
to every JSON body and names the first offending field, as every other 422 does.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send


def non_finite(value: Any, path: tuple[str, ...] = ()) -> Iterator[tuple[str, ...]]:
    """The paths (keys and list indexes) of every non-finite float in a parsed document."""
    if isinstance(value, float) and not math.isfinite(value):
        yield path
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from non_finite(v, (*path, str(k)))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from non_finite(v, (*path, str(i)))


def _is_json(scope: Scope) -> bool:
    for name, value in scope.get("headers", []):
        if name == b"content-type":
            media = value.split(b";")[0].strip().lower()
            return media == b"application/json" or media.endswith(b"+json")
    return False


class FiniteNumbers:
    """ASGI middleware: buffer a JSON body, check it, replay it to the app unchanged."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or not _is_json(scope):
            await self.app(scope, receive, send)
            return
        chunks: list[bytes] = []
        while True:
            msg = await receive()
            if msg["type"] != "http.request":  # the client went away
                await self.app(scope, _replay([msg]), send)
                return
            chunks.append(msg.get("body", b""))
            if not msg.get("more_body", False):
                break
        body = b"".join(chunks)
        bad = self._first_bad(body)
        if bad is not None:
            await _refuse(send, bad)
            return
        await self.app(
            scope, _replay([{"type": "http.request", "body": body, "more_body": False}], receive),
            send,
        )

    @staticmethod
    def _first_bad(body: bytes) -> str | None:
        # The parser reports each non-finite number as it meets it, so a body without one
        # (nearly every body) is not walked again: the walk, a generator and a path per
        # node of the document, cost more than parsing it. Only a body with one is walked,
        # for the first offending field in document order, as before.
        seen = _NonFinite()
        try:
            doc = json.loads(body, parse_float=seen.number, parse_constant=seen.constant)
        except ValueError:  # not JSON: the route's own parser answers
            return None
        if not seen.any:
            return None
        for path in non_finite(doc):
            return ".".join(path) or "body"
        return None


class _NonFinite:
    """``json.loads`` hooks that parse numbers as the default parser does (``float`` of the
    literal; ``NaN``, ``Infinity`` and ``-Infinity`` as ``float`` of their names) and note
    whether any was not finite (a literal beyond 1.8e308 parses as infinite)."""

    __slots__ = ("any",)

    def __init__(self) -> None:
        self.any = False

    def number(self, literal: str) -> float:
        value = float(literal)
        if not math.isfinite(value):
            self.any = True
        return value

    def constant(self, name: str) -> float:
        self.any = True
        return float(name)


def _replay(messages: list[Message], then: Receive | None = None) -> Receive:
    pending = list(messages)

    async def receive() -> Message:
        if pending:
            return pending.pop(0)
        if then is not None:
            return await then()
        return {"type": "http.disconnect"}

    return receive


async def _refuse(send: Send, field: str) -> None:
    body = json.dumps(
        {
            "detail": {
                "field": field,
                "message": "not a finite number (NaN, Infinity and numbers beyond "
                "1.8e308 are refused)",
                "hint": "give a finite number",
            }
        }
    ).encode()
    await send(
        {
            "type": "http.response.start",
            "status": 422,
            "headers": [(b"content-type", b"application/json")],
        }
    )
    await send({"type": "http.response.body", "body": body})
