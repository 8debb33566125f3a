"""What running an investigation's simulations as runs costs: the service against the
workflow in process, on the synthetic backend.

Starts real worker processes (one simulation worker of ``--concurrency`` processes, one
analysis worker) on a throwaway SQLite database and the local Redis, creates the synthetic
chopper study, lets its design finish, then posts a discrepancy investigation (a hidden
straw-ground effect in 12 measured settings, 4 held out) and times it from the POST to
``done``; then times the same investigation in process. Reports runs, batches (replays that
queued runs), wall time and the service's time per run. Prints a table and writes JSON:

    .venv/bin/python -m bench.discrepancy_service [--effects all|A,B] [--seeds N]
        [--calibration brent,batched] [--out F]

``--calibration`` posts one investigation per calibration search, on the same study and
workers one after the other, so their batches and wall times compare within one run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from fastapi.testclient import TestClient

from api.app import create_app
from solver.backends.synthetic import SyntheticBackend
from solver.discrepancy import Options, investigate, measured_from_text
from solver.discrepancy.hidden import random_settings, trials_csv
from solver.study import study_from_mapping
from store.db import session_scope
from store.keys import create_key
from store.migrate import upgrade
from store.settings import Settings

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from bench.service_bench import _stop, _wait_done, _worker  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--effects", default="straw_ground,air_drag")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--concurrency", type=int, default=2)
    ap.add_argument("--calibration", default="brent,batched",
                    help="calibration searches to compare, one investigation each on the "
                    "same study and workers, in this order (a name may repeat: "
                    "brent,batched,batched,brent interleaves them)")
    ap.add_argument("--out", type=Path,
                    default=ROOT / "bench" / "results" / "discrepancy_service.json")
    args = ap.parse_args(argv)
    effects = None if args.effects == "all" else args.effects.split(",")
    doc: dict[str, Any] = yaml.safe_load(
        (ROOT / "examples" / "synthetic_chopper_study.yaml").read_text())
    study = study_from_mapping(doc)
    sim = SyntheticBackend.from_study(study)
    rng = np.random.default_rng(4)
    text = trials_csv(study, sim, random_settings(study, 12, rng), {"straw_ground": 0.8},
                      {"chopping_rate": 0.5, "throwing_cv": 0.1}, 3, rng)
    methods = args.calibration.split(",")

    tmp = Path(tempfile.mkdtemp(prefix="demdoe-bench-disc-"))
    url = f"sqlite:///{tmp / 'bench.db'}"
    settings = Settings(database_url=url, runs_root=tmp / "runs", require_solver=False,
                        queue_prefix=f"bench-{uuid.uuid4().hex[:6]}", max_time_limit_s=600)
    upgrade(url)
    with session_scope(url) as s:
        h = {"X-API-Key": create_key(s, "bench")}
    env = dict(os.environ, DEMDOE_DATABASE_URL=url, DEMDOE_RUNS_ROOT=str(settings.runs_root),
               DEMDOE_QUEUE_PREFIX=settings.queue_prefix, DEMDOE_MAX_TIME_LIMIT_S="600",
               DEMDOE_REQUIRE_SOLVER="0", PYTHONPATH=str(ROOT))
    client = TestClient(create_app(settings, migrate=False))
    procs = [_worker(env, 1, "analysis", tmp / "ana.log"),
             _worker(env, args.concurrency, "simulation", tmp / "sim.log")]
    served: list[tuple[str, dict[str, Any], float, list[dict[str, Any]]]] = []
    try:
        sid = client.post("/studies", json=doc, headers=h).json()["id"]
        _wait_done(client, h, [sid], 600)
        for method in methods:
            body = {"measured": text, "seeds": args.seeds, "holdout": 4, "effects": effects,
                    "calibration": method}
            t0 = time.perf_counter()
            r = client.post(f"/studies/{sid}/discrepancy", json=body, headers=h)
            assert r.status_code == 202, r.text
            while True:
                got = client.get(f"/studies/{sid}/discrepancy", headers=h).json()
                if got["state"] in ("done", "failed"):
                    break
                time.sleep(0.1)
            wall = time.perf_counter() - t0
            assert got["state"] == "done", got["error"]
            runs = [x for x in client.get(f"/studies/{sid}/runs", headers=h).json()
                    if x["discrepancy_id"] == got["id"]]
            served.append((method, got, wall, runs))
    finally:
        _stop(procs)
    rows = []
    for method, got, wall, runs in served:
        t0 = time.perf_counter()
        local = investigate(study, measured_from_text(text, study), sim,
                            Options(effects=effects, seeds=args.seeds, holdout=4,
                                    calibration=method))  # type: ignore[arg-type]
        in_process = time.perf_counter() - t0
        res = got["result"]
        rows.append({
            "calibration": method, "effects": args.effects, "seeds": args.seeds,
            "concurrency": args.concurrency,
            "verdict": res["verdict"], "effect": res["effect"],
            "calibrated": res["calibrated"],
            "gap_after_rmse": {k: v["rmse"] for k, v in (res["gap_after"] or {}).items()},
            "same_verdict_as_in_process": (res["verdict"], res["effect"]) == (
                local["verdict"], local["effect"]),
            "runs": len(runs), "simulations_asked": res["simulations"],
            "batches": len({x["block"] for x in runs}),
            "calibration_batches": len({x["block"] for x in runs}) - 3,
            "service_wall_s": round(wall, 2), "in_process_s": round(in_process, 3),
            "service_s_per_run": round(wall / max(1, len(runs)), 4),
            "run_durations_s_mean": round(float(np.mean([x["duration_s"] for x in runs])), 4),
        })
    print(f"{'quantity':<28} " + " ".join(f"{r['calibration']:>24}" for r in rows))
    for k in rows[0]:
        print(f"{k:<28} " + " ".join(f"{_short(r[k]):>24}" for r in rows))
    walls: dict[str, list[float]] = {}
    for r in rows:
        walls.setdefault(str(r["calibration"]), []).append(float(r["service_wall_s"]))
    if len(walls) > 1:
        first, *rest = walls
        for other in rest:
            print(f"wall, mean {other} / mean {first}: "
                  f"{np.mean(walls[other]) / np.mean(walls[first]):.3f}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"bench": "discrepancy_service", "machine":
                                    platform.node(), "loadavg": os.getloadavg(),
                                    "rows": rows}, indent=2))
    return 0


def _short(v: Any) -> str:
    if isinstance(v, dict):
        return ",".join(f"{float(x):.4g}" for x in v.values())
    return str(v)


if __name__ == "__main__":
    raise SystemExit(main())
