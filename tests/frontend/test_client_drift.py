"""The dashboard's typed client is generated from the API's schema; this fails on drift.

The committed frontend/src/api/schema.d.ts must equal what openapi-typescript makes of the
live app's ``app.openapi()``. When the API changes: ``cd frontend && npm run gen``.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from api.app import create_app
from tests.frontend.conftest import FRONTEND


def test_generated_client_matches_the_api(node: str, tmp_path: Path) -> None:
    schema = tmp_path / "openapi.json"
    schema.write_text(json.dumps(create_app(migrate=False).openapi(), sort_keys=True))
    r = subprocess.run(
        [node, "scripts/gen-client.mjs", "--check", "--schema", str(schema)],
        cwd=FRONTEND, capture_output=True, text=True, timeout=120,
    )
    assert r.returncode == 0, r.stderr or r.stdout


def test_the_check_sees_a_changed_api(node: str, tmp_path: Path) -> None:
    doc = create_app(migrate=False).openapi()
    # a new field in a response body, as another branch might add
    doc["components"]["schemas"]["StudyOut"]["properties"]["verdict"] = {"type": "string"}
    schema = tmp_path / "openapi.json"
    schema.write_text(json.dumps(doc, sort_keys=True))
    r = subprocess.run(
        [node, "scripts/gen-client.mjs", "--check", "--schema", str(schema)],
        cwd=FRONTEND, capture_output=True, text=True, timeout=120,
    )
    assert r.returncode == 1
    assert "npm run gen" in r.stderr
