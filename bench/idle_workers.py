"""What the service's workers cost when there is nothing to do: CPU per process, idle.

For each version of the code (``--code LABEL=PYTHONPATH``, repeatable; default this tree)
and each database (a throwaway SQLite file, a throwaway PostgreSQL database on
127.0.0.1:5432), it starts what ``demdoe up`` starts besides the API, as the product starts
them (``python -m worker.cli``): a simulation worker (``--concurrency 2``, as the test
fixtures' ``live`` workers), an analysis worker (``--concurrency 1``) and beat, on the local
Redis with queues of their own. With ``--warm N`` (default 3) N small surrogate studies are
first run through them at once by a real API (``demdoe serve``, stopped after), so the
workers are idle *after* work, as the test session's workers are between modules. Then, after
``--settle`` seconds, every process of each part (a worker's main process and its pool
processes) is read from ``/proc/PID/stat`` (user + system ticks) at the start and the end
of a window of ``--seconds``: CPU % of one core per process over the window, beside the CPU
seconds the process had used before it (start-up and warm-up) and the ``ps``-style figure
(all CPU since the process started over its age), which is what a look at ``ps`` or a
lifetime average reports for a worker started seconds ago. Every version's parts run at
the same time, so a before/after sees the same machine. Prints a table, writes JSON.
Usage: python -m bench.idle_workers [--code before=/tmp/before --code after=.] [--seconds 60]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from bench.service_load import _code, _database, _free_port, _key, _start, _stop  # noqa: E402
from tests.service.helpers import surrogate_document  # noqa: E402

TICK = os.sysconf("SC_CLK_TCK")
PARTS = (  # (part, worker.cli arguments)
    ("simulation", ["worker", "--queues", "simulation", "--concurrency", "2"]),
    ("analysis", ["worker", "--queues", "analysis", "--concurrency", "1"]),
    ("beat", ["beat"]),
)


def _stat(pid: int) -> tuple[int, int, int] | None:
    """(parent pid, user + system ticks, start time in ticks after boot) of a live
    process, from /proc/PID/stat."""
    try:
        _, rest = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)
    except OSError:
        return None
    fields = rest.split()
    return int(fields[1]), int(fields[11]) + int(fields[12]), int(fields[19])


def _uptime_ticks() -> float:
    return float(Path("/proc/uptime").read_text().split()[0]) * TICK


def _tree(pid: int) -> list[int]:
    """``pid`` and its children (a worker's pool processes), main process first."""
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        got = _stat(int(stat.parent.name))
        if got is not None and got[0] == pid:
            kids.append(int(stat.parent.name))
    return [pid, *sorted(kids)]


def _wait_ready(log: Path, proc: subprocess.Popen[bytes], what: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while "ready." not in log.read_text(errors="replace"):
        if proc.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f"{what} did not start:\n" + log.read_text()[-3000:])
        time.sleep(0.2)


def _warm(env: dict[str, str], cwd: Path, tmp: Path, tag: str, studies: int) -> float:
    """Run ``studies`` small studies at once through the workers (a real API, stopped
    after: several finish close together, so analyses queue behind each other); seconds."""
    key = _key(env, f"idle-{tag}", str(cwd))
    port = _free_port()
    api = _start(["api.cli", "serve", "--port", str(port), "--log-level", "warning"], env,
                 tmp / f"api-{tag}.log", cwd)
    base = f"http://127.0.0.1:{port}"
    t0 = time.monotonic()
    try:
        deadline = time.monotonic() + 120
        with httpx.Client(base_url=base, headers={"X-API-Key": key}, timeout=30) as c:
            while True:
                with contextlib.suppress(httpx.HTTPError):
                    if c.get("/health").status_code == 200:
                        break
                if time.monotonic() > deadline:
                    raise RuntimeError((tmp / f"api-{tag}.log").read_text()[-2000:])
                time.sleep(0.2)
            t0 = time.monotonic()
            sids = []
            for _ in range(studies):
                r = c.post("/studies", json=surrogate_document(cost_s=0.02))
                r.raise_for_status()
                sids.append(r.json()["id"])
            for sid in sids:
                while (state := c.get(f"/studies/{sid}").json()["state"]) != "done":
                    if time.monotonic() > deadline + 600:
                        raise RuntimeError(f"the warm-up study {sid} is still {state}")
                    time.sleep(0.5)
    finally:
        _stop([api])
    return time.monotonic() - t0


def _measure(groups: dict[tuple[str, str, str], subprocess.Popen[bytes]],
             seconds: float) -> list[dict[str, Any]]:
    """CPU % of one core of every process of every part over one window of ``seconds``."""
    pids = {k: _tree(p.pid) for k, p in groups.items()}
    t0 = time.monotonic()
    before = {pid: _stat(pid) for ps in pids.values() for pid in ps}
    time.sleep(seconds)
    after = {pid: _stat(pid) for ps in pids.values() for pid in ps}
    wall = time.monotonic() - t0
    now = _uptime_ticks()
    rows = []
    for (label, db, part), ps in pids.items():
        for i, pid in enumerate(ps):
            b, a = before[pid], after[pid]
            role = "main" if i == 0 else f"pool {i}"
            if b is None or a is None:
                rows.append({"code": label, "database": db, "part": part, "process": role,
                             "pid": pid, "cpu_percent": None})
                continue
            age_s = (now - a[2]) / TICK
            rows.append({"code": label, "database": db, "part": part, "process": role,
                         "pid": pid, "cpu_percent": round(100 * (a[1] - b[1]) / TICK / wall, 2),
                         "cpu_s_before_window": round(b[1] / TICK, 2),
                         "age_s": round(age_s, 1),
                         "ps_style_percent": round(100 * a[1] / TICK / max(age_s, 1e-9), 2)})
    return rows


def _table(rows: list[dict[str, Any]]) -> str:
    lines = [f"{'code':<10}{'db':<12}{'part':<12}{'process':<9}{'idle CPU %':>11}"
             f"{'CPU s before':>13}{'age s':>7}{'ps-style %':>11}"]
    for r in rows:
        head = f"{r['code']:<10}{r['database']:<12}{r['part']:<12}{r['process']:<9}"
        if r["cpu_percent"] is None:
            lines.append(head + f"{'gone':>11}")
            continue
        lines.append(head + f"{r['cpu_percent']:>11.2f}{r['cpu_s_before_window']:>13.2f}"
                     f"{r['age_s']:>7.0f}{r['ps_style_percent']:>11.1f}")
    totals: dict[tuple[str, str], float] = {}
    for r in rows:
        key = (r["code"], r["database"])
        totals[key] = totals.get(key, 0.0) + (r["cpu_percent"] or 0.0)
    for (label, db), total in totals.items():
        lines.append(f"{label:<10}{db:<12}{'all':<12}{'':<9}{total:>11.2f}")
    return "\n".join(lines)


def _start_parts(groups: dict[tuple[str, str, str], subprocess.Popen[bytes]], label: str,
                 db: str, pythonpath: str, url: str, tmp: Path,
                 extra: dict[str, str]) -> dict[str, str]:
    """Start the simulation worker, the analysis worker and beat of one code on one
    database (added to ``groups`` as they start); the environment they share."""
    tag = f"{label}-{db}"
    prefix = f"idle-{uuid.uuid4().hex[:6]}"
    env = dict(os.environ, PYTHONPATH=pythonpath, DEMDOE_DATABASE_URL=url,
               DEMDOE_RUNS_ROOT=str(tmp / f"runs-{tag}"), DEMDOE_QUEUE_PREFIX=prefix,
               DEMDOE_REQUIRE_SOLVER="0", **extra)
    cwd = Path(pythonpath.split(os.pathsep)[0])
    for part, cli in PARTS:
        log = tmp / f"{part}-{tag}.log"
        names = ["--name", f"{prefix}-{part}@bench"] if cli[0] == "worker" else []
        proc = _start(["worker.cli", *cli, *names, "--loglevel", "INFO"], env, log, cwd)
        groups[(label, db, part)] = proc
        if cli[0] == "worker":  # one at a time: each migrates the database first
            _wait_ready(log, proc, f"{tag} {part} worker", 120)
    return env


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.idle_workers", description=__doc__)
    p.add_argument("--code", type=_code, action="append", default=None,
                   help="LABEL=PYTHONPATH: a version of the code (e.g. a git archive of "
                   "another commit); repeat to measure versions side by side. Default: this")
    p.add_argument("--databases", default="sqlite,postgresql")
    p.add_argument("--seconds", type=float, default=60.0, help="the measured window")
    p.add_argument("--settle", type=float, default=10.0,
                   help="seconds between the parts being ready (and warmed) and the window")
    p.add_argument("--warm", type=int, default=3,
                   help="studies (17 surrogate runs each) run through the workers at once "
                   "before the window; 0: measure workers that never ran a task")
    p.add_argument("--env", action="append", default=[],
                   help="NAME=VALUE for every part (e.g. DEMDOE_CANCEL_POLL_S=0.1, as the tests)")
    p.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "idle_workers.json")
    args = p.parse_args(argv)
    codes = args.code or [("this", str(ROOT))]
    extra = dict(e.split("=", 1) for e in args.env)
    groups: dict[tuple[str, str, str], subprocess.Popen[bytes]] = {}
    warm_s: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="demdoe-idle-") as tmp_name, \
            contextlib.ExitStack() as databases:
        tmp = Path(tmp_name)
        try:  # the parts stop before their databases are dropped
            for db in args.databases.split(","):
                for label, pythonpath in codes:
                    url = databases.enter_context(_database(db, tmp))
                    tag = f"{label}-{db}"
                    env = _start_parts(groups, label, db, pythonpath, url, tmp, extra)
                    if args.warm:
                        warm_s[tag] = round(_warm(env, Path(pythonpath.split(os.pathsep)[0]),
                                                  tmp, tag, args.warm), 1)
            time.sleep(args.settle)
            load_before = os.getloadavg()
            rows = _measure(groups, args.seconds)
            load_after = os.getloadavg()
        finally:
            _stop(list(groups.values()))
    print(_table(rows))
    print(f"load average before / after the window: {load_before[0]:.2f} / {load_after[0]:.2f}"
          f" ({os.cpu_count()} CPUs); warm-up study seconds: {warm_s}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    doc = {"command": "python -m bench.idle_workers " + " ".join(argv or sys.argv[1:]),
           "cpus": os.cpu_count(), "seconds": args.seconds, "settle_s": args.settle,
           "warm": args.warm, "warm_study_s": warm_s, "env": extra,
           "load_average_before": load_before, "load_average_after": load_after,
           "codes": dict(codes), "rows": rows}
    args.out.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
