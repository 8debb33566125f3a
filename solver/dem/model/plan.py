"""From a run specification to every number the deck and the post-processing use.

The plan is where the specification meets the physics modules: the geometry (with the
clearance factor and the wear switch applied), the straw chain at the preset's sphere size
(coarse-grained so it is the study's straw), the bonds at the switch's moisture, the time
step from its limits, the contact materials, the feed rate. It is computed once, written
into result.json, and the deck is rendered from it alone, so what ran is what is reported.
Cross-field problems a user can cause are InputError naming the specification field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from solver.dem.adhesion import cohesion_energy_density
from solver.dem.coarse_grain import coarse_grain
from solver.dem.contact_stiffening import ContactStiffening, stiffen_contact
from solver.dem.geometry import ChopperGeometry, parse_geometry
from solver.dem.geometry.layout import layout_of
from solver.dem.materials import (
    DemParameters,
    effective_modulus,
    load_parameters,
    parameters_from_mapping,
)
from solver.dem.model.fidelity import Fidelity, fidelity
from solver.dem.model.spec import RunSpec
from solver.dem.straw import StrawChain, study_chain
from solver.dem.timestep import TimeStepReport, chain_time_steps, choose_time_step
from solver.errors import InputError

REFERENCE_RPM = 2400.0
"""The time step is chosen for blade impacts at this speed (top of the study's single-factor
range) or the run's own, whichever is faster, so every point of a study box integrates with
the same step and the step is not a hidden second factor."""
HOLDUP_REVOLUTIONS = 3.0
"""Straw stays in the chamber for about this many revolutions (capture-throw cycles)."""
HOLDUP_LIMIT = 0.3
"""Largest fraction of the chamber the straw envelope may fill over that hold-up."""
SOIL_MODULUS_PA = 1.0e7
"""Contact modulus of the field surface (compacted wet paddy soil is of this order)."""
SOIL_POISSON = 0.3


@dataclass(frozen=True)
class Materials:
    """Contact properties per atom type: 1 straw, 2 blade steel, 3 ground."""

    youngs_modulus: tuple[float, float, float]
    poisson_ratio: tuple[float, float, float]
    restitution: tuple[tuple[float, ...], ...]
    friction: tuple[tuple[float, ...], ...]
    rolling_friction: tuple[tuple[float, ...], ...]
    cohesion_energy_density: tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class RunPlan:
    """Everything a deck is rendered from (SI units)."""

    spec: RunSpec
    fidelity: Fidelity
    params: DemParameters
    geometry: ChopperGeometry
    chain: StrawChain
    time_steps: TimeStepReport
    time_step_s: float
    steps: int
    materials: Materials
    contact: ContactStiffening
    feed_rate_stems_s: float
    stem_density_per_m2: float
    omega_rad_s: float
    bond_scale: dict[str, float]

    @property
    def simulated_time_s(self) -> float:
        return self.steps * self.time_step_s

    @property
    def straw_mass_kg(self) -> float:
        return self.chain.mass

    def steps_for(self, seconds: float) -> int:
        """Whole steps in ``seconds`` (at least one)."""
        return max(1, round(seconds / self.time_step_s))

    def summary(self) -> dict[str, Any]:
        """The plan's numbers for result.json."""
        c = self.chain
        return {
            "fidelity": self.fidelity.model_dump(),
            "time_step_s": self.time_step_s,
            "steps": self.steps,
            "simulated_time_s": self.simulated_time_s,
            "time_step_limits": self.time_steps.as_dict(),
            "time_step_reference_rpm": max(REFERENCE_RPM, self.spec.rotor_speed_rpm),
            "contact": self.contact.as_dict(),
            "feed_rate_stems_s": self.feed_rate_stems_s,
            "stem_density_per_m2": self.stem_density_per_m2,
            "omega_rad_s": self.omega_rad_s,
            "chain": {
                "spheres_per_straw": c.sphere_count,
                "spacing_m": c.spacing,
                "geometric_radius_m": c.geometric_radius,
                "contact_radius_m": c.contact_radius,
                "sphere_mass_kg": c.sphere_mass,
                "density_kg_m3": c.density(),
                "straw_mass_kg": c.mass,
                "straw_length_m": c.length,
                "bond_radius_m": c.bond.radius,
                "kn_n_m3": c.bond.normal_stiffness,
                "kt_n_m3": c.bond.tangential_stiffness,
                "sigma_max_pa": c.bond.normal_strength,
                "tau_max_pa": c.bond.tangential_strength,
            },
            "bond_scale": self.bond_scale,
            "materials": {
                "types": ["straw", "steel", "ground"],
                "youngs_modulus_pa": list(self.materials.youngs_modulus),
                "cohesion_energy_density_j_m3": [list(r) for r in
                                                 self.materials.cohesion_energy_density],
            },
        }


def _parameters(spec: RunSpec) -> DemParameters:
    base = load_parameters(spec.params_file) if spec.params_file else DemParameters()
    if not spec.params:
        return base
    try:
        return parameters_from_mapping({**base.model_dump(), **spec.params})
    except InputError as err:
        err.field = f"params.{err.field}" if err.field else "params"
        raise


