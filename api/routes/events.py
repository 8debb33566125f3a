"""Live progress: server-sent events of a study's state changes, from the event log.

The stream reads the append-only ``events`` table by id, so a client that reconnects with
``Last-Event-ID`` continues exactly where it stopped, and several API processes serve the
same stream without any broker in between. The stream ends after the study's final event.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import APIRouter, Header, Request
from fastapi.responses import StreamingResponse
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from api.access import owned_study
from api.deps import PrincipalDep, SessionDep, SettingsDep
from api.params import MAX_ID, EventId, StudyId
from api.quotas import StreamSlots
from api.routing import AuthFirstRoute
from solver.errors import InputError
from store import events
from store.db import session_scope
from store.keys import Principal
from store.states import FINAL_STUDY
from store.tables import Study as StudyRow

router = APIRouter(prefix="/studies/{study_id}", tags=["events"], route_class=AuthFirstRoute)

POLL_S = 0.25
KEEPALIVE_S = 15.0


def _batch(url: str, study_id: int, after: int) -> tuple[list[str], int, bool]:
    with session_scope(url, readonly=True) as session:
        rows = events.since(session, study_id, after)
        study = session.get(StudyRow, study_id)
        final = study is None or study.state in [s.value for s in FINAL_STUDY]
        out = []
        for e in rows:
            data = {
                "id": e.id,
                "kind": e.kind,
                "state": e.state,
                "run_no": e.run_no,
                "at": e.at.isoformat(),
            }
            out.append(f"id: {e.id}\nevent: {e.kind}\ndata: {json.dumps(data)}\n\n")
            after = e.id
        return out, after, final and len(rows) < 500


def _check_owner(session: Session, who: Principal, study_id: int) -> None:
    try:
        owned_study(session, who, study_id)
    finally:
        session.close()


def _event_id(raw: str) -> int:
    value = int(raw) if raw.strip().isdigit() else -1
    if not 0 <= value <= MAX_ID:
        raise InputError(
            f"not an event id: {raw[:20]!r}",
            field="Last-Event-ID",
            hint=f"a whole number from 0 to {MAX_ID}, as the stream sent it",
        )
    return value


@router.get(
    "/events",
    response_class=StreamingResponse,
    summary="Server-sent events: study, run and analysis state changes",
)
async def stream_events(
    request: Request,
    study_id: StudyId,
    who: PrincipalDep,
    session: SessionDep,
    settings: SettingsDep,
    after: EventId = 0,
    follow: bool = True,
    last_event_id: Annotated[
        str | None,
        Header(max_length=20, description="resume after this event id (as sent by the stream)"),
    ] = None,
) -> StreamingResponse:
    await run_in_threadpool(_check_owner, session, who, study_id)
    start = after if last_event_id is None else _event_id(last_event_id)
    url = settings.database_url

    async def gen() -> AsyncIterator[str]:
        cursor = start
        idle = 0.0
        try:
            while True:
                chunks, cursor, final = await run_in_threadpool(_batch, url, study_id, cursor)
                for c in chunks:
                    yield c
                if final or not follow:
                    return
                if chunks:
                    idle = 0.0
                elif idle >= KEEPALIVE_S:
                    idle = 0.0
                    yield ": keepalive\n\n"
                await asyncio.sleep(POLL_S)
                idle += POLL_S
        finally:
            slots.release(who.owner, stream)

    slots: StreamSlots = request.app.state.streams
    stream = gen()
    slots.take(who.owner, stream)
    return StreamingResponse(
        stream,
        media_type="text/event-stream",
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )
