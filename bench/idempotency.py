"""What an Idempotency-Key costs on POST /studies: a create without a key, with a key, and a
replay of a keyed create (the answer a retrying client gets).

In process (FastAPI's TestClient), on a throwaway SQLite database and the local Redis
(queues of their own, emptied after; no worker runs anything). Interleaves the three kinds
so the machine's load hits them alike; prints a table (median and p90 ms per request, and
the ratios to the create without a key) and writes JSON (``--out``).
Usage: python -m bench.idempotency [--n 30]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any

import redis
from fastapi.testclient import TestClient

from api.app import create_app
from store.db import session_scope
from store.keys import create_key
from store.migrate import upgrade
from store.settings import Settings

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests.service.helpers import surrogate_document  # noqa: E402

KINDS = ("no key", "new key", "replay")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=30, help="requests of each kind")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "idempotency.json")
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="demdoe-idem-bench-"))
    url = f"sqlite:///{tmp / 'demdoe.db'}"
    upgrade(url)
    with session_scope(url) as s:
        h = {"X-API-Key": create_key(s, "bench-idem")}
    settings = Settings(database_url=url, runs_root=tmp / "runs", require_solver=False,
                        queue_prefix=f"bench-idem-{uuid.uuid4().hex[:6]}",
                        max_running_studies=100_000, max_queued_runs=10_000_000)
    client = TestClient(create_app(settings, migrate=False))
    doc = surrogate_document(cost_s=0.0)
    times: dict[str, list[float]] = {k: [] for k in KINDS}
    try:
        for _ in range(2):  # warm-up: first requests pay imports and connections
            client.post("/studies", json=doc, headers=h)
        for _ in range(args.n):
            key = uuid.uuid4().hex
            for kind, headers in (("no key", h), ("new key", {**h, "Idempotency-Key": key}),
                                  ("replay", {**h, "Idempotency-Key": key})):
                t = time.perf_counter()
                r = client.post("/studies", json=doc, headers=headers)
                times[kind].append(time.perf_counter() - t)
                assert r.status_code == 201, r.text
                assert (kind == "replay") == ("Idempotent-Replayed" in r.headers)
    finally:
        rc = redis.Redis.from_url(settings.redis_url)
        rc.delete(settings.simulation_queue, settings.analysis_queue)
        rc.close()
    out: dict[str, Any] = {"n": args.n, "database": "sqlite"}
    base = statistics.median(times["no key"])
    print(f"{'POST /studies (17 runs)':<26}{'median ms':>10}{'p90 ms':>9}{'vs no key':>11}")
    for kind in KINDS:
        xs = sorted(times[kind])
        med, p90 = statistics.median(xs), xs[int(0.9 * (len(xs) - 1))]
        out[kind] = {"median_ms": 1000 * med, "p90_ms": 1000 * p90, "ratio": med / base}
        print(f"{kind:<26}{1000 * med:>10.1f}{1000 * p90:>9.1f}{med / base:>10.2f}x")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
