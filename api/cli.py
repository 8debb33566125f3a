"""``demdoe serve``, ``demdoe up`` and ``demdoe apikey``: functions of argv returning an exit code.

``up`` is the single-machine service: a local Redis when none answers at DEMDOE_REDIS_URL,
then the API, a simulation worker, an analysis worker and beat, as child processes under a
supervisor (``api/supervisor.py``) that restarts a part that died and stops all on
request. The worker is started as a process (``python -m worker.cli``), so the API
package still never imports the worker package.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from urllib.parse import urlparse

import redis
from pydantic import ValidationError

from api.supervisor import Part, Supervisor
from store.db import session_scope
from store.keys import ROLES, create_key, revoke_key
from store.migrate import upgrade
from store.settings import Settings


def _settings() -> Settings | None:
    try:
        return Settings()
    except ValidationError as err:
        sys.stderr.write(f"demdoe: configuration error: {err.errors()[0]['msg']}\n")
        return None


def serve(argv: list[str]) -> int:
    """Run the REST API with uvicorn (migrates the database first)."""
    p = argparse.ArgumentParser(prog="demdoe serve", description=serve.__doc__)
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--workers", type=int, default=1,
                   help=f"uvicorn worker processes (this machine has {usable_cores()} usable "
                   "cores; quotas of event streams, write slots and the key cache are per "
                   "process)")
    p.add_argument("--log-level", default="info")
    args = p.parse_args(argv)
    settings = _settings()
    if settings is None:
        return 2
    upgrade(settings.database_url)
    import uvicorn

    uvicorn.run(
        "api.app:create_app",
        factory=True,
        host=args.host,
        port=args.port,
        workers=args.workers,
        log_level=args.log_level,
    )
    return 0


def usable_cores() -> int:
    """Cores this process may use: its CPU affinity, capped by a cgroup v2 CPU quota (what a
    container's CPU limit sets). Shown in ``serve --help`` as a guide for ``--workers``: one
    process is the default because a second one measured no gain on the shared 2-core
    build machine (docs/service.md, Load), where its start-up alone took seconds of CPU."""
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    n = n or 1
    try:
        quota, period = Path("/sys/fs/cgroup/cpu.max").read_text().split()[:2]
        if quota != "max":
            n = min(n, max(1, math.ceil(int(quota) / int(period))))
    except (OSError, ValueError):
        pass
    return max(1, n)


def apikey(argv: list[str]) -> int:
    """Create or revoke API keys (the full key is printed once, at creation)."""
    p = argparse.ArgumentParser(prog="demdoe apikey", description=apikey.__doc__)
    sub = p.add_subparsers(dest="action", required=True)
    c = sub.add_parser("create", help="a new key for an owner")
    c.add_argument("--owner", required=True)
    c.add_argument("--role", choices=ROLES, default="user")
    c.add_argument("--label", default=None, help="what the key is for (shown in the dashboard)")
    r = sub.add_parser("revoke", help="revoke a key by its prefix (the part after 'ddk_')")
    r.add_argument("prefix")
    args = p.parse_args(argv)
    settings = _settings()
    if settings is None:
        return 2
    upgrade(settings.database_url)
    with session_scope(settings.database_url) as session:
        if args.action == "create":
            try:
                key = create_key(session, args.owner, args.role, args.label)
            except ValueError as err:
                sys.stderr.write(f"demdoe apikey: error: {err}\n")
                return 2
            print(key)
            return 0
        if not revoke_key(session, args.prefix):
            sys.stderr.write(f"demdoe apikey: error: no active key with prefix {args.prefix}\n")
            return 1
    return 0


def _redis_answers(url: str) -> bool:
    try:
        client = redis.Redis.from_url(url, socket_connect_timeout=1, socket_timeout=1)
        try:
            return bool(client.ping())
        finally:
            client.close()
    except redis.RedisError:
        return False


def up(argv: list[str]) -> int:
    """API, workers and beat on this machine; a local Redis if none answers."""
    p = argparse.ArgumentParser(prog="demdoe up", description=up.__doc__)
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--concurrency", type=int, default=None, help="simulation processes")
    args = p.parse_args(argv)
    settings = _settings()
    if settings is None:
        return 2
    parts: list[Part] = []
    if not _redis_answers(settings.redis_url):
        binary = shutil.which("redis-server")
        u = urlparse(settings.redis_url)
        if binary is None or u.hostname not in ("127.0.0.1", "localhost"):
            sys.stderr.write(f"demdoe up: error: no Redis at {settings.redis_url}\n")
            return 1
        parts.append(Part("redis", [binary, "--bind", "127.0.0.1", "--port",
                                    str(u.port or 6379), "--save", "", "--appendonly", "no"]))
    upgrade(settings.database_url)
    py = sys.executable
    conc = [] if args.concurrency is None else ["--concurrency", str(args.concurrency)]
    env = os.environ.copy()
    parts += [
        Part("api", [py, "-m", "api.cli", "serve", "--host", args.host, "--port",
                     str(args.port)], env),
        Part("simulation worker", [py, "-m", "worker.cli", "worker", "--queues", "simulation",
                                   *conc], env),
        Part("analysis worker", [py, "-m", "worker.cli", "worker", "--queues", "analysis",
                                 "--concurrency", "1"], env),
        Part("beat", [py, "-m", "worker.cli", "beat"], env),
    ]
    supervisor = Supervisor(parts)
    signal.signal(signal.SIGTERM, supervisor.stop)
    signal.signal(signal.SIGINT, supervisor.stop)
    if parts[0].name == "redis":  # the others start against a Redis that answers
        supervisor.start(parts[0])
        for _ in range(50):
            if _redis_answers(settings.redis_url):
                break
            time.sleep(0.1)
    return supervisor.run()


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    commands = {"serve": serve, "up": up, "apikey": apikey}
    if not args or args[0] not in commands:
        sys.stderr.write("usage: python -m api.cli serve|up|apikey [options]\n")
        return 2
    return commands[args[0]](args[1:])


if __name__ == "__main__":
    raise SystemExit(main())
