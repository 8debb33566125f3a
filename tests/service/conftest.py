"""Real parts for the service tests: SQLite and PostgreSQL, Redis, Celery worker processes.

- ``backend`` runs a test on SQLite (a file with WAL) and on PostgreSQL (a throwaway database
  created for the test session on 127.0.0.1:5432 and dropped after).
- Each test session uses its own Celery queue names (``DEMDOE_QUEUE_PREFIX``) on the shared
  Redis, so parallel sessions and other engineers' runs never see each other's messages.
- ``service`` gives a session-wide environment per database: settings, an API client and,
  on first use, a simulation worker and an analysis worker started as real processes.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import psycopg
import pytest
import redis
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from api.app import create_app
from store.db import session_scope
from store.keys import create_key
from store.migrate import upgrade
from store.rundirs import files_dir
from store.settings import Settings
from store.tables import Event, Run
from tests.service.helpers import ROOT, wait_for
from worker.procgroup import RESULT

PG_ADMIN = "postgresql://postgres@127.0.0.1:5432/postgres"
REDIS_URL = os.environ.get("DEMDOE_TEST_REDIS_URL", "redis://127.0.0.1:6379/0")
BACKENDS = ("sqlite", "postgresql")


@pytest.fixture(scope="session")
def session_tag() -> str:
    return uuid.uuid4().hex[:10]


@pytest.fixture(scope="session")
def pg_url(session_tag: str) -> Iterator[str]:
    name = f"demdoe_test_{session_tag}"
    try:
        with psycopg.connect(PG_ADMIN, autocommit=True, connect_timeout=5) as conn:
            conn.execute(f'CREATE DATABASE "{name}"')
    except psycopg.OperationalError as err:
        pytest.fail(f"PostgreSQL at 127.0.0.1:5432 is needed (bash scripts/services.sh): {err}")
    yield f"postgresql+psycopg://postgres@127.0.0.1:5432/{name}"
    from store.db import dispose_all

    dispose_all()
    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


@pytest.fixture(scope="session")
def sqlite_url(tmp_path_factory: pytest.TempPathFactory) -> str:
    return f"sqlite:///{tmp_path_factory.mktemp('db') / 'demdoe.db'}"


@pytest.fixture(scope="session")
def redis_client() -> Iterator[redis.Redis]:
    client = redis.Redis.from_url(REDIS_URL)
    try:
        client.ping()
    except redis.RedisError as err:
        pytest.fail(f"Redis at {REDIS_URL} is needed (bash scripts/services.sh): {err}")
    yield client
    client.close()


def _env(settings: Settings) -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        {
            "DEMDOE_DATABASE_URL": settings.database_url,
            "DEMDOE_REDIS_URL": settings.redis_url,
            "DEMDOE_RUNS_ROOT": str(settings.runs_root),
            "DEMDOE_QUEUE_PREFIX": settings.queue_prefix,
            "DEMDOE_MAX_TIME_LIMIT_S": str(settings.max_time_limit_s),
            "DEMDOE_SOFT_MARGIN_S": str(settings.soft_margin_s),
            "DEMDOE_CANCEL_POLL_S": str(settings.cancel_poll_s),
            "DEMDOE_RETRY_BACKOFF_S": str(settings.retry_backoff_s),
            "DEMDOE_MAX_RETRIES": str(settings.max_retries),
            "DEMDOE_REQUIRE_SOLVER": "0",
            "DEMDOE_LEASE_S": str(settings.lease_s),
            "DEMDOE_SWEEP_GRACE_S": str(settings.sweep_grace_s),
            "DEMDOE_BEAT_INTERVAL_S": str(settings.beat_interval_s),
            "PYTHONPATH": str(ROOT),
        }
    )
    return env


@dataclass
class Service:
    """One database's service environment for the whole test session."""

    name: str
    settings: Settings
    client: TestClient
    keys: dict[str, str]
    log_dir: Path
    workers: list[subprocess.Popen[bytes]] = field(default_factory=list)

    def headers(self, who: str) -> dict[str, str]:
        return {"X-API-Key": self.keys[who]}

    def submit(self, doc: dict[str, Any], who: str = "alice") -> int:
        """``POST /studies`` as ``who``; the new study's id (a 201 is required)."""
        r = self.client.post("/studies", json=doc, headers=self.headers(who))
        assert r.status_code == 201, r.text
        sid: int = r.json()["id"]
        return sid

    def get(self, path: str, who: str = "alice") -> Any:
        """``GET path`` as ``who``; the JSON body (a 200 is required)."""
        r = self.client.get(path, headers=self.headers(who))
        assert r.status_code == 200, r.text
        return r.json()

    def completed_counts(self, sid: int) -> dict[int, int]:
        """How many times each run of the study was completed, from the event log (a run
        completed twice would show 2: the claim token must make that impossible)."""
        with session_scope(self.settings.database_url, readonly=True) as s:
            rows = s.execute(
                select(Event.run_no, func.count())
                .where(Event.study_id == sid, Event.kind == "run", Event.state == "completed")
                .group_by(Event.run_no)
            ).all()
        return {int(no or 0): int(n) for no, n in rows}

    def assert_files_hold_the_results(self, sid: int) -> None:
        """One attempt directory won: each completed run's files are those of its latest
        attempt (``attempt-<tries>``), whose result file holds the result stored."""
        with session_scope(self.settings.database_url, readonly=True) as s:
            runs = [(r.run_no, r.tries, r.result) for r in s.scalars(
                select(Run).where(Run.study_id == sid, Run.state == "completed"))]
        for run_no, tries, result in runs:
            where = files_dir(self.settings.runs_root, sid, run_no)
            assert where is not None and where.name == f"attempt-{tries}", (run_no, where)
            kept = json.loads((where / RESULT).read_text())["responses"]
            assert kept == result, run_no

    @property
    def env(self) -> dict[str, str]:
        return _env(self.settings)

    def start_worker(self, queues: str, concurrency: int, name: str) -> subprocess.Popen[bytes]:
        log = (self.log_dir / f"{name}.log").open("ab")
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "worker.cli",
                "worker",
                "--queues",
                queues,
                "--concurrency",
                str(concurrency),
                "--name",
                f"{name}@{self.name}",
                "--loglevel",
                "INFO",
            ],
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
            cwd=ROOT,
            start_new_session=True,
        )
        self.workers.append(proc)
        logfile = self.log_dir / f"{name}.log"
        wait_for(
            lambda: "ready." in logfile.read_text(errors="replace") or proc.poll() is not None,
            60,
            f"worker {name} to start",
        )
        assert proc.poll() is None, logfile.read_text(errors="replace")[-3000:]
        return proc

    def ensure_workers(self) -> None:
        """Start the workers on first use, after dropping the messages of the studies that
        API-only tests created (they would queue ahead of the worker tests' runs)."""
        if not self.workers:
            r = redis.Redis.from_url(self.settings.redis_url)
            r.delete(self.settings.simulation_queue, self.settings.analysis_queue)
            r.close()
            self.start_worker("simulation", 2, "sim")
            self.start_worker("analysis", 1, "ana")

    def close(self) -> None:
        """Stop the workers started here and the API client."""
        self.stop_workers()
        self.client.close()

    def stop_workers(self) -> None:
        for p in self.workers:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in self.workers:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        self.workers.clear()


