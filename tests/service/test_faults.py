"""The fault suite: real faults on a running service, each followed by the same checks.

The service here has a PostgreSQL cluster and a Redis of its own, on free ports (the suite
stops and restarts them), two simulation workers, an analysis worker and two beat processes
(their sweepers race on every lost run),
with a 3 s lease and a 4 s sweep grace. For each fault a 17-run surrogate study runs; after
it the study must reach ``done`` within a bound (lease + grace + margin), every run must be
completed exactly once (one ``completed`` event), and, during an outage, ``/ready`` says
503 with a short reason naming no host and a GET is 503, not 500. The faults: Redis
restarted empty, PostgreSQL stopped 20 s, kill -9 of a pool process, of a whole worker and a
beat, of a worker that took a run before claiming it, of a worker's main process alone, and
of the API mid-POST (before and after its commit). The races between deliveries are in
``test_races.py``.

``python -m pytest tests/service/test_faults.py -s -q`` prints each fault's recovery time
(fault to study done); docs/reliability.md has the figures.
"""

from __future__ import annotations

import contextlib
import glob
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from api.app import create_app
from store.db import dispose_all, session_scope
from store.dispatch import run_task_id
from store.keys import create_key
from store.migrate import upgrade
from store.settings import Settings
from store.tables import Run, Study
from tests.service.conftest import Service, make_settings, start_api
from tests.service.helpers import ROOT, current_dir, surrogate_document, wait_for
from worker.procgroup import PROCESS
from worker.sweeper import broker_messages

pytestmark = pytest.mark.timeout(300)

LEASE_S = 3.0
GRACE_S = 4.0
BEAT_S = 0.5
COST_S = 0.4
PG_DOWN_S = 20.0
# Runs left when a fault strikes (about 17 x COST_S / 2 workers), plus lease, grace, beat
# rounds, backoffs, and a loaded CI machine's slack.
BOUND_S = 17 * COST_S + LEASE_S + GRACE_S + 45.0
RECOVERY: dict[str, float] = {}
REFERENCE = "no fault (reference)"


def _bound(settings: Settings) -> float:
    """BOUND_S, or more on a machine so loaded that the undisturbed study itself took long:
    a fault's recovery includes the runs still to do, and they take there what they took
    in the reference (twice it, plus lease, grace and the backoffs after an outage). Kept
    well below the broker's visibility timeout, past which Redis hands a held message out
    again and would hide a run the service stranded."""
    ref = RECOVERY.get(REFERENCE)
    if ref is None:
        return BOUND_S
    return min(max(BOUND_S, 2 * ref + LEASE_S + GRACE_S + 30.0),
               0.8 * settings.broker_visibility_timeout_s)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


@dataclass
class OwnPostgres:
    """A throwaway PostgreSQL cluster (initdb as the postgres user; trust, loopback)."""

    data: Path
    port: int

    def _as_postgres(self, *cmd: str) -> None:
        subprocess.run(["runuser", "-u", "postgres", "--", *cmd], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)

    @property
    def bin(self) -> str:
        return sorted(glob.glob("/usr/lib/postgresql/*/bin"))[-1]

    def init(self) -> None:
        shutil.chown(self.data, "postgres", "postgres")
        self._as_postgres(f"{self.bin}/initdb", "-D", str(self.data), "-A", "trust",
                          "-U", "postgres")

    def start(self) -> None:
        self._as_postgres(
            f"{self.bin}/pg_ctl", "-D", str(self.data), "-w", "-l", str(self.data / "log"),
            "-o", f"-p {self.port} -k {self.data} -c listen_addresses=127.0.0.1", "start",
        )

    def stop(self) -> None:
        self._as_postgres(f"{self.bin}/pg_ctl", "-D", str(self.data), "-w", "-m", "fast",
                          "stop")

    @property
    def url(self) -> str:
        return f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/postgres"


@dataclass
class OwnRedis:
    port: int
    proc: subprocess.Popen[bytes] | None = None

    def start(self) -> None:
        self.proc = subprocess.Popen(
            ["redis-server", "--bind", "127.0.0.1", "--port", str(self.port), "--save", "",
             "--appendonly", "no"],
            stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True,
        )
        import redis

        wait_for(lambda: _pings(redis.Redis(port=self.port)), 10, "Redis to answer")

    def kill(self) -> None:
        assert self.proc is not None
        self.proc.kill()
        self.proc.wait()

    @property
    def url(self) -> str:
        return f"redis://127.0.0.1:{self.port}/0"


def _pings(client: Any) -> bool:
    try:
        return bool(client.ping())
    except Exception:
        return False
    finally:
        client.close()


