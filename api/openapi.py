"""The OpenAPI document as the API really answers: the whole study document as the body of
the endpoints that take one, our error body instead of FastAPI's validation error, the
error statuses each operation can give, the key as a security scheme, and the media types
of the answers that are not JSON. Generated clients (the dashboard's) type all of them.
"""

from __future__ import annotations

import json
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from solver.backends.document import document_schema
from store.idempotency import MAX_KEY_CHARS as MAX_IDEMPOTENCY_KEY

ERROR = "Error"
ERROR_SCHEMA: dict[str, Any] = {
    "title": ERROR,
    "type": "object",
    "required": ["detail"],
    "properties": {
        "detail": {
            "type": "object",
            "required": ["field", "message", "hint"],
            "properties": {
                "field": {"anyOf": [{"type": "string"}, {"type": "null"}],
                          "description": "the offending field, dotted (factors.0.high)"},
                "message": {"type": "string", "description": "what is wrong"},
                "hint": {"anyOf": [{"type": "string"}, {"type": "null"}],
                         "description": "how to put it right"},
            },
        }
    },
}
STATUS_TEXT = {
    "400": "The body could not be read",
    "401": "No valid API key",
    "403": "The caller's role does not allow this",
    "404": "No such resource (or another owner's)",
    "409": "The resource is in a state that does not allow this",
    "413": "The request body (or the zip asked for) is larger than the limit",
    "422": "A field is invalid (named in detail.field)",
    "429": "A quota of the caller is used up (see Retry-After)",
    "503": "The database is busy or the service not ready (see Retry-After)",
}
# Operations that answer 409 (a state conflict) or 429 (an owner's quota).
CONFLICTS = {
    ("post", "/studies/{study_id}/runs/{run_no}/cancel"),
    ("post", "/studies/{study_id}/runs/{run_no}/retry"),
    ("post", "/studies/{study_id}/analysis"),
    ("post", "/studies/{study_id}/criteria"),
    ("delete", "/keys/{prefix}"),
    # an investigation's report before it is done; a confirmation before any analysis
    ("get", "/studies/{study_id}/discrepancies/{discrepancy_id}/report.html"),
    ("get", "/studies/{study_id}/measurements/{measurement_id}/confirmation"),
}
# Every creating operation that takes an Idempotency-Key (api/idempotent.py) also answers
# 409 (what the key created was deleted; for /keys, the key exists but its secret is not
# answered again) and may carry Idempotent-Replayed.
REPLAYED_HEADER = {
    "Idempotent-Replayed": {
        "schema": {"type": "string", "enum": ["true"]},
        "description": "present when the answer replays the request that first used the "
        "Idempotency-Key (nothing was created)",
    }
}
# Operations an admin key may do more of (403 for a user key).
ROLES = {("post", "/keys")}
QUOTAS = {
    ("post", "/studies"),
    ("post", "/studies/{study_id}/clone"),
    ("post", "/studies/{study_id}/runs/{run_no}/retry"),
    ("get", "/studies/{study_id}/events"),
}
MEDIA = {
    ("get", "/studies/{study_id}/events"): "text/event-stream",
    ("get", "/studies/{study_id}/runs/{run_no}/files.zip"): "application/zip",
    ("get", "/studies/{study_id}/report.html"): "text/html",
    ("get", "/studies/{study_id}/discrepancy/report.html"): "text/html",
    ("get", "/studies/{study_id}/discrepancies/{discrepancy_id}/report.html"): "text/html",
}
PUBLIC = {"/health", "/ready"}
SECURITY_SCHEMES = {
    "ApiKey": {"type": "apiKey", "in": "header", "name": "X-API-Key"},
    "Bearer": {"type": "http", "scheme": "bearer"},
}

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
        comps.pop("HTTPValidationError", None)
        comps.pop("ValidationError", None)
        comps[ERROR] = ERROR_SCHEMA
        schema["components"]["securitySchemes"] = SECURITY_SCHEMES
        for path, ops in schema["paths"].items():
            for method, op in ops.items():
                _operation(path, method, op)
        app.openapi_schema = schema
    return app.openapi_schema


def _operation(path: str, method: str, op: dict[str, Any]) -> None:
    """Declare the statuses ``op`` answers besides its success, all with the error body."""
    responses: dict[str, Any] = op.setdefault("responses", {})
    media = MEDIA.get((method, path))
    if media is not None:
        for status, ok in responses.items():
            if status.startswith("2"):
                ok["content"] = {media: {"schema": {"type": "string"}}}
    idempotent = any(p["name"] == "Idempotency-Key" for p in op.get("parameters", []))
    if idempotent:
        for status, ok in responses.items():
            if status.startswith("2"):
                ok["headers"] = REPLAYED_HEADER
        for param in op.get("parameters", []):
            if param["name"] == "Idempotency-Key":  # the bounds the route checks
                param["schema"] = {"type": "string", "minLength": 1,
                                   "maxLength": MAX_IDEMPOTENCY_KEY, "pattern": "^[ -~]+$"}
    codes = set()
    if path not in PUBLIC:
        op["security"] = [{"ApiKey": []}, {"Bearer": []}]
        codes |= {"401", "422", "503"}
    if "{" in path:
        codes |= {"404", "422"}
    if op.get("parameters"):
        codes.add("422")
    if "requestBody" in op:
        codes |= {"400", "413", "422"}
    if (method, path) in CONFLICTS or idempotent:
        codes.add("409")
    if (method, path) in QUOTAS:
        codes.add("429")
    if (method, path) in ROLES:
        codes.add("403")
    if (method, path) in MEDIA and MEDIA[(method, path)] == "application/zip":
        codes.add("413")
    if path == "/ready":
        codes.add("503")
    ref = {"$ref": f"#/components/schemas/{ERROR}"}
    for code in sorted(codes):
        answer: dict[str, Any] = {
            "description": STATUS_TEXT[code],
            "content": {"application/json": {"schema": ref}},
        }
        if code in ("429", "503"):
            answer["headers"] = {
                "Retry-After": {"schema": {"type": "integer"}, "description": "seconds"}
            }
        if path == "/ready" and code == "503":
            answer["content"] = {"application/json": {"schema": {"type": "object"}}}
        responses[code] = answer