def make_settings(url: str, runs_root: Path, prefix: str, **extra: Any) -> Settings:
    values: dict[str, Any] = {
        "database_url": url,
        "redis_url": REDIS_URL,
        "runs_root": runs_root,
        "queue_prefix": prefix,
        "max_time_limit_s": 120.0,
        "soft_margin_s": 5.0,
        "cancel_poll_s": 0.1,
        "retry_backoff_s": 0.2,
        "max_retries": 1,
        "require_solver": False,
        # the session's tests leave many studies of one owner running (no workers)
        "max_running_studies": 100_000,
        "max_queued_runs": 10_000_000,
        **extra,
    }
    return Settings(**values)


def sqlite_service(base: Path, name: str, session_tag: str, **extra: Any) -> Service:
    """A service of a test module's own: a fresh SQLite store in ``base``, its own queue
    names (``demdoe-test-<tag>-<name>``), one user key (``alice``), no workers yet.
    ``extra`` are settings (``make_settings``). Close it with :meth:`Service.close`."""
    url = f"sqlite:///{base / f'{name}.db'}"
    settings = make_settings(url, base / "runs", f"demdoe-test-{session_tag}-{name}", **extra)
    upgrade(url)
    with session_scope(url) as s:
        keys = {"alice": create_key(s, f"alice-{name}-{session_tag}", "user")}
    return Service(name, settings, TestClient(create_app(settings, migrate=False)), keys, base)


