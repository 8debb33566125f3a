"""Runs through a real Celery worker over real Redis, on SQLite and on PostgreSQL.

Fault tests kill real processes: the worker process running a task (``kill -9``), and the
run's process group on cancel; each checks what is left in the database and on the machine.
"""

from __future__ import annotations

import json
import math
import os
import signal
from pathlib import Path
from typing import Any

import httpx
import pytest

from solver.backends import get_backend
from solver.errors import SimulationError
from solver.study import study_from_mapping
from store.rundirs import run_dir
from tests.service.conftest import Service
from tests.service.helpers import current_dir, surrogate_document, wait_for
from worker.procgroup import PROCESS, group_alive

# A hung service must fail the test, not the CI job (the events stream of a study that
# never finishes would otherwise be followed for ever).
pytestmark = pytest.mark.timeout(180)


def _submit(svc: Service, doc: dict[str, Any], who: str = "alice") -> int:
    r = svc.client.post("/studies", json=doc, headers=svc.headers(who))
    assert r.status_code == 201, r.text
    sid: int = r.json()["id"]
    return sid


def _study(svc: Service, sid: int) -> dict[str, Any]:
    body: dict[str, Any] = svc.client.get(f"/studies/{sid}", headers=svc.headers("alice")).json()
    return body


def _runs(svc: Service, sid: int) -> list[dict[str, Any]]:
    body: list[dict[str, Any]] = svc.client.get(
        f"/studies/{sid}/runs", headers=svc.headers("alice")
    ).json()
    return body


def _wait_state(svc: Service, sid: int, states: set[str], timeout: float = 90) -> dict[str, Any]:
    return wait_for(
        lambda: (s := _study(svc, sid)) and s["state"] in states and s,
        timeout,
        f"study in {states}",
    )


def _process_of(svc: Service, sid: int, run_no: int) -> dict[str, Any]:
    info: dict[str, Any] = wait_for(
        lambda: (p := current_dir(svc.settings.runs_root, sid, run_no) / PROCESS).is_file()
        and json.loads(p.read_text()), 60, f"run {run_no} to start"
    )
    return info


def test_study_runs_to_analysis(live: Service) -> None:
    sid = _submit(live, surrogate_document(cost_s=0.02))
    study = _wait_state(live, sid, {"done"})
    assert study["progress"]["counts"]["completed"] == 17
    assert study["progress"]["percent_done"] == 100.0
    runs = _runs(live, sid)
    assert all(r["attempts"] == 1 and r["result"] for r in runs)
    # Noise is seeded per run: replicates of the centre differ, the model shows through.
    centre = [r["result"]["chopping_rate"] for r in runs if r["point_type"] == "center"]
    assert len(set(centre)) == 5 and abs(sum(centre) / 5 - 96.6) < 1.0
    a = live.client.get(f"/studies/{sid}/analysis", headers=live.headers("alice")).json()
    assert a["status"] == "ok", a["error"]
    assert a["runs_used"] == 17
    assert set(a["result"]["responses"]) == {"chopping_rate", "throwing_cv"}
    assert a["result"]["optimum"]
    assert live.completed_counts(sid) == {n: 1 for n in range(1, 18)}


def test_kill_9_of_the_worker_process_mid_run_completes_the_run_once(live: Service) -> None:
    sid = _submit(live, surrogate_document(cost_s=1.5))
    victim = _process_of(live, sid, 1)
    os.kill(victim["supervisor_pid"], signal.SIGKILL)  # the Celery pool process on run 1
    study = _wait_state(live, sid, {"done"}, timeout=120)
    assert study["progress"]["counts"]["completed"] == 17
    run1 = next(r for r in _runs(live, sid) if r["run_no"] == 1)
    assert run1["attempts"] == 2 and run1["state"] == "completed"
    assert live.completed_counts(sid) == {n: 1 for n in range(1, 18)}
    assert not group_alive(victim["pgid"]), "the killed attempt's run is still running"


def test_cancel_mid_run_kills_the_process_group(live: Service) -> None:
    sid = _submit(live, surrogate_document(cost_s=30.0))
    info = wait_for(
        lambda: (path := current_dir(live.settings.runs_root, sid, 1) / PROCESS).is_file()
        and (i := json.loads(path.read_text()))
        and group_alive(i["pgid"])
        and i,
        60,
        "run 1 to be running in its process group",
    )
    r = live.client.post(f"/studies/{sid}/cancel", headers=live.headers("alice"))
    assert r.status_code == 200 and r.json()["state"] == "cancelled"
    wait_for(lambda: not group_alive(info["pgid"]), 10, "the run's process group to end")
    seen: list[tuple[int, str]] = []

    def all_cancelled() -> list[dict[str, Any]] | None:
        rs = _runs(live, sid)
        seen[:] = [(x["run_no"], x["state"]) for x in rs]
        return rs if rs and all(x["state"] == "cancelled" for x in rs) else None

    # One CI run (of many) timed out here after 15 s with the cause unknown: the wait is 30 s
    # now, and a timeout says which runs were in which state.
    try:
        runs = wait_for(all_cancelled, 30, "every run cancelled")
    except AssertionError as err:
        raise AssertionError(f"{err}; runs (no, state): {seen}") from None
    assert all(x["result"] is None for x in runs)
    assert (
        live.client.get(f"/studies/{sid}/analysis", headers=live.headers("alice")).status_code
        == 404
    )


