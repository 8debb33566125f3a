"""The integration time step: every limit computed, the smallest chosen, an unsafe one refused.

A bonded straw has four clocks: the Rayleigh wave crossing a sphere, the Hertz collision of
a sphere with a blade at tip speed, the axial and the rotational vibration of a bond. The
step must resolve the fastest. Two tiers (docs/straw-model.md):

* critical (a user step above it is refused): dt_R, sqrt(m/k_axial), sqrt(I/k_rot), and
  t_hertz / 10 (fewer than 10 steps per collision do not resolve its force pulse);
* recommended (chosen when the user gives none): 0.2 dt_R, 0.2 of each bond limit, and
  t_hertz / 20.

sqrt(m/k) is Verlet's stability limit for a chain: its highest mode has omega = 2 sqrt(k/m)
and the scheme is stable for dt < 2/omega.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from solver.dem.materials import DemParameters, effective_modulus
from solver.dem.straw import StrawChain
from solver.errors import InputError

RAYLEIGH_FACTOR = 0.2
"""Fraction of the Rayleigh time used as the recommended step (common DEM practice 0.1-0.3)."""
BOND_FACTOR = 0.2
"""Fraction of the bond stability limits used as the recommended step."""
CONTACT_STEPS_RECOMMENDED = 20
"""Steps per Hertz collision at the fastest impact for the recommended step."""
CONTACT_STEPS_MINIMUM = 10
"""Steps per Hertz collision below which a user step is refused."""


def rayleigh_time_step(radius: float, density: float, shear_modulus: float,
                       poisson_ratio: float) -> float:
    """pi R sqrt(rho/G) / (0.1631 nu + 0.8766), s: time for a Rayleigh wave to cross a sphere."""
    return math.pi * radius * math.sqrt(density / shear_modulus) / (
        0.1631 * poisson_ratio + 0.8766)


def _require_impact_velocity(velocity: float) -> None:
    if not (math.isfinite(velocity) and velocity > 0.0):
        raise InputError(f"impact velocity must be positive, got {velocity!r}",
                         field="impact_velocity")


def hertz_contact_time(mass_eff: float, radius_eff: float, modulus_eff: float,
                       velocity: float) -> float:
    """Duration of an elastic Hertz impact, 2.87 (m*^2 / (R* E*^2 v))^(1/5), s."""
    _require_impact_velocity(velocity)
    return 2.87 * (mass_eff**2 / (radius_eff * modulus_eff**2 * velocity)) ** 0.2


def hertz_max_overlap(mass_eff: float, radius_eff: float, modulus_eff: float,
                      velocity: float) -> float:
    """Deepest overlap of an elastic Hertz impact, (15 m* v^2 / (16 E* sqrt(R*)))^(2/5), m.

    Why: the time step resolves an impact, but not whether the sphere stops before it has
    passed through what it hit. Where the overlap reaches the contact radius, a blade or a
    wall no thicker than a sphere lets it through (a lost atom), and Hertz is long past its
    small-overlap validity. The kinetic energy 1/2 m v^2 equals the Hertz work
    (8/15) E* sqrt(R*) delta^(5/2) at the deepest point."""
    _require_impact_velocity(velocity)
    return (15.0 * mass_eff * velocity**2 / (16.0 * modulus_eff * math.sqrt(radius_eff))) ** 0.4


def bond_axial_time_step(mass: float, stiffness: float) -> float:
    """sqrt(m/k), s, with k the larger of the bond's axial and shear springs (N/m)."""
    return math.sqrt(mass / stiffness)


def bond_rotational_time_step(inertia: float, stiffness: float) -> float:
    """sqrt(I/k_rot), s, with k_rot (N m/rad) the stiffest rotational coupling."""
    return math.sqrt(inertia / stiffness)


def blade_tip_speed(rotor_speed_rpm: float, tip_radius: float) -> float:
    """omega r, m/s: the fastest impact a straw sphere meets in the chopper."""
    return rotor_speed_rpm * 2.0 * math.pi / 60.0 * tip_radius


