"""Run and study states, and which transitions are allowed.

A run is ``queued -> running -> completed | failed | abandoned | cancelled``. ``failed`` is a
retryable failure (the run may be claimed again); ``abandoned`` is final and never re-run.
A study is ``running`` while any run can still change, then ``analysing`` (the analysis task
is queued), then ``done``; ``stopped`` when the failure-rate limit gave up on it;
``cancelled`` on request.
"""

from __future__ import annotations

from enum import StrEnum


class RunState(StrEnum):
    queued = "queued"
    running = "running"
    completed = "completed"
    failed = "failed"
    abandoned = "abandoned"
    cancelled = "cancelled"


class StudyState(StrEnum):
    running = "running"
    analysing = "analysing"
    done = "done"
    stopped = "stopped"
    cancelled = "cancelled"


# States from which a delivery of the run's task may claim it. ``running`` only once the
# holder's lease ran out (``store.runs.claim``): a delivery of a run whose holder still
# renews its lease is a duplicate, and the holder finishes the run.
CLAIMABLE = (RunState.queued, RunState.running, RunState.failed)
# States that no longer change by themselves; a study is finished when all runs are here.
# ``failed`` is not among them while retries remain; the worker turns it into ``abandoned``.
TERMINAL = (RunState.completed, RunState.abandoned, RunState.cancelled)
FINAL_STUDY = (StudyState.done, StudyState.stopped, StudyState.cancelled)

# States of a cluster scheduler's job (Slurm's names) in which a claimed run waits for the
# scheduler, not for our worker: the job is queued in the cluster, nothing computes yet.
SCHEDULER_WAITING = frozenset({"PENDING", "CONFIGURING", "REQUEUED", "RESIZING", "SUSPENDED"})


def shown_state(state: str, scheduler_state: str | None) -> str:
    """The run's state as users see it: a claimed run whose job still waits in the cluster's
    queue is ``queued``, not ``running``.

    Why not store it so: ``running`` in the table means "claimed, lease held" and the
    claim, lease and sweeper rules rest on it; the worker that submitted the job holds the
    claim (and renews its lease) while Slurm keeps the job pending, so the stored state
    stays and only what is shown (API, progress counts, dashboard) says where the run is.
    """
    if state == RunState.running.value and scheduler_state in SCHEDULER_WAITING:
        return RunState.queued.value
    return state

class DiscrepancyState(StrEnum):
    """An investigation is ``queued`` for its task, ``running`` while the task replays the
    workflow, ``waiting`` while the runs the replay asked for are simulated (their last one
    to settle queues it again), and ``done`` or ``failed``."""

    queued = "queued"
    running = "running"
    waiting = "waiting"
    done = "done"
    failed = "failed"


# An investigation in one of these states wants its runs simulated.
LIVE_DISCREPANCY = (DiscrepancyState.queued, DiscrepancyState.running, DiscrepancyState.waiting)
