"""No server file through a document: every path-typed field, found by walking the schema.

The test does not list the path fields: it walks the whole document schema (the one the
OpenAPI document publishes) for fields marked as paths, puts an existing file and a missing
one into each, and asks that the two answers are the same refusal naming that field.
"""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml
from fastapi.testclient import TestClient

from api.app import create_app
from solver.backends.document import document_schema
from solver.study.paths import marked_places, path_fields
from tests.service.conftest import Service, make_settings
from tests.service.helpers import EXAMPLES, ROOT, surrogate_document


def _bases() -> list[dict[str, Any]]:
    """Valid documents of each backend: a path field is tried in every one that has it."""
    surrogate = surrogate_document()
    del surrogate["simulation"]["models"]
    liggghts: dict[str, Any] = yaml.safe_load((EXAMPLES / "chopper_smoke_study.yaml").read_text())
    return [surrogate, liggghts]


def _with_path(base: dict[str, Any], place: str, value: str) -> dict[str, Any]:
    doc = copy.deepcopy(base)
    node = doc
    *parents, last = place.split(".")
    for part in parents:
        node = node.setdefault(part, {})
    node[last] = value
    return doc


def _documents_for(place: str, value: str) -> list[dict[str, Any]]:
    schema = document_schema()
    out = []
    for base in _bases():
        doc = _with_path(base, place, value)
        if place in dict(path_fields(schema, doc)):
            out.append(doc)
    return out


def _answers(client: TestClient, headers: dict[str, str], doc: dict[str, Any]) -> list[Any]:
    out = []
    for path in ("/studies/preview", "/studies"):
        r = client.post(path, json=doc, headers=headers)
        out.append((r.status_code, r.json()))
    return out


@pytest.fixture
def secret(tmp_path: Path) -> Path:
    path = tmp_path / "secret.yaml"
    path.write_text("api_password: hunter2\nrotor_speed_rpm: 1\n")
    return path


def test_the_schema_marks_the_known_path_fields() -> None:
    places = marked_places(document_schema())
    assert {"simulation.results_csv", "simulation.run.params_file"} <= set(places)


def test_the_published_study_schema_is_the_walked_one(svc: Service) -> None:
    spec = svc.client.get("/openapi.json").json()
    study = spec["components"]["schemas"]["Study"]
    published = marked_places({**study, "components": spec["components"]})
    assert published == marked_places(document_schema())
    body = spec["paths"]["/studies"]["post"]["requestBody"]["content"]["application/json"]
    assert body["schema"] == {"$ref": "#/components/schemas/Study"}


def test_every_path_field_gives_one_answer_for_existing_and_missing_files(
    svc: Service, secret: Path, tmp_path: Path
) -> None:
    h = svc.headers("alice")
    places = marked_places(document_schema())
    assert places
    before = svc.client.get("/studies", headers=h).json()["total"]
    for place in places:
        existing = _documents_for(place, str(secret))
        missing = _documents_for(place, str(tmp_path / "no-such-file.yaml"))
        etc = _documents_for(place, "/etc/passwd")
        assert existing and len(existing) == len(missing) == len(etc), place
        for a, b, c in zip(existing, missing, etc, strict=True):
            got = _answers(svc.client, h, a)
            assert got == _answers(svc.client, h, b) == _answers(svc.client, h, c), place
            for status, body in got:
                assert status == 422, (place, body)
                assert body["detail"]["field"] == place
                assert "hunter2" not in str(body) and "api_password" not in str(body)
    assert svc.client.get("/studies", headers=h).json()["total"] == before


def test_a_data_root_confines_paths_to_it(svc: Service, secret: Path, tmp_path: Path) -> None:
    root = tmp_path / "data"
    root.mkdir()
    (root / "fit.csv").write_bytes((EXAMPLES / "reference_bbd_results.csv").read_bytes())
    settings = make_settings(
        svc.settings.database_url, tmp_path / "runs", svc.settings.queue_prefix, data_root=root
    )
    client = TestClient(create_app(settings, migrate=False))
    h = svc.headers("alice")
    inside = _documents_for("simulation.results_csv", "fit.csv")[0]
    r = client.post("/studies/preview", json=inside, headers=h)
    assert r.status_code == 200, r.text
    for outside in (str(secret), "../secret.yaml", "/etc/passwd", "no-such.csv"):
        a = client.post(
            "/studies/preview",
            json=_documents_for("simulation.results_csv", outside)[0],
            headers=h,
        )
        assert a.status_code == 422 and a.json()["detail"]["field"] == "simulation.results_csv"
    client.close()


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["validate", "{study}"], "study"),
        (
            [
                "simulate", "--rotor-speed", "2000", "--forward-speed", "1", "--clearance",
                "10", "--params", "{params}", "--out", "{out}",
            ],
            "params",
        ),
    ],
)
def test_cli_refuses_files_that_are_not_utf8_on_one_line(
    tmp_path: Path, args: list[str], field: str
) -> None:
    study = tmp_path / "study.yaml"
    study.write_bytes("name: caf\u00e9\n".encode("latin-1"))
    params = tmp_path / "params.csv"
    params.write_bytes("parameter,value,unit\nstraw_density,1,kg/m\u00b3\n".encode("latin-1"))
    argv = [a.format(study=study, params=params, out=tmp_path / "out") for a in args]
    proc = subprocess.run(
        [sys.executable, "-m", "solver.cli.main", *argv],
        capture_output=True, text=True, cwd=ROOT, timeout=120,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert f"{field}: " in lines[0] and "not UTF-8" in lines[0]
