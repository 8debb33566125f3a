"""``demdoe up`` supervises: a part that died is restarted (with backoff and a log line),
everything stops only when asked or when a part keeps dying. Real processes throughout."""

from __future__ import annotations

import contextlib
import io
import os
import signal
import socket
import subprocess
import sys
import uuid
from pathlib import Path

import httpx
import pytest

from api.supervisor import Part, Supervisor
from tests.service.conftest import REDIS_URL
from tests.service.helpers import ROOT, wait_for

pytestmark = pytest.mark.timeout(360)


def test_a_part_that_keeps_dying_stops_everything_after_backoff() -> None:
    log = io.StringIO()
    flaky = Part("flaky", [sys.executable, "-c", "import sys; sys.exit(3)"])
    steady = Part("steady", [sys.executable, "-c", "import time; time.sleep(120)"])
    sup = Supervisor([steady, flaky], backoff_s=0.05, max_deaths=3, window_s=30, poll_s=0.02,
                     grace_s=5, log=log)
    assert sup.run() == 1
    text = log.getvalue()
    assert "flaky exited with status 3; restarting in 0.05 s" in text
    assert "flaky exited with status 3; restarting in 0.1 s" in text  # the backoff doubles
    assert text.count("flaky restarted") == 2 and "flaky died 3 times" in text
    assert "steady" not in text and steady.restarts == 0
    assert steady.proc is not None and steady.proc.returncode is not None  # stopped with all


def _children(pid: int) -> list[int]:
    out: list[int] = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        out += [int(c) for c in (task / "children").read_text().split()]
    return out


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _simulation_worker(up: int) -> int | None:
    return next((c for c in _children(up) if "--queues simulation" in _cmdline(c)), None)


def test_demdoe_up_restarts_a_killed_worker_and_keeps_the_api(tmp_path: Path) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {
        **os.environ,
        "DEMDOE_DATABASE_URL": f"sqlite:///{tmp_path / 'demdoe.db'}",
        "DEMDOE_REDIS_URL": REDIS_URL,
        "DEMDOE_RUNS_ROOT": str(tmp_path / "runs"),
        "DEMDOE_QUEUE_PREFIX": f"demdoe-test-up-{uuid.uuid4().hex[:8]}",
        "DEMDOE_REQUIRE_SOLVER": "0",
        "DEMDOE_BEAT_INTERVAL_S": "5",
        "PYTHONPATH": str(ROOT),
    }
    logfile = tmp_path / "up.log"
    with logfile.open("wb") as log:
        up = subprocess.Popen(
            [sys.executable, "-m", "api.cli", "up", "--port", str(port), "--concurrency", "1"],
            env=env, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT, start_new_session=True,
        )
    url = f"http://127.0.0.1:{port}/health"

    def api_up() -> bool:
        try:
            return httpx.get(url, timeout=2).status_code == 200
        except httpx.HTTPError:
            return False

    try:
        wait_for(api_up, 150, "the API under demdoe up")  # a loaded machine starts slowly
        first = wait_for(lambda: _simulation_worker(up.pid), 90, "the simulation worker")
        os.kill(first, signal.SIGKILL)
        wait_for(
            lambda: "simulation worker restarted" in logfile.read_text(errors="replace"),
            30, "the restart log line",
        )
        text = logfile.read_text(errors="replace")
        assert "simulation worker exited with status -9; restarting in 1 s" in text
        second = wait_for(lambda: _simulation_worker(up.pid), 30, "a new simulation worker")
        assert second != first and up.poll() is None and api_up()
        up.send_signal(signal.SIGTERM)
        assert up.wait(timeout=60) == 0
        assert not api_up()
    finally:
        if up.poll() is None:
            up.kill()
        # anything left of the group this test started (the killed worker's pool)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(up.pid, signal.SIGKILL)