@dataclass
class Stack:
    svc: Service
    pg: OwnPostgres
    redis: OwnRedis
    beats: list[subprocess.Popen[bytes]]


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    base = tmp_path_factory.mktemp("faults")
    # Outside pytest's root-only temporary tree: the postgres user must reach it.
    pg = OwnPostgres(Path(tempfile.mkdtemp(prefix="demdoe-faults-pg-")), _free_port())
    pg.init()
    pg.start()
    rd = OwnRedis(_free_port())
    rd.start()
    settings = make_settings(
        pg.url, base / "runs", f"demdoe-faults-{uuid.uuid4().hex[:8]}", redis_url=rd.url,
        lease_s=LEASE_S, sweep_grace_s=GRACE_S, beat_interval_s=BEAT_S, max_retries=2,
    )
    upgrade(pg.url)
    with session_scope(pg.url) as s:
        keys = {"alice": create_key(s, "alice-faults")}
    svc = Service("faults", settings, TestClient(create_app(settings, migrate=False),
                                                 raise_server_exceptions=False), keys, base)
    for queue, name in (("simulation", "simA"), ("simulation", "simB"), ("analysis", "ana")):
        svc.start_worker(queue, 1, name)
    # Two beats, a mistake an operator can make: their sweepers race on every lost run.
    beats = [
        subprocess.Popen(
            [sys.executable, "-m", "worker.cli", "beat"], env=svc.env,
            stdout=(base / f"beat{i}.log").open("ab"), stderr=subprocess.STDOUT, cwd=ROOT,
            start_new_session=True,
        )
        for i in (1, 2)
    ]
    yield Stack(svc, pg, rd, beats)
    for beat in beats:
        if beat.poll() is None:
            os.killpg(beat.pid, signal.SIGTERM)
            beat.wait(timeout=20)
    svc.stop_workers()
    svc.client.close()
    dispose_all()
    rd.kill()
    pg.stop()
    shutil.rmtree(pg.data, ignore_errors=True)
    if RECOVERY:
        print("\nfault                          recovery (fault -> study done)")
        for name, secs in RECOVERY.items():
            print(f"{name:30s} {secs:6.1f} s")


def _submit(svc: Service) -> int:
    return svc.submit(surrogate_document(cost_s=COST_S))


def _running(svc: Service, sid: int) -> list[Run]:
    with session_scope(svc.settings.database_url) as s:
        rows = list(s.scalars(select(Run).where(Run.study_id == sid, Run.state == "running")))
        s.expunge_all()
    return rows


def _check_recovered(svc: Service, sid: int, fault: str, since: float) -> None:
    h = svc.headers("alice")
    study = wait_for(
        lambda: (b := svc.client.get(f"/studies/{sid}", headers=h)).status_code == 200
        and b.json()["state"] in ("done", "stopped", "cancelled") and b.json(),
        _bound(svc.settings),
        f"the study to finish after: {fault}",
        step=0.2,
    )
    RECOVERY[fault] = round(time.monotonic() - since, 1)
    assert study["state"] == "done", study
    done = svc.completed_counts(sid)
    assert done == {n: 1 for n in range(1, 18)}, done
    svc.assert_files_hold_the_results(sid)  # one attempt directory won


def _not_ready(svc: Service, part: str, port: int) -> None:
    """``/ready`` is 503 and says the part is down, in a short reason that names neither
    the host nor the port of the part's URL."""
    ready = svc.client.get("/ready")
    assert ready.status_code == 503, ready.text
    check = ready.json()[part]
    assert check["ok"] is False and 0 < len(check["error"]) <= 80, check
    assert "127.0.0.1" not in ready.text and str(port) not in check["error"], ready.text


def test_no_fault(stack: Stack) -> None:
    """The reference: the same study with nothing going wrong."""
    svc = stack.svc
    sid = _submit(svc)
    wait_for(lambda: _running(svc, sid), 60, "a run to start")
    _check_recovered(svc, sid, REFERENCE, time.monotonic())


def test_redis_restarted_empty(stack: Stack) -> None:
    svc = stack.svc
    sid = _submit(svc)
    wait_for(lambda: _running(svc, sid), 60, "a run to start")
    stack.redis.kill()
    since = time.monotonic()
    _not_ready(svc, "redis", stack.redis.port)
    stack.redis.start()  # empty: every queued message is gone
    _check_recovered(svc, sid, "Redis restarted empty", since)


def test_postgresql_stopped_for_20_s(stack: Stack) -> None:
    svc = stack.svc
    sid = _submit(svc)
    wait_for(lambda: _running(svc, sid), 60, "a run to start")
    stack.pg.stop()
    since = time.monotonic()
    try:
        _not_ready(svc, "database", stack.pg.port)
        r = svc.client.get(f"/studies/{sid}", headers=svc.headers("alice"))
        assert r.status_code == 503, r.text
        time.sleep(max(0.0, PG_DOWN_S - (time.monotonic() - since)))
    finally:
        stack.pg.start()
    _check_recovered(svc, sid, "PostgreSQL stopped 20 s", since)


