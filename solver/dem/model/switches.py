"""Physical effects as named switches, each with its own validated parameters.

A later workflow compares simulation with field data and names the effect the model is
missing, so every effect the reference study left out (or put in) is a switch here rather
than a constant buried in the deck. The defaults reproduce the study: wet adhesion on,
everything else off. Each switch changes the deck in exactly one place (see
``docs/device-model.md``); the deck writer asks only these models, never the user's text.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import BaseModel, ConfigDict, Field


def _f(default: float, unit: str, doc: str, *, gt: float | None = None,
       ge: float | None = None, lt: float | None = None, le: float | None = None) -> Any:
    return Field(default=default, description=f"{doc} [{unit}]",
                 json_schema_extra={"unit": unit}, gt=gt, ge=ge, lt=lt, le=le)


class _Switch(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    enabled: bool = False


class WetAdhesion(_Switch):
    """JKR adhesion between wet straws, mapped to LIGGGHTS' ``cohesion sjkr2`` so that the
    pull-off force per contact is 1.5 pi gamma R* (solver/dem/adhesion.py). On, as in the
    study; ``surface_energy_j_m2`` None takes the parameter set's value (0.55 J/m^2)."""

    enabled: bool = True
    surface_energy_j_m2: float | None = Field(
        default=None, ge=0.0, le=100.0,
        description="JKR surface energy gamma straw-straw; None = parameter set [J/m2]",
        json_schema_extra={"unit": "J/m2"})


class AirDrag(_Switch):
    """Quadratic air drag on every straw sphere, F = 1/2 rho_air Cd A |u - v| (u - v), with A
    the broadside area of the straw segment the sphere stands for (outer diameter x
    spacing): a cylinder in cross-flow, the worst case for a tumbling stem.

    The air u is still (the machine frame moves through still air, which is not exact at
    the inlet), except, with ``rotor_inflow_ratio`` > 0, under the rotor: a flail rotor is a
    fan, and it draws air up from the ground into its tips. Why it matters: the pieces a
    run leaves unchopped are long pieces lying flat on the ground under the rotor, below
    the tips' lowest pass, where no blade reaches them (docs/device-record.md). A 2.3 m/s
    updraft bears a coarse segment's weight. The inflow is the simplest field that lifts
    them: straight up at ratio x the tip speed, in the rotor's footprint (|x| < tip
    radius) below the tip circle, still air elsewhere (not a flow model of the chamber; a
    swirl about the rotor blew the feed out of the inlet and was dropped). The ratio is a
    placeholder to be measured under a running rotor (an anemometer in the ground gap)."""

    air_density_kg_m3: float = _f(1.2, "kg/m3", "density of air", gt=0.0, le=5.0)
    drag_coefficient: float = _f(1.2, "-", "drag coefficient of a cylinder in cross-flow",
                                 gt=0.0, le=5.0)
    rotor_inflow_ratio: float = _f(
        0.0, "-", "speed of the air the rotor draws up from under it, as a fraction of the "
        "blade tip speed (0 = still air everywhere)", ge=0.0, le=1.0)


class MoistureBonds(_Switch):
    """Bond strength and stiffness as functions of the straw's moisture content.

    The study calibrated its bonds at one moisture (62.45 % wet basis). Wet plant stems
    get softer and weaker as moisture rises; we scale both exponentially,
    x(MC) = x_ref exp(s (MC - MC_ref)), with per-point sensitivities s. The default
    sensitivities are literature-typical orders of magnitude, not a calibration: set them
    from a bending/shear test at two moistures (demdoe straw-test) before trusting them.
    Whether wetter straw then chops more depends on both: blades impose displacement and a
    bond breaks at the strain sigma_max / kn, which the defaults *raise* with moisture; at
    equal impact the defaults break no more bonds (measured, docs/device-record.md)."""

    moisture_pct: float = _f(62.45, "%", "moisture content of the straw, wet basis",
                             ge=0.0, lt=95.0)
    reference_moisture_pct: float | None = Field(
        default=None, ge=0.0, lt=95.0,
        description="moisture at which the bonds were calibrated; None = parameter set's "
        "straw_moisture_content_mean [%]", json_schema_extra={"unit": "%"})
    strength_sensitivity_per_pct: float = _f(
        -0.015, "1/%", "d ln(strength) / d MC", ge=-0.2, le=0.2)
    stiffness_sensitivity_per_pct: float = _f(
        -0.02, "1/%", "d ln(stiffness) / d MC", ge=-0.2, le=0.2)