@pytest.fixture(scope="session")
def services(
    request: pytest.FixtureRequest,
    tmp_path_factory: pytest.TempPathFactory,
    session_tag: str,
    redis_client: redis.Redis,
) -> Iterator[Callable[[str], Service]]:
    made: dict[str, Service] = {}

    def get(name: str) -> Service:
        if name not in made:
            url = request.getfixturevalue("sqlite_url" if name == "sqlite" else "pg_url")
            base = tmp_path_factory.mktemp(f"svc-{name}")
            settings = make_settings(url, base / "runs", f"demdoe-test-{session_tag}-{name}")
            upgrade(url)
            keys: dict[str, str] = {}
            with session_scope(url) as s:
                for who, role in (("alice", "user"), ("bob", "user"), ("root", "admin")):
                    keys[who] = create_key(s, f"{who}-{session_tag}", role)
            client = TestClient(create_app(settings, migrate=False))
            made[name] = Service(name, settings, client, keys, base)
        return made[name]

    yield get
    for svc in made.values():
        svc.stop_workers()
        svc.client.close()
        for q in (svc.settings.simulation_queue, svc.settings.analysis_queue):
            redis_client.delete(q)


@pytest.fixture(params=BACKENDS)
def empty_database(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """A database of the test's own with no schema yet, once on SQLite and once on
    PostgreSQL (dropped after): for a test that looks at every row in it or migrates it."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'demdoe.db'}"
        return
    name = f"demdoe_test_own_{uuid.uuid4().hex[:10]}"
    with psycopg.connect(PG_ADMIN, autocommit=True, connect_timeout=5) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    yield f"postgresql+psycopg://postgres@127.0.0.1:5432/{name}"
    from store.db import dispose_all

    dispose_all()
    with psycopg.connect(PG_ADMIN, autocommit=True) as conn:
        conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


@pytest.fixture(params=BACKENDS)
def svc(request: pytest.FixtureRequest, services: Callable[[str], Service]) -> Service:
    """The service environment, once on SQLite and once on PostgreSQL."""
    return services(request.param)


@pytest.fixture
def idle(svc: Service, redis_client: redis.Redis) -> Iterator[Callable[..., Service]]:
    """``svc``'s database with queues of its own that no worker reads (the session's workers,
    started by an earlier module, would otherwise take what a test wants to see queued), and
    owners of its own (``owners``, each a fresh key; quotas count an owner's runs), with
    ``max_queued_runs`` = ``quota`` when given."""
    made: list[Service] = []

    def make(quota: int | None = None, owners: tuple[str, ...] = ("carol",)) -> Service:
        tag = uuid.uuid4().hex[:8]
        settings = svc.settings.model_copy(update={
            "queue_prefix": f"{svc.settings.queue_prefix}-idle-{tag}",
            "max_queued_runs": quota or svc.settings.max_queued_runs})
        with session_scope(settings.database_url) as s:
            keys = {who: create_key(s, f"{who}-{tag}") for who in owners}
        made.append(Service(svc.name, settings, TestClient(create_app(settings, migrate=False)),
                            keys, svc.log_dir))
        return made[-1]

    yield make
    for one in made:
        one.client.close()
        redis_client.delete(one.settings.simulation_queue, one.settings.analysis_queue)


@pytest.fixture(params=BACKENDS)
def live(request: pytest.FixtureRequest, services: Callable[[str], Service]) -> Service:
    """The service environment with its worker processes running."""
    s = services(request.param)
    s.ensure_workers()
    return s


def start_api(svc: Service, timeout: float = 30) -> tuple[str, subprocess.Popen[bytes]]:
    """``demdoe serve`` as a real process on a free port, on the service's database and
    Redis (log: ``api.log``); its URL and process, once ``/health`` answers."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    log = (svc.log_dir / "api.log").open("ab")
    proc = subprocess.Popen(
        [sys.executable, "-m", "api.cli", "serve", "--port", str(port), "--log-level", "warning"],
        env=svc.env,
        stdout=log,
        stderr=subprocess.STDOUT,
        cwd=ROOT,
        start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"

    def up() -> bool:
        try:
            return httpx.get(f"{url}/health", timeout=1).status_code == 200
        except httpx.HTTPError:
            return proc.poll() is not None

    wait_for(up, timeout, "the API server")
    assert proc.poll() is None, (svc.log_dir / "api.log").read_text()[-2000:]
    return url, proc


@pytest.fixture
def uvicorn_url(live: Service) -> Iterator[str]:
    """``demdoe serve`` as a real process on a free port, on the same database."""
    url, proc = start_api(live)
    yield url
    os.killpg(proc.pid, signal.SIGTERM)
    proc.wait(timeout=20)
