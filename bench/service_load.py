"""The API under load: 64 clients against a real uvicorn, with 20 studies running.

For each database (a throwaway SQLite file and a throwaway PostgreSQL database on
127.0.0.1:5432) it migrates, starts ``demdoe serve`` and one simulation worker (surrogate
runs of ``--cost`` s, so the studies really run and write while the API is read), creates 20
studies, then lets ``--clients`` asyncio clients (one keep-alive HTTP/1.1 connection each,
a minimal client of the bench's own, 127.0.0.1 only) loop for ``--seconds`` over a mix of
requests: GET a study, list studies, list a study's runs, preview a document, create a
study. Each request has a 10 s timeout; a timeout or a
5xx counts as an error, a 503 with Retry-After as a refusal (SQLite may shed load that way).
The API process's CPU time per request is reported too: on a shared machine it says what
the API costs when the wall-clock figures mostly say how busy the machine was; and where
the whole machine's CPU went per request (the API, the bench's clients, the simulation
worker, the rest: databases, Redis, other processes), with the ceiling the API's own CPU
sets on the requests/s of this many cores.
``--code LABEL=PYTHONPATH`` (repeatable) runs other versions of the code (a ``git archive``
of another commit) in the same run, interleaved ``--rounds`` times, and prints medians and
ratios to the first: a before/after measured at the same moment of a shared machine.
``--routes get_study,list_studies`` measures each named request alone instead of the mix,
one window of ``--seconds`` each on the same API process, for its API CPU per request (what
one route costs, which the mix's total cannot say). Prints a table and writes JSON
(``--out``). Usage: python -m bench.service_load
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import psycopg

from store.db import dispose_all, session_scope
from store.keys import create_key
from store.migrate import upgrade

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests.service.helpers import surrogate_document  # noqa: E402

PG_ADMIN = "postgresql://postgres@127.0.0.1:5432/postgres"
MIX = (("get_study", 50), ("list_studies", 15), ("list_runs", 15), ("preview", 10),
       ("create", 10))
GETS = ("get_study", "list_studies", "list_runs")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


@contextmanager
def _database(kind: str, tmp: Path) -> Iterator[str]:
    if kind == "sqlite":  # a file per run: another code's migrations never meet this one
        yield f"sqlite:///{tmp / f'load-{uuid.uuid4().hex[:8]}.db'}"
        return
    name = f"demdoe_load_{uuid.uuid4().hex[:8]}"
    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    try:
        yield f"postgresql+psycopg://postgres@127.0.0.1:5432/{name}"
    finally:
        dispose_all()
        with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def _start(args: list[str], env: dict[str, str], log: Path,
           cwd: Path = ROOT) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", *args], env=env, cwd=cwd, stdout=log.open("ab"),
        stderr=subprocess.STDOUT, start_new_session=True,
    )


def _stop(procs: list[subprocess.Popen[bytes]]) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def _document(cost_s: float) -> dict[str, Any]:
    return surrogate_document(cost_s=cost_s)


class _Http:
    """One keep-alive HTTP/1.1 connection to the API over asyncio streams. The bench's
    clients share this machine's cores with the API: httpx cost about 4.6 ms of CPU a
    request here (more than half the API's own), so the clients speak just enough HTTP
    (requests with Content-Length, answers with Content-Length) to leave the cores to what
    is measured. An answer without Content-Length, or a closed connection, raises
    ConnectionError (counted as an error); the connection is opened again."""

    def __init__(self, host: str, port: int, key: str) -> None:
        self.host, self.port = host, port
        self.head = f"Host: {host}:{port}\r\nX-API-Key: {key}\r\n"
        self.reader: asyncio.StreamReader | None = None
        self.writer: asyncio.StreamWriter | None = None

    async def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.reader = self.writer = None

    async def request(self, method: str, path: str, body: bytes | None = None) -> int:
        if self.writer is None:
            self.reader, self.writer = await asyncio.open_connection(self.host, self.port)
        assert self.reader is not None
        extra = ("" if body is None else
                 f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n")
        self.writer.write(f"{method} {path} HTTP/1.1\r\n{self.head}{extra}\r\n".encode()
                          + (body or b""))
        try:
            status_line = await self.reader.readuntil(b"\r\n")
            head = await self.reader.readuntil(b"\r\n\r\n")
        except (asyncio.IncompleteReadError, ConnectionError) as err:
            await self.close()
            raise ConnectionError(f"no answer: {err}") from None
        length, close = None, False
        for line in head.split(b"\r\n"):
            name, _, value = line.partition(b":")
            name = name.strip().lower()
            if name == b"content-length":
                length = int(value)
            elif name == b"connection" and value.strip().lower() == b"close":
                close = True
        if length is None:
            await self.close()
            raise ConnectionError("an answer without Content-Length")
        await self.reader.readexactly(length)
        if close:
            await self.close()
        return int(status_line.split(b" ", 2)[1])


async def _client(
    base: str, key: str, studies: list[int], stop_at: float, cost_s: float, seed: int,
    out: dict[str, list[float]], statuses: dict[str, dict[int, int]], errors: list[str],
    mix: tuple[tuple[str, int], ...] = MIX,
) -> None:
    rng = random.Random(seed)
    names = [m for m, _ in mix]
    weights = [w for _, w in mix]
    host, _, port = base.removeprefix("http://").partition(":")
    conn = _Http(host, int(port), key)
    document = json.dumps(_document(cost_s)).encode()
    try:
        while time.monotonic() < stop_at:
            kind = rng.choices(names, weights)[0]
            sid = rng.choice(studies)
            t0 = time.perf_counter()
            try:
                if kind == "get_study":
                    call = conn.request("GET", f"/studies/{sid}")
                elif kind == "list_studies":
                    call = conn.request("GET", "/studies?limit=20")
                elif kind == "list_runs":
                    call = conn.request("GET", f"/studies/{sid}/runs")
                elif kind == "preview":
                    call = conn.request("POST", "/studies/preview", document)
                else:
                    call = conn.request("POST", "/studies", document)
                status = await asyncio.wait_for(call, timeout=10.0)
            except (TimeoutError, ConnectionError, OSError) as err:
                await conn.close()
                errors.append(f"{kind}: {type(err).__name__}")
                continue
            out[kind].append(time.perf_counter() - t0)
            statuses[kind][status] = statuses[kind].get(status, 0) + 1
            if status >= 500 and status != 503:
                errors.append(f"{kind}: {status}")
    finally:
        await conn.close()


def _cpu_s(pid: int) -> float:
    """CPU seconds (user + system) a process and its children (uvicorn's workers) have
    used, from /proc."""
    total = 0.0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            _, rest = stat.read_text().rsplit(")", 1)
        except OSError:
            continue
        fields = rest.split()
        if stat.parent.name == str(pid) or fields[1] == str(pid):
            total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return total


def _machine_busy_s() -> float:
    """CPU seconds the whole machine has spent busy (every core, everything but idle and
    I/O wait), from /proc/stat."""
    fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    return (sum(fields[:8]) - fields[3] - fields[4]) / os.sysconf("SC_CLK_TCK")


def _self_cpu_s() -> float:
    """CPU seconds of this process: the load generator's 64 clients."""
    t = os.times()
    return t.user + t.system


def _cpu_split(before: dict[str, float], after: dict[str, float], requests: int,
               cores: int) -> dict[str, float]:
    """Where the machine's CPU went over the window, ms per request: the API, the bench's
    own clients, the simulation worker and everything else (PostgreSQL, Redis, other
    processes), and the ceiling in requests/s were the API alone on every core."""
    per = {k: 1000.0 * (after[k] - before[k]) / max(requests, 1) for k in before}
    per["other"] = per.pop("machine") - per["api"] - per["clients"] - per["worker"]
    per["api_alone_on_every_core_req_s"] = cores * 1000.0 / max(per["api"], 1e-9)
    return {k: round(v, 2) for k, v in per.items()}


def _pct(values: list[float], q: float) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def _key(env: dict[str, str], owner: str, code: str) -> str:
    """Migrate and create a key with the code under test (its own migrations)."""
    done = subprocess.run(
        [sys.executable, "-m", "api.cli", "apikey", "create", "--owner", owner],
        env=env, cwd=code.split(os.pathsep)[0], capture_output=True, text=True, timeout=120,
    )
    if done.returncode != 0:
        raise RuntimeError(done.stderr[-2000:])
    return done.stdout.strip()


def run_one(kind: str, clients: int, seconds: float, cost_s: float, n_studies: int,
            tmp: Path, api_workers: int | None = 1, code: tuple[str, str] = ("this", str(ROOT)),
            warmup_s: float = 0.0, routes: tuple[str, ...] = ()) -> dict[str, Any]:
    """One database, one version of the code (``code``: label and PYTHONPATH; a label
    ``NAME@N`` runs that code with N API processes); ``routes``: each of these requests
    alone, one window each, instead of the mix."""
    label, pythonpath = code
    if "@" in label:
        api_workers = int(label.rpartition("@")[2])
    with _database(kind, tmp) as url:
        prefix = f"load-{uuid.uuid4().hex[:6]}"
        env = dict(os.environ, PYTHONPATH=pythonpath, DEMDOE_DATABASE_URL=url,
                   DEMDOE_RUNS_ROOT=str(tmp / f"runs-{kind}-{label}"), DEMDOE_QUEUE_PREFIX=prefix,
                   DEMDOE_REQUIRE_SOLVER="0", DEMDOE_MAX_RUNNING_STUDIES="100000",
                   DEMDOE_MAX_QUEUED_RUNS="10000000")
        if pythonpath == str(ROOT):
            upgrade(url)
            with session_scope(url) as s:
                key = create_key(s, f"load-{kind}", "user")
        else:
            key = _key(env, f"load-{kind}", pythonpath)
        cwd = Path(pythonpath.split(os.pathsep)[0])
        workers = [] if api_workers is None else ["--workers", str(api_workers)]
        port = _free_port()
        base = f"http://127.0.0.1:{port}"
        procs = [
            _start(["api.cli", "serve", "--port", str(port), "--log-level", "warning",
                    *workers], env, tmp / f"api-{kind}-{label}.log", cwd),
            _start(["worker.cli", "worker", "--queues", "simulation", "--concurrency", "2",
                    "--name", f"{prefix}-sim", "--loglevel", "WARNING"], env,
                   tmp / f"sim-{kind}-{label}.log", cwd),
        ]
        try:
            deadline = time.monotonic() + 60
            while True:
                try:
                    if httpx.get(f"{base}/health", timeout=1).status_code == 200:
                        break
                except httpx.HTTPError:
                    pass
                if time.monotonic() > deadline:
                    raise RuntimeError((tmp / f"api-{kind}-{label}.log").read_text()[-2000:])
                time.sleep(0.2)
            with httpx.Client(base_url=base, headers={"X-API-Key": key}, timeout=30) as c:
                studies = []
                for _ in range(n_studies):
                    r = c.post("/studies", json=_document(cost_s))
                    r.raise_for_status()
                    studies.append(int(r.json()["id"]))
            out: dict[str, list[float]] = defaultdict(list)
            statuses: dict[str, dict[int, int]] = defaultdict(dict)
            errors: list[str] = []

            async def all_clients(span: float, out: dict[str, list[float]],
                                  statuses: dict[str, dict[int, int]], errors: list[str],
                                  mix: tuple[tuple[str, int], ...] = MIX) -> None:
                stop_at = time.monotonic() + span
                await asyncio.gather(*(
                    _client(base, key, studies, stop_at, cost_s, i, out, statuses, errors, mix)
                    for i in range(clients)
                ))

            if warmup_s > 0:  # every API process started and its first requests served
                asyncio.run(all_clients(warmup_s, defaultdict(list), defaultdict(dict), []))
            route_cpu: dict[str, float] = {}

            def cpu_now() -> dict[str, float]:
                return {"api": _cpu_s(procs[0].pid), "clients": _self_cpu_s(),
                        "worker": _cpu_s(procs[1].pid), "machine": _machine_busy_s()}

            t0 = time.monotonic()
            split0 = cpu_now()
            cpu0 = split0["api"]
            if not routes:
                asyncio.run(all_clients(seconds, out, statuses, errors))
            for route in routes:  # each alone: the API's CPU over its window is its own
                before, n_before = _cpu_s(procs[0].pid), len(out[route])
                asyncio.run(all_clients(seconds, out, statuses, errors, ((route, 1),)))
                route_cpu[route] = round(1000 * (_cpu_s(procs[0].pid) - before)
                                         / max(1, len(out[route]) - n_before), 2)
            wall = time.monotonic() - t0
            split1 = cpu_now()
            api_cpu = split1["api"] - cpu0
            with httpx.Client(base_url=base, headers={"X-API-Key": key}, timeout=30) as c:
                running = sum(
                    1 for sid in studies
                    if c.get(f"/studies/{sid}").json()["state"] == "running"
                )
        finally:
            _stop(procs)
    total = sum(len(v) for v in out.values())
    gets = [x for k in GETS for x in out[k]]
    refused = sum(st.get(503, 0) for st in statuses.values())
    rows = {
        k: {
            "n": len(out[k]),
            "p50_ms": _ms(_pct(out[k], 0.5)),
            "p99_ms": _ms(_pct(out[k], 0.99)),
            "mean_ms": _ms(statistics.fmean(out[k]) if out[k] else None),
            "statuses": {str(c): n for c, n in sorted(statuses[k].items())},
            **({"api_cpu_ms_per_request": route_cpu[k]} if k in route_cpu else {}),
        }
        for k, _ in MIX
        if not routes or k in routes
    }
    return {
        "code": label,
        "database": kind,
        "clients": clients,
        "api_workers": api_workers,
        "seconds": round(wall, 1),
        "studies_running_at_end": running,
        "requests": total,
        "requests_per_s": round(total / wall, 1),
        "api_cpu_s": round(api_cpu, 2),
        "load_average": os.getloadavg()[0],
        "api_cpu_ms_per_request": round(1000 * api_cpu / max(total, 1), 2),
        "cpu_ms_per_request": _cpu_split(split0, split1, total, os.cpu_count() or 1),
        "get_p50_ms": _ms(_pct(gets, 0.5)),
        "get_p99_ms": _ms(_pct(gets, 0.99)),
        "errors": len(errors),
        "error_kinds": sorted(set(errors))[:10],
        "refused_503": refused,
        "routes_alone": list(routes),
        "by_request": rows,
    }


def _ms(v: float | None) -> float | None:
    return None if v is None else round(1000 * v, 1)


def _table(results: list[dict[str, Any]]) -> str:
    lines = [f"{'code':<8}{'db':<11}{'request':<14}{'n':>7}{'p50 ms':>9}{'p99 ms':>9}"
             f"{'API CPU ms':>12}  statuses"]
    for res in results:
        head = f"{res['code']:<8}{res['database']:<11}"
        for k, row in res["by_request"].items():
            cpu = row.get("api_cpu_ms_per_request", "")  # a route measured alone
            lines.append(f"{head}{k:<14}{row['n']:>7}{row['p50_ms'] or 0:>9}"
                         f"{row['p99_ms'] or 0:>9}{cpu:>12}  {row['statuses']}")
        lines.append(
            f"{head}{'ALL':<14}{res['requests']:>7}  {res['requests_per_s']} "
            f"req/s, GET p50 {res['get_p50_ms']} ms p99 {res['get_p99_ms']} ms, "
            f"errors {res['errors']}, 503 {res['refused_503']}, "
            f"API CPU {res['api_cpu_ms_per_request']} ms/request, "
            f"studies running at end {res['studies_running_at_end']}"
        )
        c = res["cpu_ms_per_request"]
        lines.append(
            f"{head}{'CPU':<14}ms a request: API {c['api']}, the bench's clients "
            f"{c['clients']}, simulation worker {c['worker']}, the rest (databases, Redis, "
            f"other processes) {c['other']}; the API alone on every core would cap at "
            f"{c['api_alone_on_every_core_req_s']:.0f} req/s"
        )
    return "\n".join(lines)


def _ratios(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each code against the first one, per database: medians over the rounds."""
    def med(rows: list[dict[str, Any]], get: Any) -> float | None:
        vals = [v for v in (get(r) for r in rows) if v is not None]
        return round(statistics.median(vals), 2) if vals else None

    out = []
    for db in dict.fromkeys(r["database"] for r in results):
        codes = list(dict.fromkeys(r["code"] for r in results if r["database"] == db))
        by = {c: [r for r in results if r["database"] == db and r["code"] == c] for c in codes}
        metrics = _metrics(results[0])
        for c in codes:
            row: dict[str, Any] = {"database": db, "code": c, "rounds": len(by[c])}
            for name, get in metrics.items():
                mine, first = med(by[c], get), med(by[codes[0]], get)
                row[name] = mine
                row[f"{name}_vs_{codes[0]}"] = (
                    round(mine / first, 2) if mine is not None and first else None
                )
            out.append(row)
    return out


def _metrics(result: dict[str, Any]) -> dict[str, Any]:
    """What the ratios compare: the mix's figures, or each route's measured alone."""
    routes = result.get("routes_alone") or []
    if routes:
        return {f"{k}_cpu_ms": (lambda r, k=k: r["by_request"][k]["api_cpu_ms_per_request"])
                for k in routes} | {
            f"{k}_p50_ms": (lambda r, k=k: r["by_request"][k]["p50_ms"]) for k in routes}
    return {
        "requests_per_s": lambda r: r["requests_per_s"],
        "get_p50_ms": lambda r: r["get_p50_ms"],
        "get_p99_ms": lambda r: r["get_p99_ms"],
        "create_p50_ms": lambda r: r["by_request"]["create"]["p50_ms"],
        "api_cpu_ms_per_request": lambda r: r["api_cpu_ms_per_request"],
    }


def _ratio_table(rows: list[dict[str, Any]]) -> str:
    names = [k for k in rows[0] if k not in ("database", "code", "rounds") and "_vs_" not in k]
    lines = [f"{'db':<11}{'code':<8}" + "".join(f"{n:>26}" for n in names)]
    for row in rows:
        first = next(k for k in row if "_vs_" in k).split("_vs_")[1]
        cells = "".join(
            "{:>26}".format(f"{row[n]} (x{row[n + '_vs_' + first]})") for n in names
        )
        lines.append(f"{row['database']:<11}{row['code']:<8}{cells}")
    return "\n".join(lines)


def _code(spec: str) -> tuple[str, str]:
    label, sep, path = spec.partition("=")
    if not sep or not label or not path:
        raise argparse.ArgumentTypeError("give LABEL=PYTHONPATH")
    if "@" in label and not label.rpartition("@")[2].isdigit():
        raise argparse.ArgumentTypeError("LABEL@N: N is a number of API processes")
    return label, path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.service_load", description=__doc__)
    p.add_argument("--clients", type=int, default=64)
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--studies", type=int, default=20)
    p.add_argument("--cost", type=float, default=2.0, help="seconds per surrogate run")
    p.add_argument("--databases", default="postgresql,sqlite")
    p.add_argument("--api-workers", type=int, default=None,
                   help="uvicorn worker processes (default: demdoe serve's own default)")
    p.add_argument("--code", type=_code, action="append", default=None,
                   help="LABEL=PYTHONPATH: a version of the code to measure (a checkout of "
                   "another commit, optionally with more path entries); repeat to compare "
                   "versions in one run, interleaved. LABEL@N runs it with N API processes "
                   "(e.g. new@1=. new@2=.). Default: this tree")
    p.add_argument("--warmup", type=float, default=3.0,
                   help="seconds of load before the measured window (not counted): every "
                   "API process has started and imported by then")
    p.add_argument("--rounds", type=int, default=1, help="runs of each (database, code)")
    p.add_argument("--routes", default="",
                   help="comma-separated requests of the mix (" + ", ".join(k for k, _ in MIX)
                   + ") to measure each alone, a window of --seconds each, instead of the mix")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "service_load.json")
    args = p.parse_args(argv)
    codes = args.code or [("this", str(ROOT))]
    routes = tuple(r for r in args.routes.split(",") if r)
    if unknown := set(routes) - {k for k, _ in MIX}:
        p.error(f"--routes: no such request {sorted(unknown)}")
    results = []
    with tempfile.TemporaryDirectory(prefix="demdoe-load-") as tmp:
        for kind in args.databases.split(","):
            for _ in range(args.rounds):
                for code in codes:
                    results.append(run_one(kind, args.clients, args.seconds, args.cost,
                                           args.studies, Path(tmp), args.api_workers, code,
                                           args.warmup, routes))
                    print(_table(results[-1:]), flush=True)
    print(_table(results))
    ratios = _ratios(results)
    if len(codes) > 1 or args.rounds > 1:
        print(_ratio_table(ratios))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    doc = {"command": "python -m bench.service_load " + " ".join(argv or sys.argv[1:]),
           "cpus": os.cpu_count(), "load_average_at_end": os.getloadavg(),
           "codes": dict(codes), "results": results, "medians": ratios}
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