class SwingingFlails(_Switch):
    """Pin-mounted flails that swing back under load instead of rigid, fixed blades.

    LIGGGHTS 3.8 moves a mesh only by prescribed motion, so a free flail (its own rigid
    body on a pin carried by the rotor) cannot be expressed. Our approximation: each flail
    is turned back about its own pin, against the sense of rotation, by the quasi-static
    trailing angle where the centrifugal restoring moment balances the cutting load,
    tan(theta) = F l / (m omega^2 r_pin a) (F load at the tip, l blade length, a pin-to-
    centre-of-mass distance, m flail mass), more at low speed. Only the blades' pose changes:
    a straight blade's tip comes in, an L-blade's foot turns towards the radial (at 20 deg the
    rotor reaches 0.3 mm further, measured). It does not model the flail's recoil after single
    impacts, which is what lowers a real flail's peak torque; the switch makes no such claim
    (docs/device-record.md, measured)."""

    tip_load_n: float = _f(15.0, "N", "mean cutting/drag load at one flail's tip", gt=0.0,
                           le=5000.0)
    max_trailing_deg: float = _f(60.0, "deg", "stop of the flail on its lug", gt=0.0, le=89.0)


class StrawGround(_Switch):
    """Straw-ground contact: soil friction and restitution on the moving field.

    Off (as in the study, which names "no soil-straw interaction"), the ground is a smooth
    plane that only stops straw falling through it. On, straw lying on or landing on the
    field is held by soil friction, so it moves with the field and stops where it lands."""

    friction: float = _f(0.6, "-", "static friction straw-soil", ge=0.0, le=2.0)
    rolling_friction: float = _f(0.1, "-", "rolling friction straw-soil", ge=0.0, le=1.0)
    restitution: float = _f(0.2, "-", "coefficient of restitution straw-soil", gt=0.0, le=1.0)


class NonSteadyFeed(_Switch):
    """A fluctuating feed (swaths, uneven stubble): the stem rate varies sinusoidally,
    rate(t) = rate0 (1 + a sin(2 pi t / T)), with the same mean as the steady feed."""

    amplitude: float = _f(0.5, "-", "relative amplitude a of the feed-rate fluctuation",
                          ge=0.0, le=1.0)
    period_s: float = _f(0.2, "s", "period T of the fluctuation", gt=0.0, le=100.0)

    def stems_by(self, rate: float, t: float) -> float:
        """Expected stems fed by time t at mean ``rate``: rate0 (1 + a sin(2 pi t / T))
        integrated when on (same mean over whole periods), rate0 t when off. One rule for
        the feed schedule and for the plan's check that a run feeds anything."""
        if not self.enabled:
            return rate * t
        w = 2.0 * math.pi / self.period_s
        return rate * (t + self.amplitude / w * (1.0 - math.cos(w * t)))


class BladeWear(_Switch):
    """Worn (blunted) flails: the cutting edge is worn back by ``worn_length_mm``.

    The tip radius shrinks by the worn length while the housing stays where it is, so the
    clearance grows by the same amount; the rounding of the worn edge itself is smaller than
    a coarse straw sphere and is not resolved."""

    worn_length_mm: float = _f(5.0, "mm", "material worn off the flail tips", gt=0.0, le=50.0)


class PhysicsSwitches(BaseModel):
    """Every physical-effect switch of the device model; defaults are the study's model."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    wet_adhesion: WetAdhesion = WetAdhesion()
    air_drag: AirDrag = AirDrag()
    moisture_bonds: MoistureBonds = MoistureBonds()
    swinging_flails: SwingingFlails = SwingingFlails()
    straw_ground: StrawGround = StrawGround()
    non_steady_feed: NonSteadyFeed = NonSteadyFeed()
    blade_wear: BladeWear = BladeWear()

    def enabled(self) -> list[str]:
        """Names of the switches that are on."""
        return [name for name in type(self).model_fields if getattr(self, name).enabled]

    def differs_from_study(self) -> list[str]:
        """Switches set differently from the reference study (adhesion on, rest off)."""
        study = PhysicsSwitches()
        return [name for name in type(self).model_fields
                if getattr(self, name) != getattr(study, name)]
