"""The sweeper re-sends a discrepancy investigation that lost its message: one the API
committed and never sent, and one a killed worker left ``running``. Real Redis, real worker
processes, SQLite and PostgreSQL, a database of its own (a sweep looks at every row).

A crash is reproduced as in test_recovery.py: the store functions the crashed process used,
up to the crash, and no message after it.
"""

from __future__ import annotations

from datetime import timedelta
from typing import Any

import pytest
import redis

from solver.backends.synthetic import SyntheticBackend
from solver.discrepancy import Options, investigate, measured_from_text
from solver.study import study_from_mapping
from store import discrepancies
from store.db import session_scope
from store.dispatch import client
from store.tables import Discrepancy, utcnow
from tests.service.conftest import Service
from tests.service.helpers import wait_for
from tests.service.test_discrepancy_api import _create, _document, _measured
from tests.service.test_recovery import own  # noqa: F401  (the fixture: a database of its own)
from worker.sweeper import live_task_ids, sweep

pytestmark = pytest.mark.timeout(420)
OPTIONS = {"seeds": 2, "holdout": 4, "effects": ["straw_ground", "air_drag"]}


def _stranded(svc: Service, text: str, *, running: bool) -> int:
    """What a crash leaves: the API died after its commit (queued, no message), or the
    worker holding the investigation was killed (running, its redelivery skipped)."""
    sid = _create(svc, _document())
    with session_scope(svc.settings.database_url) as s:
        did = discrepancies.create(s, sid, {"measured": text, **OPTIONS}).id
    if running:
        with session_scope(svc.settings.database_url) as s:
            assert discrepancies.claim(s, did) is not None
    return did


def _finished(svc: Service, did: int) -> Any:
    def check() -> Any:
        with session_scope(svc.settings.database_url) as s:
            row = s.get(Discrepancy, did)
            assert row is not None
            return row if row.state in ("done", "failed") else None
    # its simulations are runs on the workers (~200 here), behind the studies' own
    return wait_for(check, 300, f"investigation {did}", step=0.2)


def test_sweeper_resends_a_lost_investigation_once_and_it_finishes(own: Service) -> None:  # noqa: F811
    doc = _document()
    text = _measured(doc)
    queued = _stranded(own, text, running=False)
    running = _stranded(own, text, running=True)
    app = client(own.settings)
    grace, lease = own.settings.sweep_grace_s, own.settings.lease_s
    assert sweep(app, own.settings).discrepancies == []  # its message may be on its way
    # past the grace, the queued one is sent; the running one waits out its lease
    swept = sweep(app, own.settings, now=utcnow() + timedelta(seconds=grace + 1))
    assert swept.discrepancies == [queued]
    swept = sweep(app, own.settings, now=utcnow() + timedelta(seconds=max(grace, lease) + 1))
    assert running in swept.discrepancies
    study = study_from_mapping(doc)
    local = investigate(study, measured_from_text(text, study),
                        SyntheticBackend.from_study(study),
                        Options(effects=list(OPTIONS["effects"]), seeds=2, holdout=4))
    for did in (queued, running):
        row = _finished(own, did)
        assert row.state == "done", row.error
        assert (row.result["verdict"], row.result["effect"]) == (local["verdict"],
                                                                 local["effect"])
        assert row.result["calibrated"] == pytest.approx(local["calibrated"])
    # finished: nothing left to send
    later = utcnow() + timedelta(seconds=max(grace, lease) + 1)
    assert sweep(app, own.settings, now=later).discrepancies == []


def test_sweeper_leaves_an_investigation_with_a_live_message(
    own: Service, redis_client: redis.Redis  # noqa: F811
) -> None:
    # sent to a queue no worker reads, so the message stays where the sweeper looks
    idle = own.settings.model_copy(update={"queue_prefix": f"{own.settings.queue_prefix}-idle"})
    did = _stranded(own, _measured(_document()), running=False)
    app = client(idle)
    later = utcnow() + timedelta(seconds=idle.sweep_grace_s + 1)
    try:
        assert sweep(app, idle, now=later).discrepancies == [did]
        live = live_task_ids(redis_client, [idle.analysis_queue], idle.queue_prefix)
        assert discrepancies.task_id(idle.queue_prefix, did) in live
        assert sweep(app, idle, now=later).discrepancies == []  # its message is alive
        redis_client.delete(idle.analysis_queue)  # the broker lost it
        assert sweep(app, idle, now=later).discrepancies == [did]
    finally:
        redis_client.delete(idle.simulation_queue, idle.analysis_queue)
        with session_scope(own.settings.database_url) as s:  # not for the other tests
            discrepancies.claim(s, did)
            discrepancies.finish(s, did, result=None, error={"message": "test over"})
