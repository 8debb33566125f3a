"""An investigation's runs under the service's limits, on SQLite and PostgreSQL: a run lost
for good fails its investigation at once (the rest of its batch is not simulated for
nothing), and its batches are held to the owner's queue quota (refused at POST when they
cannot fit, waiting when a batch does not fit yet).

The service's database with queues no worker reads: the test runs the investigation's
task itself (worker/discrepancy.py, in process) and plays a worker's part with the store
functions a worker uses, so each step is seen in the state it leaves.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable
from typing import Any

from store import discrepancies
from store import runs as run_store
from store.db import session_scope
from store.dispatch import client
from store.tables import Discrepancy, Run
from tests.service.conftest import Service
from tests.service.test_discrepancy_api import OPTIONS, _document, _measured
from worker.discrepancy import run as investigate_task

OWNER = "carol"


def _post(svc: Service, sid: int, body: dict[str, Any]) -> Any:
    return svc.client.post(f"/studies/{sid}/discrepancy", json=body,
                           headers=svc.headers(OWNER))


def _get(svc: Service, path: str) -> Any:
    r = svc.client.get(path, headers=svc.headers(OWNER))
    assert r.status_code == 200, r.text
    return r.json()


def _study(svc: Service) -> int:
    r = svc.client.post("/studies", json=_document(), headers=svc.headers(OWNER))
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def _task(svc: Service, did: int) -> str:
    return investigate_task(client(svc.settings), svc.settings, did)


def _batch(svc: Service) -> tuple[int, int, list[dict[str, Any]]]:
    """A study, its investigation, and the investigation's first batch queued."""
    sid = _study(svc)
    r = _post(svc, sid, {"measured": _measured(_document()), **OPTIONS})
    assert r.status_code == 202, r.text
    did = int(r.json()["id"])
    assert _task(svc, did) == "waiting:24"  # the baseline: 12 settings x 2 seeds
    mine = [r for r in _get(svc, f"/studies/{sid}/runs") if r["discrepancy_id"] == did]
    assert len(mine) == 24 and {r["state"] for r in mine} == {"queued"}
    return sid, did, mine


def _claim(svc: Service, sid: int, run_no: int) -> run_store.Claim:
    with session_scope(svc.settings.database_url) as s:
        run_id = s.query(Run.id).filter(Run.study_id == sid, Run.run_no == run_no).scalar()
        claim = run_store.claim(s, run_id, token=uuid.uuid4().hex, worker="test@idle",
                                lease_s=60)
    assert claim is not None
    return claim


def test_a_run_that_fails_for_good_fails_its_investigation_at_once(
        idle: Callable[..., Service]) -> None:
    svc = idle()
    sid, did, mine = _batch(svc)
    design = {r["run_no"]: r["state"] for r in _get(svc, f"/studies/{sid}/runs")
              if r["discrepancy_id"] is None}
    lost, busy = mine[3]["run_no"], mine[7]["run_no"]
    lost_claim, busy_claim = _claim(svc, sid, lost), _claim(svc, sid, busy)
    # the worker holding ``lost`` records its last attempt's failure (attempts spent)
    with session_scope(svc.settings.database_url) as s:
        settled = run_store.fail(s, lost_claim, reason="LIGGGHTS exited with signal 11",
                                 log_tail="...", final=True, duration_s=1.0,
                                 max_failure_rate=svc.settings.max_failure_rate,
                                 min_failures_to_stop=svc.settings.min_failures_to_stop)
    assert settled is run_store.Settled.stopped
    # at once: 22 of the batch's runs were never simulated, one still runs
    got = _get(svc, f"/studies/{sid}/discrepancy")
    assert got["state"] == "failed" and got["result"] is None
    err = got["error"]
    assert err["type"] == "RunFailed" and err["field"] == "runs" and err["run_no"] == lost
    assert f"run {lost} " in err["message"] and "abandoned" in err["message"]
    assert "signal 11" in err["message"] and err["hint"]
    assert got["runs"] == {"abandoned": 1, "cancelled": 22, "running": 1}
    now = {r["run_no"]: r for r in _get(svc, f"/studies/{sid}/runs")}
    assert all(f"run {lost} was abandoned" in now[r["run_no"]]["reason"]
               for r in mine if r["run_no"] not in (lost, busy))
    with session_scope(svc.settings.database_url) as s:
        assert s.get(Run, busy_claim.run_id).cancel_requested  # its holder is told to stop
        # the holder sees it, and ends the run cancelled: the first cause stays the error
        assert run_store.poll(s, busy_claim) is run_store.Poll.cancel
        run_store.cancelled(s, busy_claim, 0.5)
    again = _get(svc, f"/studies/{sid}/discrepancy")
    assert again["error"] == err and again["runs"] == {"abandoned": 1, "cancelled": 23}
    # the study's own runs are not the investigation's business
    assert {r["run_no"]: r["state"] for r in _get(svc, f"/studies/{sid}/runs")
            if r["discrepancy_id"] is None} == design
    # nothing waits for the lost run any more: a retry by hand is refused, and a replay
    # (a late message) finds the investigation finished
    r = svc.client.post(f"/studies/{sid}/runs/{lost}/retry", headers=svc.headers(OWNER))
    assert r.status_code == 409, r.text
    assert _task(svc, did) == "skipped"


