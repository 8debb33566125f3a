"""Adding an adaptive study's next batch of runs, once.

The analysis task of an adaptive study first asks the loop what to do next; when it asks for
more runs, they are added here and the study goes back from ``analysing`` to ``running``, in
one transaction on the locked study row. Only a study still ``analysing`` takes a batch, so a
second delivery of the same analysis message (a re-sent or duplicated one) adds nothing. A
batch's runs carry its number in ``block`` (the initial design is block 1), which is how the
loop, restarted, knows where each batch ended.
"""

from __future__ import annotations

from collections.abc import Sequence

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from store import events
from store.states import RunState, StudyState
from store.tables import Run, Study

ADAPTIVE_POINT = "adaptive"


def add_batch(
    session: Session,
    study_id: int,
    points: Sequence[tuple[dict[str, float], dict[str, float]]],
) -> list[tuple[int, int]] | None:
    """Queue one run per (actual, coded) point as the next block; ``None`` if the study is
    no longer waiting for its next step. Returns the new (run id, run no) pairs."""
    study = session.scalar(
        select(Study).where(Study.id == study_id).with_for_update()
        .execution_options(populate_existing=True)
    )
    if study is None or study.state != StudyState.analysing.value or study.cancel_requested:
        return None
    last_no = session.scalar(select(func.max(Run.run_no)).where(Run.study_id == study_id))
    last_block = session.scalar(  # the design's blocks (an investigation's runs have own)
        select(func.max(Run.block)).where(Run.study_id == study_id,
                                          Run.discrepancy_id.is_(None)))
    first, block = int(last_no or 0) + 1, int(last_block or 0) + 1
    rows = []
    for i, (actual, coded) in enumerate(points):
        run = Run(study_id=study_id, run_no=first + i, std_order=first + i, block=block,
                  point_type=ADAPTIVE_POINT, factors=dict(actual), coded=dict(coded),
                  state=RunState.queued.value)
        session.add(run)
        rows.append(run)
    study.n_runs = int(session.scalar(  # the design's runs (an investigation's are apart)
        select(func.count()).select_from(Run).where(
            Run.study_id == study_id, Run.discrepancy_id.is_(None))) or 0) + len(points)
    study.state = StudyState.running.value
    events.record(session, study_id, "study", StudyState.running.value)
    session.flush()
    for run in rows:
        events.record(session, study_id, "run", RunState.queued.value, run.run_no)
    return [(r.id, r.run_no) for r in rows]
