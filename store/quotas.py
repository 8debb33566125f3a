"""The count behind an owner's queue quota (``DEMDOE_MAX_QUEUED_RUNS``): runs queued in
all of the owner's studies, an investigation's runs included (they are runs of the study).

One definition for the two places that check it: the API, before it stores a study or
an investigation (api/quotas.py), and an investigation's task, before it queues its next
batch (store/discrepancies.py).
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from store.states import RunState
from store.tables import Run, Study


def queued_runs_query(owner: Any) -> Any:
    """SELECT count of the owner's queued runs (a statement, to combine with others);
    ``owner`` is a name or a ``bindparam`` (a statement built once)."""
    return select(func.count()).select_from(Run).join(Study, Study.id == Run.study_id).where(
        Study.owner == owner, Run.state == RunState.queued.value)


def queued_runs(session: Session, owner: str) -> int:
    return int(session.scalar(queued_runs_query(owner)) or 0)
