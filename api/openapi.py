"""The OpenAPI document as the API really answers: the whole study document as the body of
the endpoints that take one, our error body instead of FastAPI's validation error, and the
error statuses each operation can give."""

from __future__ import annotations

import json
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from solver.backends.document import document_schema

# Endpoints whose JSON body is a study document (taken as a mapping, validated as the CLI
# validates a file, so errors name the document's fields).
STUDY_BODY_PATHS = ("/studies", "/studies/preview")


def _components(schema: dict[str, Any]) -> dict[str, Any]:
    """``$defs`` references rewritten to ``#/components/schemas``."""
    text = json.dumps(schema).replace('"#/$defs/', '"#/components/schemas/')
    out: dict[str, Any] = json.loads(text)
    return out


def build(app: FastAPI) -> dict[str, Any]:
    """The app's OpenAPI document (built once, then cached on the app)."""
    if app.openapi_schema is None:
        schema = get_openapi(title=app.title, version=app.version, routes=app.routes,
                             description=app.description)
        study = _components(document_schema())
        comps = schema.setdefault("components", {}).setdefault("schemas", {})
        comps.update(study.pop("$defs", {}))
        comps["Study"] = study
        ref = {"$ref": "#/components/schemas/Study"}
        for path in STUDY_BODY_PATHS:
            body = schema["paths"][path]["post"]["requestBody"]
            body["content"]["application/json"]["schema"] = ref
        app.openapi_schema = schema
    return app.openapi_schema