def test_pool_child_killed(stack: Stack) -> None:
    svc = stack.svc
    sid = _submit(svc)
    (victim, *_) = wait_for(lambda: _running(svc, sid), 60, "a run to start")
    info = wait_for(
        lambda: (p := current_dir(svc.settings.runs_root, sid, victim.run_no) / PROCESS)
        .is_file() and json.loads(p.read_text()), 30, "its process")
    os.kill(info["supervisor_pid"], signal.SIGKILL)
    _check_recovered(svc, sid, "kill -9 a pool child", time.monotonic())


def test_worker_and_a_beat_killed(stack: Stack) -> None:
    svc = stack.svc
    sid = _submit(svc)
    wait_for(lambda: _running(svc, sid), 60, "a run to start")
    victim = svc.workers[0]
    os.killpg(victim.pid, signal.SIGKILL)  # main process, pool and run
    os.killpg(stack.beats[0].pid, signal.SIGKILL)  # and one beat: the other must recover
    since = time.monotonic()
    victim.wait()
    stack.beats[0].wait()
    svc.workers.remove(victim)
    _check_recovered(svc, sid, "kill -9 a worker and a beat", since)
    _no_stale_copy(svc, sid)


def _no_stale_copy(svc: Service, sid: int) -> None:
    """No message of the study is left in Redis's unacknowledged set: the dead worker's was
    dropped by the sweeper, so Redis never hands a copy out after its visibility timeout."""
    import redis

    def held() -> set[str]:
        client = redis.Redis.from_url(svc.settings.redis_url)
        try:
            found = broker_messages(client, (), svc.settings.queue_prefix).held
        finally:
            client.close()
        return {t for t in found if f"-study-{sid}-" in t}

    wait_for(lambda: not held(), 15, "the study's messages to leave the unacknowledged set")


def _children(pid: int) -> list[int]:
    return [int(p) for p in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]


def _taken_not_claimed(svc: Service, sid: int, held_s: float) -> list[int]:
    """Runs still queued whose message a worker has held unacknowledged for ``held_s``."""
    import redis

    client = redis.Redis.from_url(svc.settings.redis_url)
    try:
        held = broker_messages(client, (), svc.settings.queue_prefix).held
    finally:
        client.close()
    with session_scope(svc.settings.database_url) as s:
        nonce = s.scalar(select(Study.task_nonce).where(Study.id == sid))
        queued = s.scalars(select(Run.run_no).where(Run.study_id == sid,
                                                    Run.state == "queued")).all()
    now = time.time()
    prefix = svc.settings.queue_prefix
    return [n for n in queued
            if any(at < now - held_s for _, at in held.get(run_task_id(prefix, sid, n, nonce),
                                                          ()))]


def test_worker_killed_between_taking_a_run_and_claiming_it(stack: Stack) -> None:
    """The worker took a run's message (it is unacknowledged in Redis) and died before its
    claim: the run is still queued, with no lease, and its message is held by nobody. Redis
    would hand it out again only after the visibility timeout (150 s here, 7.5 h by default);
    the sweeper must send it again after its grace. (This is the window the loaded CI
    machine hit in ``test_worker_and_a_beat_killed``: killed while taking its next run.)"""
    svc = stack.svc
    victim = svc.start_worker("simulation", 1, "simC")
    (child,) = _children(victim.pid)
    os.kill(child, signal.SIGSTOP)  # the pool process takes the run and never claims it
    try:
        sid = _submit(svc)
        wait_for(lambda: _taken_not_claimed(svc, sid, 2.0), 60, "the victim to take a run")
    finally:
        os.killpg(victim.pid, signal.SIGKILL)
    since = time.monotonic()
    victim.wait()
    svc.workers.remove(victim)
    _check_recovered(svc, sid, "kill -9 a worker before a claim", since)
    _no_stale_copy(svc, sid)



def _start_api(svc: Service) -> tuple[str, subprocess.Popen[bytes]]:
    """``demdoe serve`` as a real process on the suite's database and Redis."""
    return start_api(svc, timeout=60)


def _kill(proc: subprocess.Popen[bytes]) -> None:
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def _post_in_background(url: str, svc: Service, doc: dict[str, Any]) -> None:
    """POST the study from a thread (its answer never comes: the API is killed)."""
    import threading

    import httpx

    def post() -> None:
        with contextlib.suppress(httpx.HTTPError):
            httpx.post(f"{url}/studies", json=doc, headers=svc.headers("alice"), timeout=60)

    threading.Thread(target=post, daemon=True).start()


