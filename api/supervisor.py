"""``demdoe up``'s supervisor: keep every part running, restart one that died.

A part that exits (a worker killed by the OOM killer, a crash) is started again after a
backoff that doubles with each death (``backoff_s`` up to ``max_backoff_s``) and is forgiven
once the part stayed up for ``window_s``; each death and restart is one log line. Only a
part that keeps dying (``max_deaths`` within ``window_s``) stops everything, with exit code
1, since restarting it would only hide a broken configuration; SIGTERM or SIGINT stop all
with exit code 0. Stopping is in reverse start order (beat and workers before the API and
Redis), each part given ``grace_s`` after SIGTERM before SIGKILL.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TextIO


@dataclass
class Part:
    name: str
    command: Sequence[str]
    env: dict[str, str] | None = None
    proc: subprocess.Popen[bytes] | None = None
    started_at: float = 0.0
    restart_at: float | None = None
    deaths: deque[float] = field(default_factory=deque)
    restarts: int = 0


class Supervisor:
    def __init__(
        self,
        parts: Sequence[Part],
        *,
        backoff_s: float = 1.0,
        max_backoff_s: float = 30.0,
        max_deaths: int = 5,
        window_s: float = 60.0,
        grace_s: float = 20.0,
        poll_s: float = 0.5,
        log: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.parts = list(parts)
        self.backoff_s = backoff_s
        self.max_backoff_s = max_backoff_s
        self.max_deaths = max_deaths
        self.window_s = window_s
        self.grace_s = grace_s
        self.poll_s = poll_s
        self.log = log or sys.stderr
        self.clock = clock
        self.stopping = False

    def say(self, line: str) -> None:
        self.log.write(f"demdoe up: {line}\n")
        self.log.flush()

    def start(self, part: Part) -> None:
        part.proc = subprocess.Popen(list(part.command), env=part.env)
        part.started_at = self.clock()
        part.restart_at = None

    def stop(self, *_: object) -> None:
        """Signal handler: stop every part at the next round."""
        self.stopping = True

    def run(self) -> int:
        """Supervise until asked to stop (0) or a part keeps dying (1)."""
        for part in self.parts:
            if part.proc is None:  # a part may have been started ahead (Redis)
                self.start(part)
        code = 0
        while not self.stopping:
            failed = self._round()
            if failed is not None:
                self.say(
                    f"{failed.name} died {len(failed.deaths)} times within "
                    f"{self.window_s:g} s; stopping everything"
                )
                code = 1
                break
            time.sleep(self.poll_s)
        self.shutdown()
        return code

    def _round(self) -> Part | None:
        now = self.clock()
        for part in self.parts:
            if part.proc is None:
                if part.restart_at is not None and now >= part.restart_at:
                    self.start(part)
                    part.restarts += 1
                    self.say(f"{part.name} restarted (pid {part.proc.pid if part.proc else '?'})")
                continue
            status = part.proc.poll()
            if status is None:
                continue
            part.proc = None
            while part.deaths and now - part.deaths[0] > self.window_s:
                part.deaths.popleft()
            part.deaths.append(now)
            if len(part.deaths) >= self.max_deaths:
                return part
            delay = min(self.max_backoff_s, self.backoff_s * 2 ** (len(part.deaths) - 1))
            part.restart_at = now + delay
            self.say(f"{part.name} exited with status {status}; restarting in {delay:g} s")
        return None

    def shutdown(self) -> None:
        live = [p.proc for p in reversed(self.parts) if p.proc is not None]
        for proc in live:
            if proc.poll() is None:
                proc.terminate()
        for proc in live:
            try:
                proc.wait(timeout=self.grace_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
