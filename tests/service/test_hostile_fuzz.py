"""Schemathesis against the app's own OpenAPI document: no 5xx, no answer off the schema.

Every operation is fuzzed with data that fits its schema (positive) and data that does not
(negative), with a valid key and without one, on SQLite and on PostgreSQL. Bounded and
derandomized, so CI runs the same few thousand requests every time (about a minute on two
quiet cores); each answer is checked for a server error, a status code the document does
not list, a content type it does not declare and a body that does not match its schema.
"""

from __future__ import annotations

import collections
import contextlib
from pathlib import Path
from typing import Any

import pytest
import redis
import schemathesis
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis.errors import Unsatisfiable
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from api.app import create_app
from store.db import session_scope
from store.keys import create_key
from tests.service.conftest import Service, make_settings

EXAMPLES = 30
"""Examples per operation, generation mode and key/no key (about 2,600 requests a database)."""
CHECKS = [
    not_a_server_error,
    status_code_conformance,
    content_type_conformance,
    response_schema_conformance,
]
MODES = (schemathesis.GenerationMode.POSITIVE, schemathesis.GenerationMode.NEGATIVE)


def _fuzz(headers: dict[str, str], mode: Any, op: Any,
          statuses: collections.Counter[int], failures: list[str]) -> None:
    @given(case=op.as_strategy(generation_mode=mode))
    @settings(
        max_examples=EXAMPLES,
        deadline=None,
        database=None,
        derandomize=True,
        suppress_health_check=list(HealthCheck),
        phases=[Phase.explicit, Phase.generate],
    )
    def one(case: Any) -> None:
        response = case.call(headers=headers)
        statuses[response.status_code] += 1
        try:
            case.validate_response(response, checks=CHECKS, headers=headers)
        except Exception as err:  # a check failed: collect it, fuzz on
            failures.append(f"{op.label} [{mode.name}, key={bool(headers)}] "
                            f"{response.status_code}: {str(err)[:800]}")

    with contextlib.suppress(Unsatisfiable):  # no negative data for an operation without inputs
        one()


@pytest.mark.slow
def test_fuzzed_requests_never_get_a_5xx_or_an_answer_off_the_schema(
    svc: Service, tmp_path: Path, redis_client: redis.Redis
) -> None:
    with session_scope(svc.settings.database_url) as s:
        key = create_key(s, f"fuzz-{svc.name}", "user")
    # queues of its own: a study the fuzzer manages to create is never run by a worker
    settings = make_settings(
        svc.settings.database_url, tmp_path / "runs", f"{svc.settings.queue_prefix}-fuzz"
    )
    app = create_app(settings, migrate=False)
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    statuses: collections.Counter[int] = collections.Counter()
    failures: list[str] = []
    operations = [result.ok() for result in schema.get_all_operations()]
    assert len(operations) >= 20
    for op in operations:
        for mode in MODES:
            for headers in ({"X-API-Key": key}, {}):
                _fuzz(headers, mode, op, statuses, failures)
    redis_client.delete(settings.simulation_queue, settings.analysis_queue)
    total = sum(statuses.values())
    print(f"{svc.name}: {total} requests, statuses {dict(sorted(statuses.items()))}")
    assert not failures, "\n\n".join(failures[:10])
    assert not [c for c in statuses if c >= 500]
    assert total >= 2500, statuses  # two databases: >= 5,000 in all
    assert statuses[401] >= 1000 and statuses[422] >= 300  # both halves really ran