@dataclass(frozen=True)
class TimeStepReport:
    """Every limit (s), the chosen step and which limit governs it."""

    rayleigh: float
    hertz_contact_time: float
    bond_axial: float
    bond_rotational: float
    impact_velocity: float
    impact_overlap: float  # deepest Hertz overlap of a blade impact / contact radius

    @property
    def critical_limits(self) -> dict[str, float]:
        return {
            "rayleigh": self.rayleigh,
            "hertz_contact": self.hertz_contact_time / CONTACT_STEPS_MINIMUM,
            "bond_axial": self.bond_axial,
            "bond_rotational": self.bond_rotational,
        }

    @property
    def recommended_limits(self) -> dict[str, float]:
        return {
            "rayleigh": RAYLEIGH_FACTOR * self.rayleigh,
            "hertz_contact": self.hertz_contact_time / CONTACT_STEPS_RECOMMENDED,
            "bond_axial": BOND_FACTOR * self.bond_axial,
            "bond_rotational": BOND_FACTOR * self.bond_rotational,
        }

    @property
    def critical(self) -> float:
        return min(self.critical_limits.values())

    @property
    def recommended(self) -> float:
        return min(self.recommended_limits.values())

    @property
    def governing(self) -> str:
        """Name of the limit that sets the recommended step."""
        limits = self.recommended_limits
        return min(limits, key=limits.__getitem__)

    def as_dict(self) -> dict[str, float | str]:
        out: dict[str, float | str] = {f"critical_{k}_s": v
                                       for k, v in self.critical_limits.items()}
        out.update({f"recommended_{k}_s": v for k, v in self.recommended_limits.items()})
        out.update(critical_s=self.critical, recommended_s=self.recommended,
                   governing=self.governing, hertz_contact_time_s=self.hertz_contact_time,
                   impact_velocity_m_s=self.impact_velocity,
                   impact_overlap_fraction=self.impact_overlap)
        return out


def chain_time_steps(chain: StrawChain, params: DemParameters,
                     impact_velocity: float) -> TimeStepReport:
    """The limits of a straw chain in the chopper (blade impacts at ``impact_velocity``).

    Rotational stiffness is the larger of the bond's own bending spring kn I_b and the shear
    spring acting at the contact point, kt A (L/2)^2: for thin bonds the latter dominates.
    """
    bond = chain.bond
    mass, radius = chain.sphere_mass, chain.contact_radius
    e_straw = params.straw_youngs_modulus
    e_blade = effective_modulus(e_straw, params.straw_poisson_ratio,
                                params.blade_youngs_modulus, params.blade_poisson_ratio)
    k_axial = max(bond.axial_spring, bond.shear_spring)
    k_rot = max(bond.bending_spring, bond.twisting_spring,
                bond.shear_spring * (chain.spacing / 2.0) ** 2)
    return TimeStepReport(
        rayleigh=rayleigh_time_step(radius, chain.density(), params.straw_shear_modulus,
                                    params.straw_poisson_ratio),
        # The blade is infinitely heavy and flat at the scale of a sphere: m* = m, R* = r.
        hertz_contact_time=hertz_contact_time(mass, radius, e_blade, impact_velocity),
        # Two free spheres on one bond vibrate at sqrt(2k/m); a chain's top mode at 2 sqrt(k/m)
        # sets the tighter Verlet limit 2/omega = sqrt(m/k).
        bond_axial=bond_axial_time_step(mass, k_axial),
        bond_rotational=bond_rotational_time_step(chain.sphere_inertia, k_rot),
        impact_velocity=impact_velocity,
        impact_overlap=hertz_max_overlap(mass, radius, e_blade, impact_velocity) / radius,
    )


def choose_time_step(report: TimeStepReport, requested: float | None = None) -> float:
    """The recommended step, or the user's if it is at most the critical one."""
    if requested is None:
        return report.recommended
    if not (math.isfinite(requested) and requested > 0.0):
        raise InputError(f"must be a positive number of seconds, got {requested!r}",
                         field="time_step")
    if requested > report.critical:
        limits = report.critical_limits
        worst = min(limits, key=limits.__getitem__)
        raise InputError(
            f"{requested:.3g} s is above the critical step {report.critical:.3g} s "
            f"(set by {worst})", field="time_step",
            hint=f"use at most {report.recommended:.3g} s, or leave it out to choose it")
    return requested
