"""The web dashboard's built bundle, served by the API itself at ``/``.

``demdoe up`` (and ``demdoe serve``) then give API and dashboard on one port, with no CDN
and nothing fetched at run time. The dashboard routes in the URL's fragment (``/#/studies``),
so its pages never collide with the API's paths. Only files inside the bundle's directory
are served: the asset name from the URL is looked up among the files the build wrote,
never joined into a path.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI, HTTPException, status
from fastapi.responses import FileResponse, HTMLResponse

# frontend/dist, written by `bash scripts/frontend.sh` (npm run build)
DIST = Path(__file__).resolve().parents[1] / "frontend" / "dist"

NOT_BUILT = (
    "<!doctype html><html lang='en'><head><meta charset='utf-8'><title>demdoe</title></head>"
    "<body><h1>demdoe</h1><p>The dashboard is not built on this machine: run "
    "<code>bash scripts/frontend.sh</code>. The API is at <a href='/docs'>/docs</a>.</p>"
    "</body></html>"
)


def install(app: FastAPI, dist: Path = DIST) -> None:
    """Add ``/`` (the dashboard's page) and ``/assets/{name}`` (its hashed files)."""

    def assets() -> dict[str, Path]:
        folder = dist / "assets"
        if not folder.is_dir():
            return {}
        return {p.name: p for p in folder.iterdir() if p.is_file()}

    @app.get("/", include_in_schema=False, response_model=None)
    def dashboard() -> FileResponse | HTMLResponse:
        index = dist / "index.html"
        if not index.is_file():
            return HTMLResponse(NOT_BUILT, status_code=status.HTTP_503_SERVICE_UNAVAILABLE)
        return FileResponse(index, headers={"Cache-Control": "no-cache"})

    @app.get("/assets/{name}", include_in_schema=False)
    def asset(name: str) -> FileResponse:
        path = assets().get(name)
        if path is None:
            raise HTTPException(
                status.HTTP_404_NOT_FOUND,
                detail={"field": "asset", "message": "no such asset", "hint": None},
            )
        # names carry a content hash, so a browser may keep them for good
        return FileResponse(path, headers={"Cache-Control": "public, max-age=31536000, immutable"})
