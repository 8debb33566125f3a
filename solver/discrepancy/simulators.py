"""The effect simulator a study's ``simulation`` block asks for."""

from __future__ import annotations

from pathlib import Path

from solver.discrepancy.simulator import EffectSimulator
from solver.errors import InputError
from solver.study.schema import Study


def effect_simulator(study: Study, *, fidelity: str | None = None, jobs: int = 1,
                     work: Path | None = None) -> EffectSimulator:
    """The synthetic model, or the DEM model (runs kept under ``work``)."""
    sim = study.simulation or {}
    backend = sim.get("backend")
    if jobs < 1:
        raise InputError("must be at least 1", field="jobs")
    if backend == "synthetic":
        if fidelity is not None:
            raise InputError("the synthetic backend has no fidelity", field="fidelity")
        from solver.backends.synthetic import SyntheticBackend

        return SyntheticBackend.from_study(study)
    if backend in (None, "liggghts") and sim:
        from solver.discrepancy.dem import DemEffects

        return DemEffects(study, work or Path("discrepancy-runs"), fidelity=fidelity,
                          jobs=jobs)
    raise InputError(
        f"the {backend or 'study'} backend has no effects to switch on for the "
        "discrepancy workflow", field="simulation.backend",
        hint="synthetic, or liggghts (the DEM model)")
