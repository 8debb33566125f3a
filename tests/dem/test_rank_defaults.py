"""A run's MPI ranks by default: the fidelity preset's, capped at what the machine gives.

The study preset asks 32 ranks for a cluster job; made on this machine, the same spec must
take the CPUs it has (a study-fidelity deck failed in mpirun asking 32 slots on 2 cores),
while the side that submits a cluster job still asks the preset's count.
"""

from __future__ import annotations

import os

import pytest

from solver.dem.model.fidelity import fidelity
from solver.dem.model.spec import parse_spec
from solver.dem.parallel import local_slots, requested_ranks

BASE = {"rotor_speed_rpm": 2000, "forward_speed_m_s": 1.0, "clearance_cm": 10.0}


def test_a_presets_ranks_are_capped_at_this_machines_cpus(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.delenv("SLURM_NTASKS", raising=False)
    spec = parse_spec({**BASE, "fidelity": "study"})
    cpus = len(os.sched_getaffinity(0))
    assert fidelity("study").cores > cpus  # else the cap is not exercised here
    assert requested_ranks(spec) == cpus
    assert requested_ranks(spec, here=False) == fidelity("study").cores


def test_inside_a_slurm_job_the_allocation_sets_the_cap(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SLURM_NTASKS", "8")
    assert local_slots() == 8
    assert requested_ranks(parse_spec({**BASE, "fidelity": "study"})) == 8


def test_cores_a_spec_names_are_kept_as_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("SLURM_NTASKS", raising=False)
    spec = parse_spec({**BASE, "fidelity": "study", "cores": 16})
    assert requested_ranks(spec) == 16
    assert requested_ranks(spec, here=False) == 16
