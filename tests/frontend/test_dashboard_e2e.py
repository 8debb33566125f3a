"""The dashboard end to end in real headless Chromium against a real ``demdoe up``.

``demdoe up`` here is the real one: the API (serving the built dashboard at /), a
simulation worker, an analysis worker and beat, on Redis (own queue prefix) and a throwaway
SQLite database. frontend/e2e/run.mjs drives Debian's chromium through playwright-core: sign
in, create a surrogate study, watch it complete, read ANOVA, turn a surface, change a goal
and see the optimum move, upload measured data, investigate a discrepancy (a synthetic
study), cancel a study, make a schedule with its cron previewed, create and revoke an API
key; axe-core on every page and
a keyboard walk. Screenshots of every page go to out/dashboard-e2e/.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import uuid
from collections.abc import Iterator

import httpx
import pytest

from tests.frontend.conftest import FRONTEND, ROOT
from tests.service.helpers import wait_for

SHOTS = ROOT / "out" / "dashboard-e2e"
BROWSER_RUN_S = 720
"""The whole browser run's limit: the discrepancy investigation alone simulates a few hundred
synthetic runs on the two workers (a minute or two, more on a loaded machine)."""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, str, dict[str, str]]]:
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
        yield url, key, env
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
        log.close()


@pytest.mark.timeout(BROWSER_RUN_S + 180)
def test_dashboard_end_to_end(server: tuple[str, str, dict[str, str]], node: str) -> None:
    url, key, env = server
    chromium = shutil.which("chromium")
    if chromium is None:
        pytest.fail("Debian's chromium is needed: bash scripts/frontend.sh --dev")
    if SHOTS.exists():
        shutil.rmtree(SHOTS)
    SHOTS.mkdir(parents=True)
    # the run's log goes to a file, so a run stopped by the timeout still shows how far it got
    log = SHOTS / "run.log"
    with log.open("w") as out:
        try:
            r = subprocess.run(
                [node, "e2e/run.mjs"],
                cwd=FRONTEND,
                env={**env, "E2E_URL": url, "E2E_KEY": key, "E2E_SHOTS": str(SHOTS),
                     "E2E_CHROMIUM": chromium},
                stdout=out, stderr=subprocess.STDOUT, timeout=BROWSER_RUN_S,
            )
        except subprocess.TimeoutExpired:
            pytest.fail(f"the browser run took over {BROWSER_RUN_S} s:\n{log.read_text()[-4000:]}")
    print(log.read_text())
    assert r.returncode == 0, log.read_text()[-6000:]
    pages = {p.stem for p in SHOTS.glob("*.png")}
    for page in ("signin", "signin-wrong-key", "studies", "new-study", "study-runs", "analysis",
                 "surfaces", "optimum", "optimum-moved", "measurements", "discrepancy",
                 "schedules", "keys", "connection-lost"):
        assert page in pages, f"no screenshot of {page}: {sorted(pages)}"
