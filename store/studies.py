"""Creating a study with its runs, and reading its progress.

The design is built once, at creation, and each design point becomes a run row: the rows
are the single source of truth for what will be simulated, so a later change of the design
code cannot change a study that is already running.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import Connection, Row, Select, bindparam, case, func, insert, null, select
from sqlalchemy.orm import Session

from solver.design import DesignMatrix, build_design
from solver.errors import InputError
from solver.study import Study
from store import events
from store.states import RunState, StudyState, shown_state
from store.tables import Run, utcnow
from store.tables import Study as StudyRow


def create_study(
    session: Session,
    owner: str,
    study: Study,
    *,
    max_runs: int,
    schedule_id: int | None = None,
    name: str | None = None,
    design: DesignMatrix | None = None,
    task_nonce: str | None = None,
) -> StudyRow:
    """Store ``study`` and one queued run per design point (not yet enqueued); ``design``
    is the study's own (:func:`build_design`), when the caller built it already."""
    return store_study(session, owner, study, max_runs=max_runs, schedule_id=schedule_id,
                       name=name, design=design, task_nonce=task_nonce).row


@dataclass(frozen=True)
class NewStudy:
    row: StudyRow
    runs: list[tuple[int, int]]
    """(run id, run no) of each run stored, in run order: what its messages carry."""


def store_study(
    session: Session,
    owner: str,
    study: Study,
    *,
    max_runs: int,
    schedule_id: int | None = None,
    name: str | None = None,
    design: DesignMatrix | None = None,
    task_nonce: str | None = None,
    document: dict[str, Any] | None = None,
) -> NewStudy:
    """:func:`create_study`, with the new runs' ids. ``task_nonce`` goes into the study's
    INSERT (set after it, it cost an UPDATE per creation). ``document`` is the study's
    stored form (``study.model_dump(mode="json", exclude_defaults=False)``), when the
    caller made it already."""
    design = design if design is not None else build_design(study)
    n = len(design.run_order)
    if n > max_runs:
        raise InputError(
            f"the design has {n} runs, more than this service accepts ({max_runs})",
            field="design",
            hint="fewer replicates or centre points, or ask the operator to raise the limit",
        )
    row = StudyRow(
        owner=owner,
        name=name or study.name,
        document=(document if document is not None
                  else study.model_dump(mode="json", exclude_defaults=False)),
        state=StudyState.running.value,
        n_runs=n,
        schedule_id=schedule_id,
        task_nonce=task_nonce,
    )
    session.add(row)
    session.flush()
    names = [f.name for f in study.factors]
    now = utcnow()
    # One executemany of plain rows: ORM objects made the flush build one INSERT with a
    # VALUES group per run, which psycopg parsed anew on every study (too long to cache).
    run_rows = [
        {
            "study_id": row.id,
            "run_no": int(design.run_order[i]),
            "std_order": int(design.std_order[i]),
            "block": int(design.block[i]),
            "point_type": str(design.point_type[i]),
            "factors": {nm: float(design.actual[i, j]) for j, nm in enumerate(names)},
            "coded": {nm: float(design.coded[i, j]) for j, nm in enumerate(names)},
            "state": RunState.queued.value,
            "queued_at": now,
        }
        for i in sorted(range(n), key=lambda i: int(design.run_order[i]))
    ]
    if run_rows:
        session.execute(insert(Run), run_rows)
    events.record(session, row.id, "study", StudyState.running.value)
    session.flush()
    runs = [(int(i), int(no)) for i, no in session.execute(_NEW_RUNS, {"study_id": row.id})]
    return NewStudy(row, runs)


_NEW_RUNS = (select(Run.id, Run.run_no).where(Run.study_id == bindparam("study_id"))
             .order_by(Run.run_no))
"""Built once (see :data:`_PROGRESS`)."""


@dataclass(frozen=True)
class Progress:
    counts: dict[str, int]
    total: int
    percent_done: float
    elapsed_s: float
    remaining_s: float | None  # None until one run has finished

    def as_dict(self) -> dict[str, Any]:
        return {
            "counts": self.counts,
            "total": self.total,
            "percent_done": self.percent_done,
            "elapsed_s": self.elapsed_s,
            "estimated_remaining_s": self.remaining_s,
        }


