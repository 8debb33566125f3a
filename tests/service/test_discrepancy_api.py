"""POST/GET /studies/{id}/discrepancy on the real service (API, Redis, worker processes,
SQLite and PostgreSQL), on the synthetic backend."""

from __future__ import annotations

import os
import signal
from typing import Any

import numpy as np
import pytest
import yaml

from solver.backends.synthetic import SyntheticBackend
from solver.discrepancy import Options, investigate, measured_from_text
from solver.discrepancy.hidden import random_settings, trials_csv
from solver.study import study_from_mapping
from tests.service.conftest import Service
from tests.service.helpers import EXAMPLES, surrogate_document, wait_for
from tests.service.test_leases import leased  # noqa: F401  (short leases, a beat process)

NOISE = {"chopping_rate": 0.5, "throwing_cv": 0.1}


def _document() -> dict[str, Any]:
    doc: dict[str, Any] = yaml.safe_load(
        (EXAMPLES / "synthetic_chopper_study.yaml").read_text())
    return doc


def _measured(doc: dict[str, Any], *, by_column: bool = False, seed: int = 4) -> str:
    study = study_from_mapping(doc)
    sim = SyntheticBackend.from_study(study)
    rng = np.random.default_rng(seed)
    return trials_csv(study, sim, random_settings(study, 12, rng), {"straw_ground": 0.8},
                      NOISE, 3, rng, by_column=by_column)


def _create(svc: Service, doc: dict[str, Any]) -> int:
    r = svc.client.post("/studies", json=doc, headers=svc.headers("alice"))
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def test_bad_requests_are_422_naming_the_field_and_store_nothing(svc: Service) -> None:
    h = svc.headers("alice")
    doc = _document()
    sid = _create(svc, doc)
    good = _measured(doc)
    cases: list[tuple[dict[str, Any] | None, str]] = [
        (None, "measured"),  # no body and nothing uploaded
        ({"measured": good.replace("throwing_cv", "torque", 1)}, "measured.torque"),
        ({"measured": "trial,rotor_speed,forward_speed,clearance,chopping_rate\n"
                      "1,2600,1,10,90\n2,2000,1,10,91\n"}, "measured.rotor_speed"),
        ({"measured": good, "effects": ["air_drag", "warp_drive"]}, "effects"),
        ({"measured": good, "holdout": 11}, "holdout"),
        ({"measured": good, "seeds": 0}, "seeds"),
        ({"measured": "rotor_speed,forward_speed,clearance,chopping_rate\n2000,1,10,90\n"
                      "1900,1,10,91\n1800,1,9,90\n"}, "noise.chopping_rate"),
        ({"measured": good, "noise": {"chopping_rate": -1.0}}, "noise.chopping_rate"),
        ({"measured": good, "surprise": 1}, "surprise"),
        ({"measurement_id": 999999}, "measurement_id"),
    ]
    for body, field in cases:
        r = svc.client.post(f"/studies/{sid}/discrepancy", json=body, headers=h)
        assert r.status_code == 422, (body, r.text)
        assert r.json()["detail"]["field"] == field, (field, r.json())
        assert r.json()["detail"]["message"]
    r = svc.client.get(f"/studies/{sid}/discrepancy", headers=h)
    assert r.status_code == 404  # nothing was stored
    # a backend with no effects to switch on
    sur = _create(svc, surrogate_document())
    r = svc.client.post(f"/studies/{sur}/discrepancy", json={"measured": good}, headers=h)
    assert r.status_code == 422 and r.json()["detail"]["field"] == "simulation.backend"
    # another owner's study is not found
    r = svc.client.post(f"/studies/{sid}/discrepancy", json={"measured": good},
                        headers=svc.headers("bob"))
    assert r.status_code == 404


OPTIONS: dict[str, Any] = {"seeds": 2, "holdout": 4, "effects": ["straw_ground", "air_drag"]}


def _local(doc: dict[str, Any], text: str, calibration: str = "batched") -> dict[str, Any]:
    """The CLI's workflow, in process, on the same input."""
    study = study_from_mapping(doc)
    return investigate(study, measured_from_text(text, study),
                       SyntheticBackend.from_study(study),
                       Options(effects=OPTIONS["effects"], seeds=OPTIONS["seeds"],
                               holdout=OPTIONS["holdout"], calibration=calibration))


