"""The FastAPI application factory.

``create_app(settings)`` builds a fresh app per settings object, so tests run real apps on
throwaway databases side by side; ``demdoe serve`` builds one from the environment.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI

from api import errors, openapi, outage, static, writegate
from api.finite import FiniteNumbers
from api.limits import BodySizeLimit
from api.options import AllowOptions
from api.quotas import StreamSlots
from api.routes import (
    confirmation,
    criteria,
    discrepancy,
    events,
    health,
    keys,
    results,
    runs,
    schedules,
    studies,
)
from solver import __version__
from store.dispatch import client
from store.migrate import upgrade
from store.settings import Settings, get_settings


def create_app(settings: Settings | None = None, *, migrate: bool = True) -> FastAPI:
    settings = settings or get_settings()
    if migrate:
        upgrade(settings.database_url)
    app = FastAPI(
        title="demdoe",
        version=__version__,
        description="Design-of-experiments optimisation service for DEM machine studies.",
        docs_url="/docs" if settings.api_docs else None,
        redoc_url="/redoc" if settings.api_docs else None,
    )
    app.state.settings = settings
    app.state.tasks = client(settings)
    app.state.streams = StreamSlots(settings.max_event_streams)
    errors.install(app)
    outage.install(app)
    for module in (studies, criteria, runs, results, confirmation, events, schedules, health,
                   discrepancy, keys):
        app.include_router(module.router)
    static.install(app, settings.dashboard_dir or static.DIST)
    app.add_middleware(FiniteNumbers)  # inside the size limit: it buffers the body
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_upload_bytes)
    app.add_middleware(AllowOptions, router=app.router)
    slots = settings.max_concurrent_writes or writegate.default_slots(settings.database_url)
    app.add_middleware(writegate.WriteGate, slots=slots, wait_s=settings.write_wait_s)

    def openapi_document() -> dict[str, Any]:
        return openapi.build(app)

    app.openapi = openapi_document  # type: ignore[method-assign]
    return app