_PROGRESS = (
    select(Run.study_id, Run.state, Run.scheduler_state, func.count(), func.avg(Run.duration_s))
    .where(Run.study_id.in_(bindparam("ids", expanding=True)), Run.discrepancy_id.is_(None))
    .group_by(Run.study_id, Run.state, Run.scheduler_state)
)
"""Built once: constructing a select again per request cost more CPU than running it."""


def progress(session: Session | Connection, study: StudyRow | Row[*tuple[Any, ...]],
             now: datetime | None = None) -> Progress:
    """Counts per run state, share finished, elapsed and an estimate of the time left.

    Only the design's runs count (a discrepancy investigation's runs are its own work).
    The estimate divides the work left (runs not finished x mean duration of completed
    runs) by how many run at once now, which is what the workers are doing at the moment.
    """
    return progress_many(session, [study], now)[study.id]


def progress_many(
    session: Session | Connection, studies: Sequence[StudyRow | Row[*tuple[Any, ...]]],
    now: datetime | None = None,
) -> dict[int, Progress]:
    """:func:`progress` of several studies from one grouped query (a listing's page).

    ``studies`` are ORM rows or Core rows of :data:`SHOWN` (the API's hot reads)."""
    now = now or utcnow()
    if not studies:
        return {}
    rows = session.execute(_PROGRESS, {"ids": [s.id for s in studies]}).all()
    per_study: dict[int, list[tuple[str, int, float | None]]] = {s.id: [] for s in studies}
    for study_id, state, scheduler_state, count, mean in rows:
        # a run whose job waits in the cluster's queue counts as queued (shown_state)
        per_study[study_id].append((shown_state(state, scheduler_state), int(count), mean))
    return {s.id: _progress(s, per_study[s.id], now) for s in studies}


def _progress(
    study: StudyRow | Row[*tuple[Any, ...]], rows: Sequence[tuple[str, int, float | None]],
    now: datetime,
) -> Progress:
    counts = {s.value: 0 for s in RunState}
    mean_completed: float | None = None
    done_s, done_n = 0.0, 0  # completed runs may come in several rows (scheduler states)
    for state, count, mean in rows:
        counts[state] += int(count)
        if state == RunState.completed.value and mean is not None:
            done_s += float(mean) * int(count)
            done_n += int(count)
    if done_n:
        mean_completed = done_s / done_n
    finished = counts["completed"] + counts["abandoned"] + counts["cancelled"]
    total = study.n_runs
    end = study.finished_at or now
    elapsed = max(0.0, (end - study.created_at).total_seconds())
    remaining: float | None = None
    if study.finished_at is not None or finished == total:
        remaining = 0.0
    elif mean_completed is not None:
        left = total - finished
        remaining = left * mean_completed / max(1, counts["running"])
    pct = 100.0 * finished / total if total else 100.0
    return Progress(counts, total, round(pct, 2), elapsed, remaining)


_STUDIES = StudyRow.__table__.c
SHOWN = (_STUDIES.id, _STUDIES.name, _STUDIES.owner, _STUDIES.state, _STUDIES.n_runs,
         _STUDIES.stop_reason, _STUDIES.schedule_id, _STUDIES.created_at, _STUDIES.finished_at,
         _STUDIES.document_json)
"""The columns a study's read model shows, read by Core selects on the API's hot GETs
(api/reads.py): no ORM instance per row. With them comes ``document``: decoded only for a
row without its ``document_json`` (:func:`shown_study`)."""

_DOCUMENT_IF_NEEDED = case(
    (_STUDIES.document_json.is_(None), _STUDIES.document), else_=null()
).label("document")
"""The stored document where the row has no answer's JSON of it (store/answers.py), else
NULL: decoding it is the cost the JSON spares, and the row is read in one query either way."""


