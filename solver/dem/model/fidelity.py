"""Fidelity presets: the same machine and the same straw at three costs.

A preset fixes only what trades accuracy for cost: sphere size (coarse-grained so the
straw's mass, EA, EI, GJ and strengths stay those of the study's straw,
solver/dem/coarse_grain.py), simulated width, simulated time and output resolution. The
time step is not a preset value: it follows from the chain and the fastest blade impact
(solver/dem/timestep.py with its safety factors). ``study`` does not use the study's 2e-6 s:
our tube-matched chain at the study's sphere size is stiff in rotation (critical step
2.27 us, recommended 0.45 us), and once its contact is stiffened so that a blade strike does
not press a sphere through the blade, 2e-6 s leaves fewer than 10 steps per strike.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from solver.errors import InputError

IMPACT_OVERLAP_LIMIT = 0.65
"""Why 0.65: the coarse spheres of smoke and bench, with the study's modulus, are pressed in
0.63 of their radius by a strike at the reference 62.8 m/s, and stop in front of the blade.
Every preset holds its spheres to that, so the study-size ones (2.6 radii with the study's
modulus: through the blade) meet a blade the way the coarse ones do."""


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
    neighbor_bin_m: float | None = Field(
        default=None, gt=0.0, description="bin size of the neighbour search; None = "
        "LIGGGHTS' own, half the cutoff. Why: the turning rotor's mesh lists are rebuilt "
        "every few dozen steps at a cost that grows as triangle area / bin^2; at the study's "
        "2.8 mm cutoff the default 1.4 mm bins made a step with parked straw 8x as costly "
        "as with 5 mm bins")
    impact_overlap_limit: float | None = Field(
        default=IMPACT_OVERLAP_LIMIT, gt=0.0, lt=1.0,
        description="deepest overlap a blade strike at the reference tip speed may press a "
        "straw sphere in, as a fraction of its contact radius; the straw's contact modulus "
        "is raised as far as that needs (solver/dem/contact_stiffening.py); None = the "
        "study's modulus whatever the overlap")
    feed_insertion: Literal["staged", "parked"] = Field(
        default="parked", description="how straw waits for its release: staged = each "
        "batch is read into the run (with its bonds, `read_data add`) at its release step, "
        "at its release pose; parked = every stem is in the first data file, lifted above "
        "the machine, and moved down at its release step. The same field either way. Why "
        "staged: a parked sphere costs about what an active one does (binning, pair and "
        "bond loops, wall loops) while doing nothing, 86 % of a study step "
        "(docs/device-record.md, \"Parked straw\"). Staged gives today's responses within "
        "their scatter at smoke over 12 seeds and at bench over 6 (no paired difference "
        "beyond one standard error); parked stays the default until the cost model counts "
        "a staged run's resident particle-steps")
    discharged_straw: Literal["kept", "removed"] = Field(
        default="kept", description="what becomes of straw once the machine is done with it: "
        "kept = every sphere stays in the run to the end; removed = a sphere lying on the "
        "ground (or fallen below it) more than a chain length behind the outlet plane is "
        "deleted from the run at a dump step, right after the dump has recorded it (the "
        "deck's `delete_atoms region gone`, solver/dem/model/deck.py). Why: over a point "
        "the run holds about half its straw, and each sphere in it costs about 0.4 us a "
        "step however far behind the machine it lies (docs/device-record.md, \"A study "
        "point's cost\"). The responses are read the same way: a piece that far behind "
        "has crossed the outlet (R2) and landed (its landing breaks are in, R1); a bond "
        "the deletion cuts is not a break (post-processing drops the bond style's "
        "partner_missing events). Why kept is the default: it saves little (straw lies "
        "under the rotor for most of its stay: 1.05x per study point, measured) and, run "
        "for run at bench, R2 came out higher with removal although a replay on the same "
        "trajectory reads every response the same (docs/device-record.md)")
    cores: int = Field(default=1, ge=1, description="MPI ranks of a run unless its spec "
                       "says (cores)")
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
            # 25 mm bins instead of LIGGGHTS' ~9 mm: fewer bins for the rotor's mesh
            # lists to visit; bit-identical output at smoke (docs/device-record.md)
            neighbor_bin_m=0.025,
            # close to the rotor (clear of the housing up to C = 14 cm) so that the first
            # stems meet the blades after ~0.2 s instead of ~0.4 s
            inlet={"inlet_start_m": 0.41, "inlet_length_m": 0.06},
        ),
        Fidelity(
            name="bench", purpose="one design point in a few minutes on one core: enough "
            "straw and time for the responses to react to the factors",
            sphere_radius_mm=3.3, width_m=0.2, simulated_time_s=1.6,
            release_interval_s=0.01, sample_interval_s=5e-4, dump_interval_s=2e-3,
            bond_damping=0.1, neighbor_skin_m=0.012, neighbor_bin_m=0.025,
            inlet={"inlet_start_m": 0.41, "inlet_length_m": 0.2},
        ),
        Fidelity(
            name="study", purpose="the study's sphere size and 2 s over the full 2.4 m width "
            "(a cluster job; the chain's own time step, not the study's 2e-6 s)",
            sphere_radius_mm=0.55, width_m=2.4, simulated_time_s=2.0,
            release_interval_s=0.005, sample_interval_s=2e-4, dump_interval_s=5e-3,
            bond_damping=0.1, neighbor_skin_m=0.0015, neighbor_bin_m=0.005,
            # ~50 core-hours a point: 32 ranks (75 mm slabs) make it an overnight job
            cores=32,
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