def _seed_losing_a_few_runs(tmp: Path) -> tuple[int, set[int]]:
    """A seed for which the surrogate loses 1 to 3 of the 17 runs, and which ones.

    Found by running the backend itself (no cost) on the same run-directory names the
    service uses, so the test knows in advance which runs must fail.
    """
    for seed in range(100):
        study = study_from_mapping(surrogate_document(cost_s=0, fail_probability=0.15, seed=seed))
        backend = get_backend(study)
        lost = set()
        for no in range(1, 18):
            try:
                backend.run(
                    {"rotor_speed": 2000, "forward_speed": 1, "clearance": 10},
                    run_dir(tmp, seed, no),
                )
            except SimulationError:
                lost.add(no)
        if 1 <= len(lost) <= 3:
            return seed, lost
    raise AssertionError("no seed loses 1 to 3 runs")


def test_solver_crash_gives_failed_run_with_log_tail_and_study_still_analyses(
    live: Service, tmp_path: Path
) -> None:
    seed, expected = _seed_losing_a_few_runs(tmp_path)
    doc = surrogate_document(cost_s=0.02, fail_probability=0.15, seed=seed)
    sid = _submit(live, doc)
    study = _wait_state(live, sid, {"done"})
    runs = _runs(live, sid)
    lost = [r for r in runs if r["state"] == "abandoned"]
    assert {r["run_no"] for r in lost} == expected
    for r in lost:
        assert "simulated solver failure" in r["log_tail"]
        assert "failed" in r["reason"] and r["result"] is None
    assert study["progress"]["counts"]["completed"] == 17 - len(lost)
    a = live.client.get(f"/studies/{sid}/analysis", headers=live.headers("alice")).json()
    assert a["status"] == "ok", a["error"]
    assert a["runs_used"] == 17 - len(lost)
    zipped = live.client.get(
        f"/studies/{sid}/runs/{lost[0]['run_no']}/files.zip", headers=live.headers("alice")
    )
    assert zipped.status_code == 200 and zipped.headers["content-type"] == "application/zip"
    import io
    import zipfile

    names = zipfile.ZipFile(io.BytesIO(zipped.content)).namelist()
    assert f"study-{sid}-run-{lost[0]['run_no']}/surrogate.log" in names


def test_retryable_failures_are_retried_then_abandoned_and_a_hopeless_study_stops(
    live: Service,
) -> None:
    doc = surrogate_document(cost_s=0.02, fail_probability=1.0, fail_retryable=True)
    sid = _submit(live, doc)
    _wait_state(live, sid, {"stopped"})
    study = wait_for(
        lambda: (
            (s := _study(live, sid))
            and s["progress"]["counts"]["running"] + s["progress"]["counts"]["queued"] == 0
            and s
        ),
        30,
        "the runs in flight to end",
    )
    assert "failure-rate" in study["stop_reason"]
    runs = _runs(live, sid)
    counts = study["progress"]["counts"]
    limit = max(live.settings.min_failures_to_stop, math.ceil(live.settings.max_failure_rate * 17))
    # Stopped at the limit: runs waiting for a retry are abandoned with the lost ones, runs
    # never started are cancelled; nothing is left to run.
    assert counts["completed"] == counts["failed"] == 0
    assert counts["abandoned"] >= limit
    assert counts["abandoned"] + counts["cancelled"] == 17
    tried = [r for r in runs if r["attempts"] > 0]
    # Each run that ran was tried 1 + max_retries times before it was abandoned (a run in
    # flight when the study stopped may have had fewer).
    full = [r for r in tried if r["attempts"] == live.settings.max_retries + 1]
    assert len(full) >= limit
    assert all(r["attempts"] <= live.settings.max_retries + 1 for r in tried)
    assert all("simulated solver failure" in r["log_tail"] for r in full)


def test_time_limit_stops_a_hung_run(live: Service) -> None:
    doc = surrogate_document(cost_s=20.0, time_limit_s=0.5)
    doc["design"]["center_points"] = 1
    sid = _submit(live, doc)
    info = _process_of(live, sid, 1)
    run1 = wait_for(
        lambda: (r := _runs(live, sid)[0]) and r["state"] == "abandoned" and r, 30, "time limit"
    )
    assert "time limit" in run1["reason"]
    assert not group_alive(info["pgid"])
    live.client.post(f"/studies/{sid}/cancel", headers=live.headers("alice"))


def test_end_to_end_over_http(live: Service, uvicorn_url: str) -> None:
    """Submit over a real HTTP server, follow the events stream, read analysis and report."""
    h = live.headers("alice")
    with httpx.Client(base_url=uvicorn_url, headers=h, timeout=30) as http:
        r = http.post("/studies", json=surrogate_document(cost_s=0.05))
        assert r.status_code == 201, r.text
        sid = r.json()["id"]
        seen: list[dict[str, Any]] = []
        with http.stream("GET", f"/studies/{sid}/events", timeout=120) as stream:
            assert stream.headers["content-type"].startswith("text/event-stream")
            for line in stream.iter_lines():
                if line.startswith("data: "):
                    seen.append(json.loads(line[6:]))
        study_states = [e["state"] for e in seen if e["kind"] == "study"]
        assert study_states == ["running", "analysing", "done"]
        completed = {e["run_no"] for e in seen if e["kind"] == "run" and e["state"] == "completed"}
        assert completed == set(range(1, 18))
        ids = [e["id"] for e in seen]
        assert ids == sorted(ids)
        # Resuming after an event id gives exactly what followed it.
        resumed = http.get(f"/studies/{sid}/events", headers={"Last-Event-ID": str(ids[-3])})
        assert resumed.text.count("data: ") == 2
        a = http.get(f"/studies/{sid}/analysis").json()
        assert a["status"] == "ok" and a["result"]["optimum"]
        report = http.get(f"/studies/{sid}/report.html")
        assert report.status_code == 200 and "<html" in report.text.lower()
        assert http.get(f"/studies/{sid}", headers=live.headers("bob")).status_code == 404
