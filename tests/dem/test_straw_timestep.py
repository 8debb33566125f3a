"""Time-step limits against hand values; the automatic choice; an unsafe step refused."""

from __future__ import annotations

import math

import pytest

from solver.dem.coarse_grain import coarse_grain
from solver.dem.materials import DemParameters
from solver.dem.straw import study_chain
from solver.dem.timestep import (
    TimeStepReport,
    blade_tip_speed,
    bond_axial_time_step,
    chain_time_steps,
    choose_time_step,
    hertz_contact_time,
    hertz_max_overlap,
    rayleigh_time_step,
)
from solver.errors import InputError

PARAMS = DemParameters()


def test_rayleigh_by_hand() -> None:
    # R 0.65 mm, rho 240, G 1 MPa, nu 0.4: pi 6.5e-4 0.015492 / 0.94184 = 3.3589e-5 s
    dt = rayleigh_time_step(0.65e-3, 240.0, 1.0e6, 0.4)
    assert dt == pytest.approx(math.pi * 0.65e-3 * math.sqrt(240e-6) / 0.94184, rel=1e-12)
    assert dt == pytest.approx(3.3589e-5, rel=1e-4)


def test_hertz_contact_time_by_hand_and_scaling() -> None:
    m, r, e, v = 2.761e-7, 0.65e-3, 3.333e6, 25.0
    t = hertz_contact_time(m, r, e, v)
    assert t == pytest.approx(2.87 * (m * m / (r * e * e * v)) ** 0.2)
    assert t == pytest.approx(3.83e-5, rel=5e-3)
    # t ~ v^(-1/5): 32 x faster impact -> half the contact time
    assert hertz_contact_time(m, r, e, 32 * v) == pytest.approx(t / 2)
    with pytest.raises(InputError) as err:
        hertz_contact_time(m, r, e, 0.0)
    assert err.value.field == "impact_velocity"


def test_bond_limit_and_tip_speed_by_hand() -> None:
    assert bond_axial_time_step(1e-6, 1e4) == pytest.approx(1e-5)
    assert blade_tip_speed(2000, 0.3) == pytest.approx(2000 * 2 * math.pi / 60 * 0.3)


def _report() -> TimeStepReport:
    return TimeStepReport(rayleigh=1e-4, hertz_contact_time=4e-5, bond_axial=3e-5,
                          bond_rotational=2e-5, impact_velocity=40.0, impact_overlap=0.5)


def test_choice_is_minimum_of_factored_limits() -> None:
    r = _report()
    # recommended: 0.2e-4, 2e-6, 6e-6, 4e-6 -> contact governs with 2e-6
    assert r.recommended == pytest.approx(2e-6)
    assert r.governing == "hertz_contact"
    # critical: 1e-4, 4e-6, 3e-5, 2e-5 -> 4e-6
    assert r.critical == pytest.approx(4e-6)
    assert choose_time_step(r) == pytest.approx(2e-6)
    assert choose_time_step(r, 3.9e-6) == 3.9e-6
    d = r.as_dict()
    assert d["governing"] == "hertz_contact" and d["critical_rayleigh_s"] == 1e-4


def test_unsafe_step_refused_with_critical_value() -> None:
    r = _report()
    with pytest.raises(InputError) as err:
        choose_time_step(r, 5e-6)
    assert err.value.field == "time_step"
    assert "4e-06" in err.value.message
    assert "hertz_contact" in err.value.message
    with pytest.raises(InputError):
        choose_time_step(r, -1e-6)


def test_chain_limits_follow_from_chain() -> None:
    chain = study_chain(PARAMS)
    r = chain_time_steps(chain, PARAMS, blade_tip_speed(2200, 0.25))
    assert r.rayleigh == pytest.approx(rayleigh_time_step(
        0.65e-3, chain.density(), 1e6, 0.4))
    k = max(chain.bond.axial_spring, chain.bond.shear_spring)
    assert r.bond_axial == pytest.approx(math.sqrt(chain.sphere_mass / k))
    assert r.recommended <= min(r.critical_limits.values())


def test_coarse_chain_allows_a_larger_step() -> None:
    fine = study_chain(PARAMS)
    coarse = coarse_grain(fine, 3.3e-3)
    v = blade_tip_speed(2200, 0.25)
    assert (chain_time_steps(coarse, PARAMS, v).recommended
            > 5 * chain_time_steps(fine, PARAMS, v).recommended)


def test_hertz_overlap_matches_an_integrated_impact() -> None:
    # m x'' = -(4/3) E* sqrt(R) x^1.5 from x' = v: the deepest x, by scipy's integrator
    from scipy.integrate import solve_ivp

    m, r, e, v = 1.7e-5, 3.9e-3, 3.3e6, 57.6

    def rhs(_: float, y: list[float]) -> list[float]:
        return [y[1], -(4.0 / 3.0) * e * math.sqrt(r) * max(y[0], 0.0) ** 1.5 / m]

    def turning(_: float, y: list[float]) -> float:
        return y[1]

    turning.terminal = True  # type: ignore[attr-defined]
    sol = solve_ivp(rhs, (0.0, 1.0), [0.0, v], events=turning, rtol=1e-10, atol=1e-14)
    assert hertz_max_overlap(m, r, e, v) == pytest.approx(sol.y_events[0][0][0], rel=1e-6)
    # and the impact lasts the contact time: twice the time to the turning point
    assert hertz_contact_time(m, r, e, v) == pytest.approx(2 * sol.t_events[0][0], rel=2e-3)


def test_impact_overlap_grows_as_the_spheres_shrink() -> None:
    # the chain keeps the tube's mass per length, so a finer sphere is denser and a blade
    # strike at tip speed presses it further in, relative to its size
    fine = study_chain(DemParameters())
    v = blade_tip_speed(2400, 0.25)
    overlaps = [chain_time_steps(c, DemParameters(), v).impact_overlap
                for c in (coarse_grain(fine, 3.3e-3), coarse_grain(fine, 1.65e-3), fine)]
    assert overlaps == sorted(overlaps)
    assert overlaps[0] < 1.0 < overlaps[1]  # 1.65 mm spheres pass through a blade
    report = chain_time_steps(fine, DemParameters(), v)
    assert report.as_dict()["impact_overlap_fraction"] == report.impact_overlap