def _stored(svc: Service, name: str) -> tuple[int, int] | None:
    """(study id, its runs) of the study named ``name``, or ``None`` when absent."""
    with session_scope(svc.settings.database_url) as s:
        sid = s.scalar(select(Study.id).where(Study.name == name))
        if sid is None:
            return None
        runs = s.scalar(select(func.count()).select_from(Run).where(Run.study_id == sid))
    return int(sid), int(runs or 0)


def test_the_api_killed_mid_post_stores_all_or_nothing(stack: Stack) -> None:
    """Killed while its transaction waits (a lock held on ``runs``: the study row is in,
    its runs are not): nothing is stored. Killed after its commit, while it sends the runs'
    messages (Redis stopped under it): the whole study is stored and beat's sweeper sends
    its runs. There is no Idempotency-Key: a client that lost the answer looks for its
    study (by name) before posting again."""
    import psycopg

    svc = stack.svc
    doc = surrogate_document(cost_s=COST_S)
    doc["name"] = first = f"killed-before-commit-{uuid.uuid4().hex[:6]}"
    url, api = _start_api(svc)
    try:
        with psycopg.connect(stack.pg.url.replace("+psycopg", "")) as lock, \
                psycopg.connect(stack.pg.url.replace("+psycopg", ""), autocommit=True) as look:
            lock.execute("LOCK TABLE runs IN EXCLUSIVE MODE")
            _post_in_background(url, svc, doc)
            wait_for(lambda: look.execute(
                "SELECT count(*) FROM pg_stat_activity WHERE wait_event_type = 'Lock' "
                "AND query ILIKE 'INSERT INTO runs%'").fetchone() == (1,), 30,
                "the API's insert of the runs to wait for the lock")
            _kill(api)
            lock.rollback()
    finally:
        if api.poll() is None:
            _kill(api)
    assert _stored(svc, first) is None

    doc["name"] = second = f"killed-after-commit-{uuid.uuid4().hex[:6]}"
    url, api = _start_api(svc)
    assert stack.redis.proc is not None
    os.kill(stack.redis.proc.pid, signal.SIGSTOP)
    try:
        _post_in_background(url, svc, doc)
        stored = wait_for(lambda: _stored(svc, second), 30, "the study to be committed")
        _kill(api)
    finally:
        os.kill(stack.redis.proc.pid, signal.SIGCONT)
        if api.poll() is None:
            _kill(api)
    since = time.monotonic()
    sid, runs = stored
    assert runs == 17  # the study and every run, committed together
    _check_recovered(svc, sid, "kill -9 the API after its commit", since)


def _live(pgid: int) -> list[int]:
    """Processes of the group ``pgid`` still alive (a zombie counts as dead)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # it exited meanwhile
            continue
        if fields[0] not in ("Z", "X") and int(fields[2]) == pgid:
            found.append(int(stat.parent.name))
    return found


def test_a_worker_main_process_killed_alone(stack: Stack) -> None:
    """``kill -9`` of a simulation worker's main process only (not its process group, as
    ``test_worker_and_a_beat_killed`` does), while its pool process runs a run. Nothing of
    the worker may outlive it: the pool process dies with its parent (Celery's prefork sets
    it ``PR_SET_PDEATHSIG``), and the run's own process group with the pool process
    (``worker/procgroup.py``), so no orphan computes on or writes. The run's lease then
    runs out and the sweeper sends it again to the other worker; nothing is left to Redis's
    visibility timeout."""
    svc = stack.svc
    victim = svc.start_worker("simulation", 1, "simD")
    (pool,) = _children(victim.pid)
    sid = _submit(svc)
    held = wait_for(lambda: [r for r in _running(svc, sid)
                             if (r.worker or "").startswith("simD@")], 60,
                    "the victim to run one of the study's runs")
    info = wait_for(
        lambda: (p := current_dir(svc.settings.runs_root, sid, held[0].run_no) / PROCESS)
        .is_file() and json.loads(p.read_text()), 30, "its process")
    assert info["supervisor_pid"] == pool, info
    os.kill(victim.pid, signal.SIGKILL)  # its main process alone
    since = time.monotonic()
    victim.wait()
    svc.workers.remove(victim)
    try:
        wait_for(lambda: not _live(victim.pid) and not _live(info["pgid"]), 30,
                 "the pool process and the run's process group to die with the worker")
        _check_recovered(svc, sid, "kill -9 a worker's main process alone", since)
        _no_stale_copy(svc, sid)
    finally:  # what the assertion found left over, if anything
        for group in (victim.pid, info["pgid"]):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(group, signal.SIGKILL)
