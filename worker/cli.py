"""``demdoe worker`` and ``demdoe beat``: functions of argv returning an exit code.

Wired into the ``demdoe`` command through the ``demdoe.commands`` entry-point group; also
runnable as ``python -m worker.cli worker|beat ...`` (the tests start workers this way).
"""

from __future__ import annotations

import argparse
import logging
import signal
import socket
import sys
import threading
from collections.abc import Sequence

from pydantic import ValidationError

from store.dispatch import client
from store.migrate import upgrade
from store.settings import Settings

QUEUES = ("simulation", "analysis")


def _settings() -> Settings | None:
    try:
        return Settings()
    except ValidationError as err:
        first = err.errors()[0]
        sys.stderr.write(f"demdoe: configuration error: {first['msg']}\n")
        return None


def worker(argv: list[str]) -> int:
    """Start a Celery worker on the simulation queue, the analysis queue, or both.

    Run simulation and analysis in separate workers in production (the default queue is
    simulation) so a quick analysis never waits behind hours of simulation.
    """
    p = argparse.ArgumentParser(prog="demdoe worker", description=worker.__doc__)
    p.add_argument("--queues", default="simulation", help="comma list of: simulation,analysis")
    p.add_argument("--concurrency", type=int, default=None, help="processes (default: setting)")
    p.add_argument("--name", default=None, help="node name (default: demdoe-<queues>@host)")
    p.add_argument("--loglevel", default="INFO")
    p.add_argument("--one-run", action="store_true",
                   help="take one task, then exit 0 once it is acknowledged (a Kubernetes Job "
                   "per run: deploy/k8s/components/scaledjob)")
    args = p.parse_args(argv)
    settings = _settings()
    if settings is None:
        return 2
    wanted = [q.strip() for q in args.queues.split(",") if q.strip()]
    bad = [q for q in wanted if q not in QUEUES]
    if bad or not wanted:
        sys.stderr.write(f"demdoe worker: error: unknown queue(s) {bad}; use {QUEUES}\n")
        return 2
    upgrade(settings.database_url)
    from worker.app import make_app

    app = make_app(settings)
    queues = [settings.simulation_queue if q == "simulation" else settings.analysis_queue
              for q in wanted]
    name = args.name or f"demdoe-{'-'.join(wanted)}@{socket.gethostname()}"
    pool: list[str] = []
    if args.one_run:
        _exit_after_one_task()
        pool = ["--pool", "solo"]  # the task in this process: its end is seen here
    app.worker_main(
        [
            "worker",
            *pool,
            "--queues", ",".join(queues),
            "--concurrency", str(1 if args.one_run else
                                 args.concurrency or settings.worker_concurrency),
            "--prefetch-multiplier", "1",
            "-O", "fair",
            "--hostname", name,
            "--loglevel", args.loglevel,
            "--without-gossip",
            "--without-mingle",
        ]
    )
    return 0


def _exit_after_one_task() -> None:
    """Make this worker stop (warm shutdown, exit 0) after its first task.

    Why: KEDA's ScaledJob starts one Kubernetes Job per waiting run; the Job's worker takes
    one message, runs it and ends, so a scale-in never stops a running point (a Deployment's
    worker is stopped by scale-in and hands its run back). With the solo pool the task runs
    in the worker's own process, where ``task_postrun`` fires; the stop is taken at the
    consumer loop's next turn, after the message was acknowledged. Time limits are then the
    run's own (the executor's) and the Job's ``activeDeadlineSeconds``: the solo pool has no
    Celery time limits.
    """
    from celery.signals import task_postrun
    from celery.worker import state

    def stop(**_: object) -> None:
        state.should_stop = 0  # EX_OK

    task_postrun.connect(stop, weak=False)


def beat(argv: list[str]) -> int:
    """Dispatch due schedules and re-send work that lost its message, until stopped."""
    p = argparse.ArgumentParser(prog="demdoe beat", description=beat.__doc__)
    p.add_argument("--loglevel", default="INFO")
    p.add_argument("--once", action="store_true", help="one tick and one sweep, then exit")
    args = p.parse_args(argv)
    settings = _settings()
    if settings is None:
        return 2
    logging.basicConfig(level=args.loglevel, format="%(asctime)s %(name)s %(message)s")
    upgrade(settings.database_url)
    from worker.beat import run_forever, tick
    from worker.sweeper import sweep

    app = client(settings)
    if args.once:
        tick(app, settings)
        sweep(app, settings)
        return 0
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    run_forever(app, settings, stop)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    commands = {"worker": worker, "beat": beat}
    if not args or args[0] not in commands:
        sys.stderr.write("usage: python -m worker.cli worker|beat [options]\n")
        return 2
    return commands[args[0]](args[1:])


if __name__ == "__main__":
    raise SystemExit(main())
