"""Choosing the backend a study asks for."""

from __future__ import annotations

from solver.backends.base import SimulationBackend
from solver.backends.surrogate import SurrogateBackend
from solver.errors import InputError
from solver.study.schema import Study

BACKENDS = ("surrogate", "synthetic", "liggghts")


def get_backend(study: Study) -> SimulationBackend:
    """The backend named by ``study.simulation["backend"]`` (LIGGGHTS when the block names
    none), validated against the study."""
    sim = study.simulation
    if not sim:
        raise InputError(
            "the study has no simulation block, so there is nothing to run",
            field="simulation",
            hint="add simulation: {backend: surrogate, ...} or run the design by hand",
        )
    name = sim.get("backend")
    if name == "surrogate":
        return SurrogateBackend.from_study(study)
    if name == "synthetic":
        from solver.backends.synthetic import SyntheticBackend

        return SyntheticBackend.from_study(study)
    if name in (None, "liggghts"):
        from solver.backends.liggghts import LiggghtsBackend  # the DEM model loads on demand

        return LiggghtsBackend.from_study(study)
    raise InputError(
        f"unknown backend {name!r}",
        field="simulation.backend",
        hint=f"one of {', '.join(BACKENDS)}",
    )
