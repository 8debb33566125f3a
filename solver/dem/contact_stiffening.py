"""How stiff the straw's contact must be for a blade strike to stop a sphere in front of it.

The chain keeps the tube's mass per length, so a finer sphere is denser (67 kg/m^3 at the
coarse 3.3 mm, 2400 kg/m^3 at the study's 0.55 mm). With the study's soft contact modulus a
strike at tip speed presses a study-size sphere 2.6 radii into the blade
(docs/straw-model.md): its centre crosses the blade's face and the mesh contact pushes it
through. The run then measures spheres passing through steel, not straw being hit.

A preset therefore states how deep a strike may press a sphere in (``impact_overlap_limit``,
a fraction of the contact radius, at the reference tip speed), and the straw's contact
modulus is raised to the smallest value that keeps it, never lowered. The field surface
(the ground mesh and the catch walls on the box faces, soil of 10 MPa) is stiffened by the
same factor: a study-size fragment thrown onto it at 56 m/s went through the box's front
catch wall when only the straw was stiffened (against soil the straw's own modulus hardly
counts). So every contact of straw is the same factor stiffer and the surfaces keep their
ratios. Only the contacts change: the bonds (the straw's EA, EI, GJ and strengths) come
from the tube, the pull-off force of the wet adhesion is kept by re-deriving the cohesion
energy density from the new modulus (solver/dem/adhesion.py), and LIGGGHTS' Hertz damping
follows the restitution coefficient whatever the modulus. What it does change is the
contacts' compliance: stiffer surfaces, shorter contacts, less elastic energy stored per
strike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from solver.dem.materials import DemParameters, effective_modulus, youngs_modulus
from solver.dem.straw import StrawChain
from solver.dem.timestep import hertz_max_overlap
from solver.errors import InputError


@dataclass(frozen=True)
class ContactStiffening:
    """The contact shear modulus a run uses, and why."""

    study_shear_modulus_pa: float
    shear_modulus_pa: float
    impact_overlap_limit: float | None
    reference_impact_m_s: float
    study_impact_overlap: float  # at the reference strike, with the study's modulus
    impact_overlap: float  # the same, with the modulus used

    @property
    def factor(self) -> float:
        return self.shear_modulus_pa / self.study_shear_modulus_pa

    def as_dict(self) -> dict[str, float | None]:
        return {"study_straw_shear_modulus_pa": self.study_shear_modulus_pa,
                "straw_shear_modulus_pa": self.shear_modulus_pa,
                "stiffening_factor": self.factor,
                "impact_overlap_limit": self.impact_overlap_limit,
                "reference_impact_m_s": self.reference_impact_m_s,
                "study_impact_overlap_fraction": self.study_impact_overlap,
                "impact_overlap_fraction": self.impact_overlap}

    def applied_to(self, params: DemParameters) -> DemParameters:
        """``params`` with the contact modulus this run uses (everything else as given)."""
        return params.model_copy(update={"straw_shear_modulus": self.shear_modulus_pa})


def _overlap(chain: StrawChain, params: DemParameters, shear_modulus: float,
             velocity: float) -> float:
    e_s = youngs_modulus(shear_modulus, params.straw_poisson_ratio)
    e_star = effective_modulus(e_s, params.straw_poisson_ratio, params.blade_youngs_modulus,
                               params.blade_poisson_ratio)
    return hertz_max_overlap(chain.sphere_mass, chain.contact_radius, e_star,
                             velocity) / chain.contact_radius


def stiffen_contact(chain: StrawChain, params: DemParameters, velocity: float,
                    limit: float | None) -> ContactStiffening:
    """The smallest straw contact modulus (at least the given one) for which a strike at
    ``velocity`` on a rigid flat blade presses a sphere in by at most ``limit`` radii.

    Inverts the Hertz work balance: delta = limit R needs E* = 15 m v^2 / (16 sqrt(R)
    delta^(5/2)), and E* of straw on steel gives the straw's E, hence G at its Poisson ratio.
    """
    g0 = params.straw_shear_modulus
    before = _overlap(chain, params, g0, velocity)
    if limit is None or before <= limit:
        return ContactStiffening(g0, g0, limit, velocity, before, before)
    if not (math.isfinite(limit) and limit > 0.0):
        raise InputError(f"must be a positive fraction of the contact radius, got {limit!r}",
                         field="impact_overlap_limit")
    r = chain.contact_radius
    e_star = 15.0 * chain.sphere_mass * velocity**2 / (16.0 * math.sqrt(r) * (limit * r) ** 2.5)
    nu_s, nu_b = params.straw_poisson_ratio, params.blade_poisson_ratio
    straw_compliance = 1.0 / e_star - (1.0 - nu_b**2) / params.blade_youngs_modulus
    if straw_compliance <= 0.0:
        raise InputError(
            f"no straw modulus keeps a {velocity:.3g} m/s strike within {limit:g} radii: the "
            "blade steel alone is softer than that", field="impact_overlap_limit",
            hint="allow a deeper overlap or use larger spheres")
    g = (1.0 - nu_s**2) / straw_compliance / (2.0 * (1.0 + nu_s))
    return ContactStiffening(g0, g, limit, velocity, before, _overlap(chain, params, g, velocity))
