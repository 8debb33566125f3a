"""Fidelity presets: the same machine and the same straw at three costs.

A preset fixes only what trades accuracy for cost: sphere size (coarse-grained so the
straw's mass, EA, EI, GJ and strengths stay those of the study's straw,
solver/dem/coarse_grain.py), simulated width, simulated time and output resolution. The
time step is not a preset value: it follows from the chain and the fastest blade impact
(solver/dem/timestep.py with its safety factors), except for ``study``, which uses the
study's 2e-6 s after checking it against the critical step.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from solver.errors import InputError


class Fidelity(BaseModel):
    """One preset. The straw count follows from the feed (stems/m^2 x width x speed x time);
    :meth:`straws_at` states it for a forward speed."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    purpose: str
    sphere_radius_mm: float = Field(gt=0.0, description="geometric radius of a straw sphere")
    width_m: float = Field(gt=0.0, description="simulated slice of the rotor")
    simulated_time_s: float = Field(gt=0.0)
    time_step_s: float | None = Field(
        default=None, description="fixed step (checked against the critical one); None = "
        "the recommended step of solver/dem/timestep.py")
    release_interval_s: float = Field(gt=0.0, description="straw is released in batches")
    sample_interval_s: float = Field(gt=0.0, description="torque/energy averaging window")
    dump_interval_s: float = Field(gt=0.0, description="straw positions written this often")
    bond_damping: float = Field(ge=0.0, le=1.0, description="fraction of critical damping")
    neighbor_skin_m: float = Field(
        gt=0.0, description="neighbour skin; the rotor's mesh lists are rebuilt whenever it "
        "turns by half of it, which dominates the cost of sparse coarse runs")
    inlet: dict[str, float] = Field(
        default_factory=dict, description="where straw is released (geometry inlet_start_m, "
        "inlet_length_m); the machine itself is never changed by a preset")

    def straws_at(self, stem_density_per_m2: float, forward_speed_m_s: float) -> float:
        """Expected number of stems fed over the run (steady feed)."""
        return stem_density_per_m2 * self.width_m * forward_speed_m_s * self.simulated_time_s


PRESETS: dict[str, Fidelity] = {
    p.name: p
    for p in (
        Fidelity(
            name="smoke", purpose="tests: a few straws, short time, coarse spheres (seconds)",
            sphere_radius_mm=3.3, width_m=0.1, simulated_time_s=0.45,
            release_interval_s=0.02, sample_interval_s=5e-4, dump_interval_s=2e-3,
            bond_damping=0.1, neighbor_skin_m=0.012,
            # close to the rotor (clear of the housing up to C = 14 cm) so that the first
            # stems meet the blades after ~0.2 s instead of ~0.4 s
            inlet={"inlet_start_m": 0.41, "inlet_length_m": 0.06},
        ),
        Fidelity(
            name="bench", purpose="one design point in a few minutes on one core: enough "
            "straw and time for the responses to react to the factors",
            sphere_radius_mm=3.3, width_m=0.2, simulated_time_s=1.6,
            release_interval_s=0.01, sample_interval_s=5e-4, dump_interval_s=2e-3,
            bond_damping=0.1, neighbor_skin_m=0.012,
            inlet={"inlet_start_m": 0.41, "inlet_length_m": 0.2},
        ),
        Fidelity(
            name="study", purpose="the study's sphere size, time step and 2 s over the full "
            "2.4 m width (a cluster job)",
            sphere_radius_mm=0.55, width_m=2.4, simulated_time_s=2.0, time_step_s=2e-6,
            release_interval_s=0.005, sample_interval_s=2e-4, dump_interval_s=5e-3,
            bond_damping=0.1, neighbor_skin_m=0.0015,
        ),
    )
}


def fidelity(name: str) -> Fidelity:
    """The preset called ``name``; an unknown name is an InputError listing the known ones."""
    try:
        return PRESETS[name]
    except KeyError:
        raise InputError(f"no fidelity preset {name!r}", field="fidelity",
                         hint=f"one of {', '.join(PRESETS)}") from None
