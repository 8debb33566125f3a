"""Which parameter sets the straw's bending and shear break loads, so calibration moves it.

The study's straw loses a bond either at its critical stress (``bond_normal_strength``,
``bond_tangential_strength``) or when its pair's contact spheres stop overlapping
(:class:`solver.dem.straw.ContactRange`), whichever comes first. Where the contact range
governs (the default straw), the stresses are inert: the break loads follow
``bond_contact_range_factor`` alone, and that one factor scales the bending and the shear
limit together. So with both targets given it can fit only one of them; the plan says which,
and the other is reported with its residual instead of being "fitted" by an inert knob.
"""

from __future__ import annotations

from dataclasses import dataclass

from solver.dem.materials import DemParameters
from solver.dem.straw import study_ring_tube, study_target

RANGE = "bond_contact_range_factor"


@dataclass(frozen=True)
class StrengthPlan:
    """The parameter fitted to each strength target (None: not fitted, see ``notes``)."""

    bending: str | None
    shear: str | None
    notes: tuple[str, ...] = ()


def contact_range_governs(params: DemParameters) -> tuple[bool, bool]:
    """(bending, shear): whether loss of contact, not the critical stress, breaks the straw."""
    stress, limited = study_ring_tube(params).properties(), study_target(params)
    return (limited.failure_moment < stress.failure_moment,
            limited.shear_failure_force < stress.shear_failure_force)


def strength_plan(params: DemParameters, bending: bool, shear: bool) -> StrengthPlan:
    """The knobs for the strength targets given (``bending``/``shear``: target present).

    A kinking straw peaks in bending at its kink (``straw_kink_factor``) whatever breaks it.
    """
    bend_range, shear_range = contact_range_governs(params)
    bend_knob = ("straw_kink_factor" if study_target(params).kink is not None
                 else RANGE if bend_range else "bond_normal_strength") if bending else None
    shear_knob = (RANGE if shear_range else "bond_tangential_strength") if shear else None
    if bend_knob == RANGE and shear_knob == RANGE:
        return StrengthPlan(bending=RANGE, shear=None, notes=(
            f"the contact range, not the critical stresses, breaks this straw in bending and "
            f"in shear, and {RANGE} scales both limits together: it is fitted to "
            f"bending_peak_load_n; shear_peak_load_n is measured at the result and reported "
            f"with its residual, not fitted (bond_normal_strength and bond_tangential_strength "
            f"are inert here)",))
    notes = tuple(
        f"the contact range, not {inert}, breaks this straw in {test}: {RANGE} is fitted "
        f"to {target} ({inert} is inert here)"
        for knob, inert, test, target in (
            (bend_knob, "bond_normal_strength", "bending", "bending_peak_load_n"),
            (shear_knob, "bond_tangential_strength", "shear", "shear_peak_load_n"))
        if knob == RANGE)
    return StrengthPlan(bending=bend_knob, shear=shear_knob, notes=notes)
