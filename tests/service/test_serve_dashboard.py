"""The README's first command leaves the dashboard being served: scripts/serve_dashboard.sh
(the demo's last step) starts `demdoe up` in the background on a database of its own, with
an admin key to sign in with; run again it replaces its server; --stop leaves nothing running.
"""

from __future__ import annotations

import os
import socket
import subprocess
import uuid
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "serve_dashboard.sh"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _processes_with(marker: str) -> list[int]:
    """Processes whose environment holds ``marker`` (every one `demdoe up` started has it)."""
    found = []
    for environ in Path("/proc").glob("[0-9]*/environ"):
        try:
            if marker.encode() in environ.read_bytes():
                found.append(int(environ.parent.name))
        except OSError:
            continue
    return found


def test_the_demo_leaves_the_dashboard_served_and_stops_it(tmp_path: Path) -> None:
    port = _free_port()
    env = dict(os.environ, DEMDOE_DEMO_DASHBOARD=str(tmp_path / "dashboard"),
               DEMDOE_DEMO_PORT=str(port),
               DEMDOE_QUEUE_PREFIX=f"demdoe-test-demo-{uuid.uuid4().hex[:8]}")
    for name in ("DEMDOE_DATABASE_URL", "DEMDOE_RUNS_ROOT", "DEMDOE_DASHBOARD_DIR"):
        env.pop(name, None)

    def script(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(["bash", str(SCRIPT), *args], env=env, capture_output=True,
                              text=True, timeout=120)

    pidfile = tmp_path / "dashboard" / "demdoe-up.pid"
    try:
        first = script()
        assert first.returncode == 0, first.stderr
        assert f"http://127.0.0.1:{port}/" in first.stdout
        key = (tmp_path / "dashboard" / "api-key.txt").read_text().strip()
        assert (tmp_path / "dashboard" / "api-key.txt").stat().st_mode & 0o077 == 0
        base = f"http://127.0.0.1:{port}"
        page = httpx.get(f"{base}/", timeout=10)
        # the dashboard itself when built (the suite builds it), else the page that says how
        assert page.status_code == (200 if (ROOT / "frontend" / "dist" / "index.html").is_file()
                                    else 503), page.text[:200]
        assert "demdoe" in page.text
        me = httpx.get(f"{base}/studies?limit=1", headers={"X-API-Key": key}, timeout=10)
        assert me.status_code == 200 and me.json()["total"] == 0
        assert (tmp_path / "dashboard" / "demdoe.db").is_file()  # its own database
        old = int(pidfile.read_text())

        again = script()  # replaces its own server; the key is kept
        assert again.returncode == 0, again.stderr
        new = int(pidfile.read_text())
        assert new != old and not _alive(old)
        assert (tmp_path / "dashboard" / "api-key.txt").read_text().strip() == key
        assert httpx.get(f"{base}/studies?limit=1", headers={"X-API-Key": key},
                         timeout=10).status_code == 200

        taken = subprocess.run(  # the port answers, but not for a server of this directory
            ["bash", str(SCRIPT)], env=dict(env, DEMDOE_DEMO_DASHBOARD=str(tmp_path / "other")),
            capture_output=True, text=True, timeout=60)
        assert taken.returncode == 1
        assert taken.stderr.count("\n") == 1 and f"port {port}" in taken.stderr

        stopped = script("--stop")
        assert stopped.returncode == 0 and not _alive(new) and not pidfile.exists()
        # every process `demdoe up` started ended with it: nothing answers on the port
        try:
            httpx.get(f"{base}/health", timeout=2)
            answered = True
        except httpx.HTTPError:
            answered = False
        assert not answered
        assert _processes_with(env["DEMDOE_QUEUE_PREFIX"]) == []
    finally:
        script("--stop")
