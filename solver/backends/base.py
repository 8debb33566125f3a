"""What a simulation backend is: something that turns one design point into responses.

The worker only knows this protocol, so the simulator behind it (LIGGGHTS, a fitted
surrogate used for planning) can change without touching the service. A backend is pure
core: it reads numbers and writes files in the run directory it is given, nothing else.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Protocol, runtime_checkable


@runtime_checkable
class SimulationBackend(Protocol):
    @property
    def time_limit_s(self) -> float:
        """Wall time after which a run is stopped as hung (from the fidelity or the cost)."""
        ...

    def run(
        self, point: dict[str, float], run_dir: Path, cancel: threading.Event | None = None
    ) -> dict[str, float]:
        """Simulate ``point`` (factor name -> actual value) in ``run_dir``.

        Returns each response by name. Raises :class:`solver.errors.SimulationError` with the
        log tail and ``retryable`` when the run cannot finish. The run directory's name
        identifies the run (see :func:`run_identity`): replicates of the same point get
        independent noise from it.
        """
        ...


ATTEMPT_PREFIX = "attempt-"


def run_name(run_no: int) -> str:
    """A study's run ``run_no`` by name, ``run-0003``: its directory's name in the service
    (``store.rundirs``) and what seeds its noise (:func:`run_identity`), so the CLI and the
    service give a run the same seed."""
    return f"run-{int(run_no):04d}"


def run_identity(run_dir: Path) -> tuple[str, int | None]:
    """(the run's name, the attempt number or ``None``) of a run directory.

    The service gives each attempt of a run a directory of its own inside the run's,
    ``run-0003/attempt-2``; the CLI and the tests give a run one directory, ``run-0003``.
    Noise seeded by the run's name, not the attempt's, keeps a retried run's result what
    its first attempt would have reported, and the same in both layouts.
    """
    tail = run_dir.name.removeprefix(ATTEMPT_PREFIX)
    if tail != run_dir.name and tail.isdigit():
        return run_dir.parent.name, int(tail)
    return run_dir.name, None
