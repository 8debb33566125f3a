"""The FastAPI application factory.

``create_app(settings)`` builds a fresh app per settings object, so tests run real apps on
throwaway databases side by side; ``demdoe serve`` builds one from the environment.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from api import errors, outage
from api.finite import FiniteNumbers
from api.limits import BodySizeLimit
from api.routes import events, health, results, runs, schedules, studies
from solver import __version__
from solver.study import Study
from store.dispatch import client
from store.migrate import upgrade
from store.settings import Settings, get_settings

# Endpoints whose JSON body is a study document (taken as a mapping, validated as the CLI
# validates a file, so errors name the document's fields).
STUDY_BODY_PATHS = ("/studies", "/studies/preview")


def create_app(settings: Settings | None = None, *, migrate: bool = True) -> FastAPI:
    settings = settings or get_settings()
    if migrate:
        upgrade(settings.database_url)
    app = FastAPI(
        title="demdoe",
        version=__version__,
        description="Design-of-experiments optimisation service for DEM machine studies.",
    )
    app.state.settings = settings
    app.state.tasks = client(settings)
    errors.install(app)
    outage.install(app)
    for module in (studies, runs, results, events, schedules, health):
        app.include_router(module.router)
    app.add_middleware(FiniteNumbers)  # inside the size limit: it buffers the body
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_upload_bytes)

    def openapi() -> dict[str, Any]:
        """OpenAPI with the study document's schema, which the bodies refer to."""
        if app.openapi_schema is None:
            schema = get_openapi(title=app.title, version=app.version, routes=app.routes,
                                 description=app.description)
            study = Study.model_json_schema(ref_template="#/components/schemas/{model}")
            comps = schema.setdefault("components", {}).setdefault("schemas", {})
            comps.update(study.pop("$defs", {}))
            comps["Study"] = study
            ref = {"$ref": "#/components/schemas/Study"}
            for path in STUDY_BODY_PATHS:
                body = schema["paths"][path]["post"]["requestBody"]
                body["content"]["application/json"]["schema"] = ref
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
    return app