def _geometry(spec: RunSpec, fid: Fidelity) -> tuple[ChopperGeometry, ChopperGeometry]:
    """The spec's geometry at its clearance; with blade wear, tips worn back by w.

    Wear shortens the blades while the axis, the housing and any counter-knives stay: R_tip
    - w, clearance + w, tip-ground gap + w, a knife's reach - w. The housing (radius R_tip +
    clearance) is then identical file for file, so the switch changes only the rotor mesh.
    Returns (as built new, as simulated).
    """
    data: dict[str, Any] = {"width_m": fid.width_m, **fid.inlet, **spec.geometry,
                            "clearance_m": spec.clearance_m}
    base = parse_geometry(data, field_prefix="geometry")
    _check_clearance(spec, base)
    wear = spec.physics.blade_wear
    if not wear.enabled:
        return base, base
    w = wear.worn_length_mm / 1000.0
    if w >= base.blade_length_m - 0.01:
        raise InputError(f"a wear of {wear.worn_length_mm:g} mm leaves less than 10 mm of "
                         "blade", field="physics.blade_wear.worn_length_mm")
    worn: dict[str, Any] = {
        **base.model_dump(exclude_unset=True), "blade_tip_radius_m": base.blade_tip_radius_m - w,
        "blade_length_m": base.blade_length_m - w, "clearance_m": base.clearance_m + w,
        "tip_ground_gap_m": base.tip_ground_gap_m + w}
    if base.stationary_blade_reach_m is not None:
        # The knives stay where they were mounted: the worn tip circle falls back from them.
        worn["stationary_blade_reach_m"] = base.stationary_blade_reach_m - w
    return base, parse_geometry(worn, field_prefix="physics.blade_wear")


def _check_clearance(spec: RunSpec, geo: ChopperGeometry) -> None:
    """The gap between stationary blades and flail tips must pass at least a stem.

    Only blades in line with the rows narrow it; counter-knives stand beside the flails.
    """
    lay = layout_of(geo)
    gap = geo.clearance_m
    if lay.stationary_blades and not lay.stationary_between_rows:
        gap = lay.stationary_inner_m - geo.blade_tip_radius_m
    stem = 2.0 * DemParameters().outer_diameter_m
    if gap < stem:
        raise InputError(
            f"a clearance of {spec.clearance_cm:g} cm leaves {gap * 100:.3g} cm between the "
            f"flail tips and the stationary blades, less than two straw diameters "
            f"({stem * 100:.2g} cm)", field="clearance_cm",
            hint=f"use more than {(geo.clearance_m - gap + stem) * 100:.3g} cm, or lower "
            "geometry.stationary_blade_height_m")


def _chain(params: DemParameters, fid: Fidelity, spec: RunSpec) -> tuple[StrawChain,
                                                                            dict[str, float]]:
    fine = study_chain(params)
    r = fid.sphere_radius_mm / 1000.0
    chain = fine if math.isclose(r, fine.geometric_radius) else coarse_grain(fine, r)
    moist = spec.physics.moisture_bonds
    scale = {"stiffness": 1.0, "strength": 1.0}
    if moist.enabled:
        ref = (params.straw_moisture_content_mean if moist.reference_moisture_pct is None
               else moist.reference_moisture_pct)
        d = moist.moisture_pct - ref
        scale = {"stiffness": math.exp(moist.stiffness_sensitivity_per_pct * d),
                 "strength": math.exp(moist.strength_sensitivity_per_pct * d)}
        b = chain.bond
        chain = replace(chain, bond=replace(
            b, normal_stiffness=b.normal_stiffness * scale["stiffness"],
            tangential_stiffness=b.tangential_stiffness * scale["stiffness"],
            normal_strength=b.normal_strength * scale["strength"],
            tangential_strength=b.tangential_strength * scale["strength"],
            # Brazier's moment is proportional to the wall's modulus
            kink=None if b.kink is None else replace(
                b.kink, moment=b.kink.moment * scale["stiffness"])))
    return chain, scale


