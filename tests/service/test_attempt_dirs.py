"""Each attempt of a run works in a directory of its own: ``run-<no>/attempt-<k>``.

A retried attempt never sees, nor overwrites, the files of an earlier one (killed, or
superseded while still writing); the run's files are its latest attempt's; a run directory
of the old layout (files in ``run-<no>`` itself) is still read; and the surrogate's noise
stays keyed on the run, so a result does not depend on which attempt produced it.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path
from typing import Any

from solver.backends import get_backend
from solver.errors import SimulationError
from solver.study import study_from_mapping
from store.rundirs import attempt_dir, attempt_of, attempts_on_disk, files_dir, run_dir
from tests.service.conftest import Service
from tests.service.helpers import surrogate_document, wait_for
from tests.service.test_worker import _seed_losing_a_few_runs

POINT = {"rotor_speed": 2000.0, "forward_speed": 1.0, "clearance": 10.0}


def test_the_latest_attempt_holds_the_files_and_the_old_layout_is_still_read(
    tmp_path: Path,
) -> None:
    root = tmp_path / "runs"
    assert files_dir(root, 1, 3) is None  # no attempt has started
    old = run_dir(root, 1, 3)
    old.mkdir(parents=True)
    (old / "log.liggghts").write_text("stored before attempt directories\n")
    assert files_dir(root, 1, 3) == old
    for k in (1, 2, 10):
        attempt_dir(root, 1, 3, k).mkdir()
    (old / "attempt-11").write_text("a file, not an attempt\n")
    (old / "attempt-x").mkdir()
    assert [k for k, _ in attempts_on_disk(old)] == [1, 2, 10]  # by number, not by name
    assert files_dir(root, 1, 3) == attempt_dir(root, 1, 3, 10)


def _outcome(backend: Any, directory: Path) -> dict[str, float] | str:
    try:
        result: dict[str, float] = backend.run(POINT, directory)
        return result
    except SimulationError as err:
        return err.one_line()


def test_an_attempt_directory_names_its_study_run_and_attempt(tmp_path: Path) -> None:
    """What the sweeper reads from a Slurm job's work directory (worker/slurm.py)."""
    root = tmp_path / "runs"
    assert attempt_of(root, attempt_dir(root, 12, 345, 7)) == (12, 345, 7)
    assert attempt_of(root, run_dir(root, 12, 345)) is None  # a run, not an attempt
    assert attempt_of(root, run_dir(root, 12, 345) / "attempt-x") is None
    assert attempt_of(root, run_dir(root, 12, 345) / "logs") is None
    assert attempt_of(tmp_path / "other", attempt_dir(root, 12, 345, 7)) is None
    assert attempt_of(root, root / "x-000012" / "run-0345" / "attempt-7") is None


def test_both_layouts_give_a_run_the_same_noise_and_the_same_failures(tmp_path: Path) -> None:
    seen: set[type] = set()
    for seed in range(6):
        doc = surrogate_document(cost_s=0, fail_probability=0.4, seed=seed)
        backend = get_backend(study_from_mapping(doc))
        plain = run_dir(tmp_path / f"plain-{seed}", 5, 3)  # the CLI's: one directory a run
        calls = [_outcome(backend, plain) for _ in range(4)]  # counted in the directory
        numbered = [_outcome(backend, attempt_dir(tmp_path / f"att-{seed}", 5, 3, k))
                    for k in range(1, 5)]
        assert numbered == calls
        ok = [c for c in calls if isinstance(c, dict)]
        assert all(c == ok[0] for c in ok)  # every attempt that passes reports the same
        seen |= {type(c) for c in calls}
    assert seen == {dict, str}  # both failures and results were compared
    backend = get_backend(study_from_mapping(surrogate_document(cost_s=0)))
    assert _outcome(backend, attempt_dir(tmp_path / "x", 5, 3, 1)) != _outcome(
        backend, attempt_dir(tmp_path / "x", 5, 4, 1))  # another run, other noise


def test_a_retried_run_works_in_a_new_directory_and_its_files_are_the_last_attempts(
    live: Service, tmp_path: Path
) -> None:
    seed, lost = _seed_losing_a_few_runs(tmp_path)
    doc = surrogate_document(cost_s=0.02, fail_probability=0.15, seed=seed)
    h = live.headers("alice")
    r = live.client.post("/studies", json=doc, headers=h)
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    root = live.settings.runs_root

    def settled() -> dict[str, Any] | None:
        study = live.client.get(f"/studies/{sid}", headers=h).json()
        run = live.client.get(f"/studies/{sid}/runs/{no}", headers=h).json()
        if study["state"] == "done" and run["state"] in ("completed", "abandoned"):
            return dict(run)
        return None

    no = min(lost)
    # a bound, not a speed check: the session's workers may still be running other modules'
    # studies (90 s ran out once under two pytest processes at load 5-7)
    run = wait_for(settled, 300, "the study to finish")
    assert run["state"] == "abandoned"
    first = attempt_dir(root, sid, no, 1)
    first_log = (first / "surrogate.log").read_text()
    assert "simulated solver failure" in first_log
    for _ in range(10):  # each manual retry draws its failure anew (p = 0.15)
        r = live.client.post(f"/studies/{sid}/runs/{no}/retry", headers=h)
        assert r.status_code == 202, r.text
        run = wait_for(settled, 90, "the retried run to finish")
        if run["state"] == "completed":
            break
    assert run["state"] == "completed", run
    numbers = [k for k, _ in attempts_on_disk(run_dir(root, sid, no))]
    last = numbers[-1]
    # A manual retry resets the run's attempts, never its directories' numbering.
    assert numbers == list(range(1, last + 1)) and last >= 2 and run["attempts"] == 1
    assert (first / "surrogate.log").read_text() == first_log  # untouched by later attempts
    zipped = live.client.get(f"/studies/{sid}/runs/{no}/files.zip", headers=h)
    assert zipped.status_code == 200
    with zipfile.ZipFile(io.BytesIO(zipped.content)) as zf:
        log = zf.read(f"study-{sid}-run-{no}/surrogate.log").decode()
    assert log == (attempt_dir(root, sid, no, last) / "surrogate.log").read_text()
    assert f"attempt {last}:" in log and "responses:" in log
    # The stored result is what the run's noise gives, whichever attempt computed it.
    again = get_backend(study_from_mapping({**doc, "simulation": {**doc["simulation"],
                                                                  "fail_probability": 0}}))
    assert run["result"] == again.run(run["factors"], attempt_dir(tmp_path / "b", sid, no, 1))
