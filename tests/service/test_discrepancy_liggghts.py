"""A discrepancy investigation on the DEM backend, end to end on the service: the API queues
it, the analysis worker replays it, and its simulations are LIGGGHTS runs at smoke
fidelity on a simulation worker (SQLite store, real Redis and workers).

Kept to two LIGGGHTS runs, one batch each: one measured setting, one seed, one candidate
(straw-ground contact, one trial strength), nothing held out. The measured power is far
beyond anything the candidate changes, so the disagreement is significant, the candidate's
signature is simulated and scored, and the verdict is ``none`` (unexplained) without a
calibration, whose sequential steps would be minutes of LIGGGHTS each.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
import redis
from fastapi.testclient import TestClient

from api.app import create_app
from tests.service.conftest import Service
from tests.service.helpers import current_dir, wait_for
from tests.service.test_liggghts_service import _document

pytestmark = [pytest.mark.liggghts, pytest.mark.slow, pytest.mark.timeout(900)]

SETTING = {"rotor_speed": 2000.0, "forward_speed": 1.0}
MEASURED = ("trial,rotor_speed,forward_speed,chopping_rate,power_mean\n"
            "1,2000,1.0,50,1000000\n")  # 1 MW: no effect of the library explains that
NOISE = {"chopping_rate": 2.0, "power_mean": 50.0}


@pytest.fixture
def sqlite_live(services: Callable[[str], Service], redis_client: redis.Redis
                ) -> Iterator[tuple[Service, Service]]:
    """The SQLite service with its workers, and the same database behind an API whose
    queues no worker reads: the study is made there, so its own design's LIGGGHTS runs
    (not this test's subject) are never run."""
    live = services("sqlite")
    live.ensure_workers()
    settings = live.settings.model_copy(
        update={"queue_prefix": f"{live.settings.queue_prefix}-idle-dem"})
    idle = Service("sqlite", settings, TestClient(create_app(settings, migrate=False)),
                   live.keys, live.log_dir)
    yield live, idle
    idle.client.close()
    redis_client.delete(settings.simulation_queue, settings.analysis_queue)


def test_a_liggghts_investigation_runs_end_to_end(sqlite_live: tuple[Service, Service]
                                                  ) -> None:
    live, idle = sqlite_live
    h = live.headers("alice")
    r = idle.client.post("/studies", json=_document("dem-discrepancy"), headers=h)
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    t0 = time.monotonic()
    r = live.client.post(f"/studies/{sid}/discrepancy", headers=h, json={
        "measured": MEASURED, "effects": ["straw_ground"], "seeds": 1, "holdout": 0,
        "noise": NOISE})
    assert r.status_code == 202, r.text
    did = r.json()["id"]

    def finished() -> dict[str, Any] | None:
        got: dict[str, Any] = live.client.get(f"/studies/{sid}/discrepancy", headers=h).json()
        return got if got["state"] in ("done", "failed") else None

    got = wait_for(finished, 840, "the LIGGGHTS investigation", step=1.0)
    print(f"\nLIGGGHTS investigation: {time.monotonic() - t0:.1f} s from POST to done")
    assert got["state"] == "done", got["error"]
    doc = got["result"]
    # a well-formed demdoe.discrepancy/1 document
    assert doc["schema"] == "demdoe.discrepancy/1"
    assert set(doc["detected"]) == {"chopping_rate", "power_mean"}
    for d in doc["detected"].values():
        assert 0.0 <= d["p"] <= 1.0 and d["magnitude"] >= 0
    assert doc["significant"] is True and doc["detected"]["power_mean"]["p"] < 1e-6
    assert doc["verdict"] == "none" and doc["effect"] is None and doc["calibrated"] == {}
    (cand,) = doc["candidates"]
    assert cand["name"] == "straw_ground" and cand["absorbed_by_existing"] is False
    assert isinstance(cand["score"], float) and 0.0 <= cand["strength"] <= 1.2
    assert doc["unexplained"]["best_candidate"] == "straw_ground"
    assert doc["training"] == [SETTING] and doc["heldout"] == []
    assert set(doc["gap_before"]) == {"chopping_rate", "power_mean"}
    assert doc["gap_after"] is None and doc["discriminating_experiment"] is None
    assert doc["simulations"] == 2 and doc["runs"] == 2 and got["runs"] == {"completed": 2}
    # its runs: the baseline, then the signature, each a LIGGGHTS run of its own batch
    mine = [x for x in live.client.get(f"/studies/{sid}/runs", headers=h).json()
            if x["discrepancy_id"] == did]
    assert [(x["block"], x["variant"]) for x in mine] == [
        (1, {"effects": {}, "seed": 1}), (2, {"effects": {"straw_ground": 0.6}, "seed": 1})]
    for x in mine:
        assert x["state"] == "completed" and x["point_type"] == "discrepancy"
        assert x["factors"] == SETTING and x["result"]["power_mean"] > 0
        d = current_dir(live.settings.runs_root, sid, x["run_no"])
        record = json.loads((d / "result.json").read_text())  # the DEM model's own record
        assert record["status"] == "completed" and record["spec"]["fidelity"] == "smoke"
        assert record["spec"]["seed"] == 1 and (d / "log.liggghts").is_file()
        assert record["responses"]["power_mean_w"] == pytest.approx(x["result"]["power_mean"])
    ground = json.loads((current_dir(live.settings.runs_root, sid, mine[1]["run_no"])
                         / "result.json").read_text())["spec"]["physics"]["straw_ground"]
    assert ground["enabled"] is True and ground["friction"] == pytest.approx(0.6)
    # the study's design was never run: the investigation did not need it
    design = [x for x in live.client.get(f"/studies/{sid}/runs", headers=h).json()
              if x["discrepancy_id"] is None]
    assert design and all(x["state"] == "queued" for x in design)