def _materials(params: DemParameters, spec: RunSpec, chain: StrawChain,
               stiffening: ContactStiffening) -> Materials:
    """Per-type contact properties; ``params`` carries the straw's (stiffened) contact
    modulus, and the field surface is stiffened by the same factor, so that a piece thrown
    onto the ground or a catch wall stops there as it does at the coarse sizes."""
    e_s, nu_s = params.straw_youngs_modulus, params.straw_poisson_ratio
    e_b, nu_b = params.blade_youngs_modulus, params.blade_poisson_ratio
    ground = spec.physics.straw_ground
    # Off: a smooth plane. Restitution as straw-blade (a hard surface), no friction.
    g_e = ground.restitution if ground.enabled else params.restitution_straw_blade
    g_mu = ground.friction if ground.enabled else 0.0
    g_rr = ground.rolling_friction if ground.enabled else 0.0
    sb_e, sb_mu = params.restitution_straw_blade, params.static_friction_straw_blade
    sb_rr = params.rolling_friction_straw_blade
    ss_e, ss_mu = params.restitution_straw_straw, params.static_friction_straw_straw
    ss_rr = params.rolling_friction_straw_straw
    adhesion = spec.physics.wet_adhesion
    k_ss = 0.0
    if adhesion.enabled:
        gamma = (params.jkr_surface_energy_straw_straw if adhesion.surface_energy_j_m2 is None
                 else adhesion.surface_energy_j_m2)
        rc = chain.contact_radius
        k_ss = cohesion_energy_density(gamma, rc, rc, effective_modulus(e_s, nu_s, e_s, nu_s),
                                       "sjkr2")
    # Steel-steel and steel-ground pairs never touch (meshes); any valid value will do.
    return Materials(
        youngs_modulus=(e_s, e_b, SOIL_MODULUS_PA * stiffening.factor),
        poisson_ratio=(nu_s, nu_b, SOIL_POISSON),
        restitution=((ss_e, sb_e, g_e), (sb_e, 0.5, 0.5), (g_e, 0.5, 0.5)),
        friction=((ss_mu, sb_mu, g_mu), (sb_mu, 0.5, 0.5), (g_mu, 0.5, 0.5)),
        rolling_friction=((ss_rr, sb_rr, g_rr), (sb_rr, 0.0, 0.0), (g_rr, 0.0, 0.0)),
        cohesion_energy_density=((k_ss, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
    )


def _check_holdup(spec: RunSpec, geo: ChopperGeometry, params: DemParameters,
                  rate: float) -> None:
    """Refuse a feed whose straw would fill the chamber before the rotor can clear it."""
    lay = layout_of(geo)
    span = (geo.housing_rear_deg - geo.housing_front_deg) / 360.0
    chamber = math.pi * (lay.housing_radius_m**2 - geo.shaft_radius_m**2) * geo.width_m * span
    stem = math.pi / 4.0 * params.outer_diameter_m**2 * params.length_m
    holdup = HOLDUP_REVOLUTIONS * 60.0 / spec.rotor_speed_rpm
    fill = rate * holdup * stem / chamber
    if fill > HOLDUP_LIMIT:
        raise InputError(
            f"the feed ({rate:.4g} stems/s) would fill {fill:.0%} of the chamber within "
            f"{HOLDUP_REVOLUTIONS:g} revolutions; the chamber cannot hold it",
            field="forward_speed_m_s",
            hint="lower the forward speed or feed.stem_density_per_m2, or raise the rotor speed")


def _check_some_feed(spec: RunSpec, rate: float, duration: float) -> None:
    """Refuse a run that would release no stem (the feed schedule rounds the expected count
    to whole stems): LIGGGHTS cannot read a deck without straw, and a run with nothing to
    chop has no responses."""
    stems = spec.physics.non_steady_feed.stems_by(rate, duration)
    if stems < 0.5:
        raise InputError(
            f"the run feeds {stems:.2g} stems ({rate:.3g} stems/s on average over "
            f"{duration:.3g} s), less than one", field="simulated_time_s",
            hint="run longer, or raise the forward speed, the stem density or the width")


def plan_run(spec: RunSpec) -> RunPlan:
    """Resolve the specification; raises InputError before anything is written."""
    fid = fidelity(spec.fidelity)
    params = _parameters(spec)
    new, geo = _geometry(spec, fid)
    chain, scale = _chain(params, fid, spec)
    # the new blade's tip: a switch (wear) must not change the integration step; and the
    # contact modulus is the preset's at the reference speed, the same at every design point
    reference = REFERENCE_RPM * 2.0 * math.pi / 60.0 * new.blade_tip_radius_m
    stiffening = stiffen_contact(chain, params, reference, fid.impact_overlap_limit)
    contact_params = stiffening.applied_to(params)
    impact = reference * max(1.0, spec.rotor_speed_rpm / REFERENCE_RPM)
    report = chain_time_steps(chain, contact_params, impact)
    requested = spec.time_step_s if spec.time_step_s is not None else fid.time_step_s
    try:
        dt = choose_time_step(report, requested)
    except InputError as err:
        err.field = "time_step_s"
        raise
    density = (params.straw_stem_density if spec.feed.stem_density_per_m2 is None
               else spec.feed.stem_density_per_m2)
    rate = density * geo.width_m * spec.forward_speed_m_s
    _check_holdup(spec, geo, params, rate)
    duration = spec.simulated_time_s or fid.simulated_time_s
    _check_some_feed(spec, rate, duration)
    return RunPlan(
        spec=spec, fidelity=fid, params=params, geometry=geo, chain=chain,
        time_steps=report, time_step_s=dt, steps=max(1, round(duration / dt)),
        materials=_materials(contact_params, spec, chain, stiffening), contact=stiffening,
        feed_rate_stems_s=rate,
        stem_density_per_m2=density, omega_rad_s=spec.rotor_speed_rpm * 2.0 * math.pi / 60.0,
        bond_scale=scale,
    )