def test_a_cancelled_run_fails_its_investigation_at_once(idle: Callable[..., Service]) -> None:
    svc = idle()
    sid, _, mine = _batch(svc)
    victim = mine[0]["run_no"]
    r = svc.client.post(f"/studies/{sid}/runs/{victim}/cancel", headers=svc.headers(OWNER))
    assert r.status_code == 200 and r.json()["state"] == "cancelled", r.text
    got = _get(svc, f"/studies/{sid}/discrepancy")
    assert got["state"] == "failed" and got["error"]["run_no"] == victim
    assert "was cancelled: cancelled" in got["error"]["message"]
    assert got["runs"] == {"cancelled": 24}


# 17 runs of a study's design; effects [straw_ground], seeds 1, 4 of 12 settings held out:
# batches of 12 (baseline), 16 (signatures), 8 (each calibration step), 4 (gap after) and at
# most 27 x (1 + 1) (the discriminating experiment's grid, with and without the effect)
SMALL: dict[str, Any] = {"seeds": 1, "holdout": 4, "effects": ["straw_ground"]}


def test_post_refuses_an_investigation_whose_batches_cannot_fit_the_quota(
        idle: Callable[..., Service]) -> None:
    svc = idle(75)
    sid = _study(svc)  # 17 queued
    text = _measured(_document())
    # a batch larger than the quota itself: never fits (three candidates and their pairs,
    # 27 x 7 runs for the discriminating experiment)
    r = _post(svc, sid, {"measured": text, **SMALL,
                         "effects": ["straw_ground", "air_drag", "blade_wear"]})
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert detail["field"] == "effects" and "189 runs" in detail["message"]
    assert "75" in detail["message"] and detail["hint"]
    # fits the quota, not what the owner's queued runs leave of it: later
    _study(svc)  # 34 queued; 34 + 54 > 75
    r = _post(svc, sid, {"measured": text, **SMALL})
    assert r.status_code == 429, r.text
    assert r.json()["detail"]["field"] == "runs" and r.headers["Retry-After"]
    assert svc.client.get(f"/studies/{sid}/discrepancy",
                          headers=svc.headers(OWNER)).status_code == 404  # none stored


def test_a_batch_past_the_quota_waits_and_goes_on_when_it_fits(
        idle: Callable[..., Service]) -> None:
    svc = idle(75)
    sid = _study(svc)  # 17 queued
    r = _post(svc, sid, {"measured": _measured(_document()), **SMALL})
    assert r.status_code == 202, r.text  # 17 + 54 <= 75
    did = int(r.json()["id"])
    others = [_study(svc) for _ in range(3)]  # meanwhile: 68 queued; 68 + 12 > 75
    assert _task(svc, did) == "quota"
    got = _get(svc, f"/studies/{sid}/discrepancy")
    assert got["state"] == "waiting" and got["runs"] == {} and got["error"] is None
    reason = got["wait_reason"]
    assert "12 runs" in reason and "68 runs" in reason and "75" in reason
    # the owner's queue frees up; beat's sweeper wakes the investigation, which goes on
    for other in others:
        r = svc.client.post(f"/studies/{other}/cancel", headers=svc.headers(OWNER))
        assert r.status_code == 200, r.text
    with session_scope(svc.settings.database_url) as s:
        discrepancies.wake_settled(s)
        assert s.get(Discrepancy, did).state == "queued"
    assert _task(svc, did) == "waiting:12"
    got = _get(svc, f"/studies/{sid}/discrepancy")
    assert got["state"] == "waiting" and got["wait_reason"] is None
    assert got["runs"] == {"queued": 12}