@functools.cache
def _shown(by_owner: bool, by_state: bool, page: bool, whole: bool) -> Select[Any]:
    """The hot reads' statements, built once each (see :data:`_PROGRESS`)."""
    columns = (*SHOWN, _STUDIES.document if whole else _DOCUMENT_IF_NEEDED)
    stmt = select(*columns, func.count().over().label("matching")) if page else select(*columns)
    if not page:
        stmt = stmt.where(_STUDIES.id == bindparam("study_id"))
    if by_owner:
        stmt = stmt.where(_STUDIES.owner == bindparam("owner"))
    if by_state:
        stmt = stmt.where(_STUDIES.state == bindparam("state"))
    if page:
        stmt = stmt.order_by(_STUDIES.id.desc()).limit(bindparam("limit")).offset(
            bindparam("offset"))
    return stmt


def _params(**values: Any) -> dict[str, Any]:
    return {k: v for k, v in values.items() if v is not None}


def shown_study(
    conn: Connection, study_id: int, owner: str | None, *, whole: bool = False
) -> tuple[Row[*tuple[Any, ...]], Progress] | None:
    """The study's :data:`SHOWN` columns and its :func:`progress`, or None when it is
    missing or (``owner`` given) another owner's: the caller answers both alike
    (api/access.py).

    One statement (:func:`_shown_progress`): the study's row joined to its runs' grouped
    counts (:data:`_PROGRESS`'s groups), one row per group, so a GET of a study is one
    round trip, not two. Its ``document`` is decoded only where ``document_json`` is NULL,
    unless ``whole`` (an answer built as a model, e.g. a creation's, needs it)."""
    now = utcnow()
    rows = conn.execute(_shown_progress(owner is not None, whole),
                        _params(study_id=study_id, owner=owner)).all()
    if not rows:
        return None
    groups = [(shown_state(r.run_state, r.run_scheduler_state), int(r.run_count), r.run_mean)
              for r in rows if r.run_state is not None]  # NULL: a study without runs
    return rows[0], _progress(rows[0], groups, now)


@functools.cache
def _shown_progress(by_owner: bool, whole: bool) -> Select[Any]:
    """:func:`_shown`'s statement for one study, LEFT JOINed to the groups of
    :data:`_PROGRESS` for it (the same counts and means, computed by the same
    aggregates); built once each."""
    runs = Run.__table__.c
    groups = (
        select(runs.study_id, runs.state, runs.scheduler_state,
               func.count().label("n"), func.avg(runs.duration_s).label("mean"))
        .where(runs.study_id == bindparam("study_id"), runs.discrepancy_id.is_(None))
        .group_by(runs.study_id, runs.state, runs.scheduler_state)
        .subquery("progress_groups")
    )
    columns = (*SHOWN, _STUDIES.document if whole else _DOCUMENT_IF_NEEDED)
    stmt = (
        select(*columns, groups.c.state.label("run_state"),
               groups.c.scheduler_state.label("run_scheduler_state"),
               groups.c.n.label("run_count"), groups.c.mean.label("run_mean"))
        .select_from(StudyRow.__table__.outerjoin(groups, groups.c.study_id == _STUDIES.id))
        .where(_STUDIES.id == bindparam("study_id"))
    )
    return stmt.where(_STUDIES.owner == bindparam("owner")) if by_owner else stmt


def shown_page(
    conn: Connection, owner: str | None, state: str | None, limit: int, offset: int
) -> tuple[list[Row[*tuple[Any, ...]]], int]:
    """A page of studies (newest first) and how many match, in one query (a window count);
    a page past the end costs a second query for the count. Documents as :func:`shown_study`'s."""
    stmt = _shown(owner is not None, state is not None, True, False)
    params = _params(owner=owner, state=state)
    rows = list(conn.execute(stmt, {**params, "limit": limit, "offset": offset}))
    if rows:
        return rows, int(rows[0].matching)
    if not offset:
        return rows, 0
    count = select(func.count()).select_from(StudyRow.__table__)
    if owner is not None:
        count = count.where(_STUDIES.owner == owner)
    if state is not None:
        count = count.where(_STUDIES.state == state)
    return rows, int(conn.scalar(count) or 0)
