"""The dashboard's checks need its npm packages and its build (bash scripts/frontend.sh).

``dashboard_up`` is the one real ``demdoe up`` the browser runs share (module-scoped: every
browser test of a module talks to the same API, workers and database), and ``run_browser``
the one way a browser script is run against it.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from tests.service.helpers import wait_for

ROOT = Path(__file__).resolve().parents[2]
FRONTEND = ROOT / "frontend"
SHOTS = ROOT / "out" / "dashboard-e2e"
"""Where the browser runs write their screenshots (one PNG per page) and logs."""


@pytest.fixture(scope="session")
def node() -> str:
    path = shutil.which("node")
    if path is None or not (FRONTEND / "node_modules").is_dir():
        pytest.fail("Node.js and the dashboard's packages are needed: bash scripts/frontend.sh")
    return path


@pytest.fixture(scope="session")
def chromium() -> str:
    path = shutil.which("chromium")
    if path is None:
        pytest.fail("Debian's chromium is needed: bash scripts/frontend.sh --dev")
    return path


@dataclass(frozen=True)
class Dashboard:
    """A running ``demdoe up``: its URL, a user key for it and the environment it runs in."""

    url: str
    key: str
    env: dict[str, str]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def dashboard_up(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Dashboard]:
    """The real ``demdoe up``: the API (serving the built dashboard at /), a simulation worker
    (two slots), an analysis worker and beat, on Redis (own queue prefix) and a throwaway
    SQLite database."""
    if not (FRONTEND / "dist" / "index.html").is_file():
        pytest.fail("the dashboard is not built: bash scripts/frontend.sh")
    base = tmp_path_factory.mktemp("dash")
    env = dict(os.environ)
    env.update(
        {
            "DEMDOE_DATABASE_URL": f"sqlite:///{base / 'demdoe.db'}",
            "DEMDOE_REDIS_URL": os.environ.get("DEMDOE_TEST_REDIS_URL", "redis://127.0.0.1:6379/0"),
            "DEMDOE_RUNS_ROOT": str(base / "runs"),
            "DEMDOE_QUEUE_PREFIX": f"dash{uuid.uuid4().hex[:8]}",
            "DEMDOE_REQUIRE_SOLVER": "0",
            "PYTHONPATH": str(ROOT),
        }
    )
    key = subprocess.run(
        [sys.executable, "-m", "api.cli", "apikey", "create", "--owner", "e2e"],
        env=env, cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout.strip()
    port = _free_port()
    log = (base / "up.log").open("wb")
    proc = subprocess.Popen(
        [sys.executable, "-m", "api.cli", "up", "--port", str(port), "--concurrency", "2"],
        env=env, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"

    def ready() -> bool:
        assert proc.poll() is None, (base / "up.log").read_text(errors="replace")[-3000:]
        try:
            return httpx.get(f"{url}/ready", timeout=2).status_code == 200
        except httpx.HTTPError:
            return False

    try:
        wait_for(ready, 90, "demdoe up to answer /ready", step=0.5)
        yield Dashboard(url, key, env)
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
        log.close()


def run_browser(
    script: str, up: Dashboard, node: str, chromium: str, timeout_s: float
) -> set[str]:
    """Run ``frontend/e2e/<script>`` against ``up`` and fail unless it passes; the pages it
    screenshotted (stems of the PNGs it wrote, not those an earlier run left). Its log goes to
    SHOTS/<name>.log, so a run stopped by the timeout still shows how far it got."""
    SHOTS.mkdir(parents=True, exist_ok=True)
    log = SHOTS / f"{Path(script).stem}.log"
    started = time.time()
    with log.open("w") as out:
        try:
            r = subprocess.run(
                [node, f"e2e/{script}"],
                cwd=FRONTEND,
                env={**up.env, "E2E_URL": up.url, "E2E_KEY": up.key, "E2E_SHOTS": str(SHOTS),
                     "E2E_CHROMIUM": chromium},
                stdout=out, stderr=subprocess.STDOUT, timeout=timeout_s,
            )
        except subprocess.TimeoutExpired:
            pytest.fail(f"{script} took over {timeout_s} s:\n{log.read_text()[-4000:]}")
    text = log.read_text()
    print(text)
    assert r.returncode == 0, text[-6000:]
    return {p.stem for p in SHOTS.glob("*.png") if p.stat().st_mtime >= started - 1}