def _finished(svc: Service, sid: int, timeout: float = 150) -> dict[str, Any]:
    h = svc.headers("alice")
    seen: set[str] = set()

    def done() -> dict[str, Any] | None:
        got: dict[str, Any] = svc.client.get(f"/studies/{sid}/discrepancy", headers=h).json()
        seen.add(got["state"])
        return got if got["state"] in ("done", "failed") else None

    got = wait_for(done, timeout, "the discrepancy investigation", step=0.2)
    got["seen"] = seen
    return got


def _investigation_runs(svc: Service, sid: int, did: int) -> list[dict[str, Any]]:
    runs = svc.client.get(f"/studies/{sid}/runs", headers=svc.headers("alice")).json()
    return [r for r in runs if r["discrepancy_id"] == did]


def _same_document(result: dict[str, Any], local: dict[str, Any]) -> None:
    assert result["schema"] == "demdoe.discrepancy/1"
    assert (result["verdict"], result["effect"]) == (local["verdict"], local["effect"])
    assert [c["name"] for c in result["candidates"]] == [c["name"] for c in local["candidates"]]
    assert [c["score"] for c in result["candidates"]] == pytest.approx(
        [c["score"] for c in local["candidates"]])
    assert result["calibrated"] == pytest.approx(local["calibrated"])
    assert result["heldout"] == local["heldout"]
    for gap in ("gap_before", "gap_after"):
        assert {k: v["rmse"] for k, v in result[gap].items()} == pytest.approx(
            {k: v["rmse"] for k, v in local[gap].items()})
    assert result["simulations"] == local["simulations"]
    # the gap goal's interval survives the store (high is null when no gap before is shown)
    got, want = result.get("gap_standardised"), local.get("gap_standardised")
    assert (got is None) == (want is None)
    if got is not None and want is not None:
        for end in ("low", "high"):
            a, b = got["shrink_interval"][end], want["shrink_interval"][end]
            assert (a is None) == (b is None) and (a is None or a == pytest.approx(b))


@pytest.mark.timeout(240)
def test_the_investigation_runs_on_the_workers_as_runs_of_the_study(live: Service) -> None:
    h = live.headers("alice")
    doc = _document()
    sid = _create(live, doc)
    text = _measured(doc, by_column=True)
    r = live.client.post(f"/studies/{sid}/measurements", content=text.encode(),
                         headers={**h, "Content-Type": "text/csv"})
    assert r.status_code == 201, r.text
    wait_for(lambda: live.client.get(f"/studies/{sid}", headers=h).json()["state"] == "done",
             120, "the study's runs and analysis")
    before = live.client.get(f"/studies/{sid}", headers=h).json()
    analyses = live.client.get(f"/studies/{sid}/analysis", headers=h).json()
    r = live.client.post(f"/studies/{sid}/discrepancy", json=OPTIONS, headers=h)
    assert r.status_code == 202, r.text
    assert r.json()["state"] == "queued"
    did = r.json()["id"]
    got = _finished(live, sid)
    assert got["state"] == "done", got["error"]
    assert "waiting" in got["seen"]  # it waited for its runs between batches
    result = got["result"]
    _same_document(result, _local(doc, text))
    assert (result["verdict"], result["effect"]) == ("named", "straw_ground")
    # its simulations are runs of the study, tagged, each completed once, in batches
    mine = _investigation_runs(live, sid, did)
    assert len(mine) == result["runs"] == got["runs"]["completed"]
    assert set(got["runs"]) == {"completed"}
    assert all(r["point_type"] == "discrepancy" and r["state"] == "completed"
               and r["attempts"] == 1 and r["result"] for r in mine)
    assert {r["variant"]["seed"] for r in mine} == {1, 2}
    assert {n for r in mine for n in r["variant"]["effects"]} == {"straw_ground", "air_drag"}
    keys = [(tuple(sorted(r["factors"].items())), tuple(sorted(r["variant"]["effects"].items())),
             r["variant"]["seed"]) for r in mine]
    assert len(set(keys)) == len(keys)  # no simulation made twice
    batches = sorted({r["block"] for r in mine})
    assert batches == list(range(1, len(batches) + 1)) and len(batches) >= 4
    # the study is untouched: same state, progress and analysis (its runs are the design's)
    after = live.client.get(f"/studies/{sid}", headers=h).json()
    assert (after["state"], after["progress"]["total"], after["progress"]["counts"]) == (
        before["state"], before["progress"]["total"], before["progress"]["counts"])
    page = live.client.get(f"/studies/{sid}/discrepancy/report.html", headers=h)
    assert page.status_code == 200 and 'data-plot="gap"' in page.text
    # the study's own report gains the section (its analysis was done before; the task
    # renders it again after storing the investigation)
    def with_section() -> str | None:
        text = live.client.get(f"/studies/{sid}/report.html", headers=h).text
        return text if '<section id="discrepancy">' in text else None

    report = wait_for(with_section, 60, "the study's report with the discrepancy section")
    assert 'data-plot="gap"' in report and 'href="#discrepancy"' in report
    assert 'id="response-1"' in report  # still the whole study's report
    assert live.client.get(f"/studies/{sid}/analysis", headers=h).json() == analyses


