"""The API serves the dashboard's bundle at / (one port for both), and only its files."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.testclient import TestClient

from api import static


def _app(dist: Path) -> TestClient:
    app = FastAPI()
    static.install(app, dist)
    return TestClient(app)


def test_index_and_assets_are_served(tmp_path: Path) -> None:
    (tmp_path / "assets").mkdir()
    (tmp_path / "index.html").write_text("<!doctype html><title>demdoe</title>")
    (tmp_path / "assets" / "index-abc.js").write_text("console.log(1)")
    (tmp_path / "secret.txt").write_text("not an asset")
    client = _app(tmp_path)
    page = client.get("/")
    assert page.status_code == 200 and "<title>demdoe</title>" in page.text
    js = client.get("/assets/index-abc.js")
    assert js.status_code == 200 and js.text == "console.log(1)"
    assert "immutable" in js.headers["cache-control"]
    # only files the build wrote into assets/, never a path built from the URL
    for probe in ("/assets/..%2Fsecret.txt", "/assets/../secret.txt", "/assets/missing.js"):
        r = client.get(probe)
        assert r.status_code == 404, probe
        assert "not an asset" not in r.text


def test_unbuilt_dashboard_says_how_to_build_it(tmp_path: Path) -> None:
    r = _app(tmp_path / "nowhere").get("/")
    assert r.status_code == 503
    assert "scripts/frontend.sh" in r.text


def test_the_app_serves_the_built_bundle_outside_its_schema() -> None:
    from api.app import create_app

    app = create_app(migrate=False)
    paths = app.openapi()["paths"]
    assert "/" not in paths and "/assets/{name}" not in paths
    r = TestClient(app).get("/")
    assert r.status_code == 200, "the dashboard is not built: bash scripts/frontend.sh"
    assert '<div id="root">' in r.text
