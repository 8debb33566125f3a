"""The API serves the dashboard's bundle at / (one port for both), and only its files; the
build keeps Plotly off the first page."""

from __future__ import annotations

from pathlib import Path

import pytest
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


def test_plotly_is_a_chunk_of_its_own_off_the_first_page() -> None:
    """Plotly (most of the bundle) loads with the first plot, never with the first page."""
    from bench.frontend import DIST, bundle_sizes

    if not (DIST / "index.html").is_file():
        pytest.fail("the dashboard is not built: bash scripts/frontend.sh")
    sizes = bundle_sizes()
    assert sizes["plot_chunk_gzip"] > 0, sorted(sizes["lazy_chunks_gzip"])
    first = [DIST / f for f in sizes["first_page_files"]]
    assert not any(f.name.startswith("plotly") for f in first), sizes["first_page_files"]
    plotly = next(p for p in (DIST / "assets").glob("plotly*.js"))
    # a string of Plotly's own code, not merely the chunk's name the entry imports it by
    marker = "PLOTLYENV"
    assert marker in plotly.read_text(errors="replace")
    for f in first:
        assert marker not in f.read_text(errors="replace"), f.name


def test_the_setting_names_the_bundle_an_installed_package_serves(tmp_path: Path) -> None:
    """An installed package has no frontend/dist beside it: DEMDOE_DASHBOARD_DIR (the API
    image sets it) names the bundle create_app serves."""
    from api.app import create_app
    from store.settings import Settings

    dist = tmp_path / "bundle"
    (dist / "assets").mkdir(parents=True)
    (dist / "index.html").write_text("<!doctype html><title>from the setting</title>")
    (dist / "assets" / "index-xyz.js").write_text("console.log(2)")
    settings = Settings(database_url=f"sqlite:///{tmp_path}/demdoe.db", dashboard_dir=dist)
    client = TestClient(create_app(settings, migrate=False))
    assert "from the setting" in client.get("/").text
    assert client.get("/assets/index-xyz.js").text == "console.log(2)"