def test_an_investigation_is_claimed_and_finished_once(svc: Service) -> None:
    """A re-delivered message finds the investigation taken (or done) and does nothing."""
    from store import discrepancies
    from store.db import session_scope

    sid = _create(svc, _document())
    url = svc.settings.database_url
    with session_scope(url) as s:
        did = discrepancies.create(s, sid, {"measured": "x"}).id
    with session_scope(url) as s:
        assert discrepancies.claim(s, did) is not None
    with session_scope(url) as s:
        assert discrepancies.claim(s, did) is None  # the second delivery
    with session_scope(url) as s:
        assert discrepancies.finish(s, did, result={"schema": "demdoe.discrepancy/1"},
                                    error=None)
    with session_scope(url) as s:
        assert not discrepancies.finish(s, did, result=None, error={"message": "late"})
        row = discrepancies.latest(s, sid)
        assert row is not None and row.state == "done" and row.error is None


@pytest.mark.timeout(300)
def test_a_worker_killed_mid_investigation_loses_nothing(leased: Service) -> None:  # noqa: F811
    """The simulation worker holding one of the investigation's runs is killed: the run's
    lease runs out, the sweeper queues it again, the other worker simulates it, and the
    investigation ends with the document it would have had, each simulation made once."""
    svc = leased
    h = svc.headers("alice")
    doc = _document()
    sid = _create(svc, doc)
    text = _measured(doc)
    # Brent's search: a batch per step, so many more moments at which simA holds a run
    # (synthetic runs take milliseconds; with two batches the window was missed at load 17)
    r = svc.client.post(f"/studies/{sid}/discrepancy",
                        json={"measured": text, **OPTIONS, "calibration": "brent"}, headers=h)
    assert r.status_code == 202, r.text
    did = r.json()["id"]
    victim = svc.workers[0]  # simA

    def held_by_victim() -> dict[str, Any] | None:
        return next((r for r in _investigation_runs(svc, sid, did)
                     if r["state"] == "running" and (r["worker"] or "").startswith("simA@")),
                    None)

    def frozen_holding() -> dict[str, Any] | None:
        """simA stopped (its whole process group) while it holds a run: synthetic runs take
        milliseconds, so the kill must not land between two of them (the next message
        taken and not yet claimed waits for the broker's visibility timeout instead)."""
        seen = held_by_victim()
        if seen is None:
            return None
        os.killpg(victim.pid, signal.SIGSTOP)
        (now,) = [r for r in _investigation_runs(svc, sid, did) if r["run_no"] == seen["run_no"]]
        if now["state"] == "running" and (now["worker"] or "").startswith("simA@"):
            return now
        os.killpg(victim.pid, signal.SIGCONT)
        return None

    held = wait_for(frozen_holding, 90, "an investigation's run held by simA", step=0.05)
    os.killpg(victim.pid, signal.SIGKILL)  # the worker, its pool and its run: gone
    victim.wait()
    svc.workers.remove(victim)
    got = _finished(svc, sid, timeout=240)
    assert got["state"] == "done", got["error"]
    _same_document(got["result"], _local(doc, text, "brent"))
    mine = _investigation_runs(svc, sid, did)
    assert all(r["state"] == "completed" for r in mine)
    (again,) = [r for r in mine if r["run_no"] == held["run_no"]]
    assert again["attempts"] == 2 and not again["worker"].startswith("simA@")
    keys = [(tuple(sorted(r["factors"].items())), tuple(sorted(r["variant"]["effects"].items())),
             r["variant"]["seed"]) for r in mine]
    assert len(set(keys)) == len(keys)
