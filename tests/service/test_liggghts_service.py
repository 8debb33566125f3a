"""The service with the real DEM backend: LIGGGHTS at smoke fidelity through a real Celery
worker over Redis (SQLite store; the store's PostgreSQL behaviour is covered elsewhere).

Fault tests act on the real solver process: a cancelled study leaves no LIGGGHTS process
behind, and a LIGGGHTS that crashes (SIGSEGV) gives a failed run with its log tail while
the study still analyses.
"""

from __future__ import annotations

import json
import os
import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from tests.service.conftest import Service
from tests.service.helpers import current_dir, wait_for

pytestmark = [pytest.mark.liggghts, pytest.mark.slow, pytest.mark.timeout(400)]


def _document(name: str) -> dict[str, Any]:
    return {
        "name": name,
        "factors": [
            {"name": "rotor_speed", "low": 1800, "high": 2200, "unit": "rpm"},
            {"name": "forward_speed", "low": 0.8, "high": 1.2, "unit": "m/s"},
        ],
        "design": {"type": "full_factorial", "levels": 2, "center_points": 1, "seed": 5},
        "responses": [
            {"name": "chopping_rate", "unit": "%", "goal": "maximize"},
            {"name": "power_mean", "unit": "W", "goal": "minimize"},
        ],
        "model": {"order": "linear"},
        "simulation": {
            "backend": "liggghts",
            "fidelity": "smoke",
            "responses": {"chopping_rate": "chopping_rate_pct", "power_mean": "power_mean_w"},
            "run": {"clearance_cm": 10},
        },
    }


@pytest.fixture
def sqlite_live(services: Callable[[str], Service]) -> Service:
    s = services("sqlite")
    s.ensure_workers()
    return s


def _submit(svc: Service, doc: dict[str, Any]) -> int:
    r = svc.client.post("/studies", json=doc, headers=svc.headers("alice"))
    assert r.status_code == 201, r.text
    sid: int = r.json()["id"]
    return sid


def _get(svc: Service, path: str) -> Any:
    r = svc.client.get(path, headers=svc.headers("alice"))
    assert r.status_code == 200, r.text
    return r.json()


def _liggghts_pids(directory: Path) -> list[int]:
    """LIGGGHTS processes whose working directory is ``directory`` (read from /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if (
                Path(os.readlink(entry / "cwd")) == directory.resolve()
                and "lmp" in (entry / "comm").read_text()
            ):
                found.append(int(entry.name))
        except OSError:
            continue
    return found


def _study_pids(svc: Service, sid: int, runs: int) -> list[int]:
    return [
        pid
        for n in range(1, runs + 1)
        for pid in _liggghts_pids(current_dir(svc.settings.runs_root, sid, n))
    ]


def test_a_liggghts_study_runs_to_its_analysis(sqlite_live: Service) -> None:
    svc = sqlite_live
    sid = _submit(svc, _document("dem-e2e"))
    study = wait_for(
        lambda: (s := _get(svc, f"/studies/{sid}")) and s["state"] in {"done", "stopped"} and s,
        360,
        "the LIGGGHTS study to finish",
    )
    assert study["state"] == "done", study
    runs = _get(svc, f"/studies/{sid}/runs")
    assert len(runs) == 5 and all(r["state"] == "completed" for r in runs)
    assert all(r["result"]["power_mean"] > 0 for r in runs)
    for r in runs:  # each run left its own directory with the solver's log and result
        d = current_dir(svc.settings.runs_root, sid, r["run_no"])
        doc = json.loads((d / "result.json").read_text())  # the DEM model's own record
        assert doc["status"] == "completed" and doc["spec"]["fidelity"] == "smoke"
        assert (d / "log.liggghts").is_file()
    a = _get(svc, f"/studies/{sid}/analysis")
    assert a["status"] == "ok", a.get("error")
    assert set(a["result"]["responses"]) == {"chopping_rate", "power_mean"}
    assert a["result"]["optimum"]["factors"]


def test_cancel_leaves_no_liggghts_process(sqlite_live: Service) -> None:
    svc = sqlite_live
    sid = _submit(svc, _document("dem-cancel"))
    wait_for(lambda: _study_pids(svc, sid, 5), 120, "LIGGGHTS to be running for the study")
    r = svc.client.post(f"/studies/{sid}/cancel", headers=svc.headers("alice"))
    assert r.status_code == 200 and r.json()["state"] == "cancelled"
    wait_for(lambda: not _study_pids(svc, sid, 5), 20, "every LIGGGHTS process to end")
    runs = wait_for(
        lambda: (
            (rs := _get(svc, f"/studies/{sid}/runs"))
            and all(x["state"] == "cancelled" for x in rs)
            and rs
        ),
        30,
        "every run cancelled",
    )
    assert all(x["result"] is None for x in runs)


def test_a_crashing_solver_fails_its_run_and_the_study_still_analyses(
    sqlite_live: Service,
) -> None:
    svc = sqlite_live
    sid = _submit(svc, _document("dem-crash"))
    def run1_final() -> dict[str, Any] | None:
        run1 = _get(svc, f"/studies/{sid}/runs/1")
        if run1["state"] == "abandoned":  # failed is retried; abandoned is final
            return dict(run1)
        # crash every attempt of run 1 mid-run: once its thermo output has begun, so there
        # is a log for the failure to carry
        victim_dir = current_dir(svc.settings.runs_root, sid, 1)  # each attempt its own
        log = victim_dir / "log.liggghts"
        pids = _liggghts_pids(victim_dir)
        if pids and log.is_file() and "Step" in log.read_text(errors="replace"):
            for pid in pids:
                os.kill(pid, signal.SIGSEGV)
        return None

    run1 = wait_for(run1_final, 240, "run 1 to fail for good", step=0.2)
    assert run1["result"] is None and run1["attempts"] >= 2
    assert "LIGGGHTS" in (run1["reason"] or "")
    assert run1["log_tail"], "the failed run keeps the solver's log tail"
    study = wait_for(
        lambda: (s := _get(svc, f"/studies/{sid}")) and s["state"] in {"done", "stopped"} and s,
        300,
        "the study to finish",
    )
    assert study["state"] == "done"
    a = _get(svc, f"/studies/{sid}/analysis")
    assert a["status"] == "ok", a.get("error")
    assert a["runs_used"] == 4
