"""Tube formulas, the chain <-> tube mapping both ways, and the study's implied figures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from solver.dem.coarse_grain import coarse_grain
from solver.dem.deckfmt import bond_coeff, g
from solver.dem.materials import DemParameters
from solver.dem.straw import (
    BondParameters,
    ContactRange,
    Kink,
    StrawChain,
    TubeSection,
    bond_for,
    brazier_moment,
    build_chain,
    study_chain,
    study_kink,
    study_ring_tube,
    study_single_chain,
    study_target,
    tube_properties,
)
from solver.errors import InputError

PARAMS = DemParameters()
MATCHED = ("length", "mass", "axial_stiffness", "bending_stiffness", "torsional_stiffness",
           "failure_moment", "shear_failure_force")


def test_tube_section_against_hand_values() -> None:
    s = TubeSection(6.6e-3, 5.5e-3)
    # 6.6^2 - 5.5^2 = 13.31 mm^2; 6.6^4 - 5.5^4 = 1897.4736 - 915.0625 = 982.4111 mm^4
    assert s.area == pytest.approx(math.pi / 4 * 13.31e-6, rel=1e-12)
    assert s.second_moment == pytest.approx(math.pi / 64 * 982.4111e-12, rel=1e-9)
    assert s.area * 1e6 == pytest.approx(10.4536, abs=1e-4)
    assert s.second_moment * 1e12 == pytest.approx(48.2240, abs=1e-4)
    assert s.polar_moment == pytest.approx(2 * s.second_moment)
    assert s.radius_of_gyration == pytest.approx(math.sqrt(6.6**2 + 5.5**2) / 4 * 1e-3)
    solid = TubeSection(2e-3, 0.0)
    assert solid.second_moment == pytest.approx(math.pi * (1e-3) ** 4 / 4)


@pytest.mark.parametrize(("do", "di", "field"), [(6.6e-3, 6.6e-3, "straw_inner_diameter"),
                                                  (6.6e-3, 7e-3, "straw_inner_diameter"),
                                                  (-1e-3, 0.0, "straw_outer_diameter")])
def test_non_physical_tube_is_refused(do: float, di: float, field: str) -> None:
    with pytest.raises(InputError) as err:
        TubeSection(do, di)
    assert err.value.field == field


def test_tube_properties_hand_formulas() -> None:
    s = TubeSection(6.6e-3, 4.4e-3)
    t = tube_properties(s, 0.2, 500.0, 1e8, 4e7, 2e7, 1e7)
    a = math.pi / 4 * (6.6e-3**2 - 4.4e-3**2)
    i = math.pi / 64 * (6.6e-3**4 - 4.4e-3**4)
    assert t.mass == pytest.approx(500 * a * 0.2)
    assert t.bending_stiffness == pytest.approx(1e8 * i)
    assert t.axial_stiffness == pytest.approx(1e8 * a)
    assert t.torsional_stiffness == pytest.approx(4e7 * 2 * i)
    assert t.failure_moment == pytest.approx(2e7 * i / 3.3e-3)


def test_bond_geometry_and_forward_mapping_by_hand() -> None:
    b = BondParameters(0.605e-3, 7.6e8, 6.8e8, 7.7e6, 7.2e6)
    chain = StrawChain(182, 1.1e-3, 0.55e-3, 0.65e-3, 1e-7, b)
    p = chain.properties()
    a_b = math.pi * 0.605e-3**2
    i_b = math.pi * 0.605e-3**4 / 4
    assert p.axial_stiffness == pytest.approx(7.6e8 * a_b * 1.1e-3)  # ~0.961 N
    assert p.axial_stiffness == pytest.approx(0.9613, rel=1e-3)
    assert p.bending_stiffness == pytest.approx(7.6e8 * i_b * 1.1e-3)  # ~8.80e-8 N m^2
    assert p.torsional_stiffness == pytest.approx(6.8e8 * 2 * i_b * 1.1e-3)
    assert p.failure_moment == pytest.approx(7.7e6 * i_b / 0.605e-3)
    assert p.length == pytest.approx(0.2002)
    assert p.mass == pytest.approx(182e-7)


def _homogeneous_tube() -> tuple[TubeSection, float]:
    section = TubeSection(6.6e-3, 4.4e-3)
    return section, 0.2002


@pytest.mark.parametrize("radius", [0.55e-3, 1.1e-3, 3.3e-3])
def test_chain_reproduces_tube_at_any_sphere_size(radius: float) -> None:
    section, length = _homogeneous_tube()
    e, g = 2.8e6, 1.0e6
    target = tube_properties(section, length, 240.0, e, g, 1.2e7, 6e6)
    chain = build_chain(target, radius, 1.2 * radius)
    got = chain.properties()
    diffs = target.relative_differences(got)
    for name in MATCHED:
        assert abs(diffs[name]) < 1e-12, name
    # Independent check from the section alone: R_B = 2 sqrt(I_t / A_t), kn L = E A_t / A_b.
    assert chain.bond.radius == pytest.approx(2 * section.radius_of_gyration)
    assert chain.bond.normal_stiffness * chain.spacing * chain.bond.area == pytest.approx(
        e * section.area)
    # The one failure mode not chosen: tension, 4 M_f / R_B.
    assert got.tensile_failure_force == pytest.approx(4 * target.failure_moment
                                                      / chain.bond.radius)


def test_bond_for_inverts_forward_mapping() -> None:
    b = BondParameters(0.9e-3, 3e8, 2e8, 5e6, 4e6)
    chain = StrawChain(50, 2e-3, 1e-3, 1.1e-3, 2e-6, b)
    again = bond_for(chain.properties(), chain.spacing)
    for name in ("radius", "normal_stiffness", "tangential_stiffness", "normal_strength",
                 "tangential_strength"):
        assert getattr(again, name) == pytest.approx(getattr(b, name), rel=1e-12)


def test_positions_any_orientation() -> None:
    chain = study_chain(PARAMS)
    direction = np.array([1.0, 2.0, -2.0])
    pts = chain.positions(start=(0.1, 0.2, 0.3), direction=direction)
    assert pts.shape == (chain.sphere_count, 3)
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert np.allclose(steps, chain.spacing)
    unit = direction / 3.0
    assert np.allclose(pts[0], np.array([0.1, 0.2, 0.3]) + 0.5 * chain.spacing * unit)
    span = np.linalg.norm(pts[-1] - pts[0]) + chain.spacing
    assert span == pytest.approx(0.2002)
    assert chain.bond_pairs()[0] == (0, 1) and len(chain.bond_pairs()) == chain.sphere_count - 1
    with pytest.raises(InputError) as err:
        chain.positions(direction=(0, 0, 0))
    assert err.value.field == "direction"


def test_study_sphere_count_and_overlap() -> None:
    chain = study_chain(PARAMS)
    assert chain.sphere_count == 182  # 200.2 mm / 1.1 mm
    assert chain.spacing == pytest.approx(1.1e-3)
    assert chain.rest_overlap == pytest.approx(0.2e-3)  # 2 x 0.65 - 1.1 mm


def test_study_chain_matches_study_target_and_tube_mass() -> None:
    chain = study_chain(PARAMS)
    target = study_target(PARAMS)
    diffs = target.relative_differences(chain.properties())
    for name in MATCHED:
        assert abs(diffs[name]) < 1e-12, name
    tube_mass = 240.0 * math.pi / 4 * (6.6e-3**2 - 5.5e-3**2) * 0.2002
    assert chain.mass == pytest.approx(tube_mass)
    assert chain.density() * 4 / 3 * math.pi * 0.65e-3**3 * 182 == pytest.approx(tube_mass)


def test_study_single_chain_is_far_too_soft_for_its_tube() -> None:
    """The honest finding: one line of the study's bonds is ~1500x softer than E_straw I_t."""
    single = study_single_chain(PARAMS).properties()
    section = TubeSection(6.6e-3, 5.5e-3)
    ei_tube = PARAMS.straw_youngs_modulus * section.second_moment
    assert single.bending_stiffness == pytest.approx(7.6e8 * math.pi * 0.605e-3**4 / 4 * 1.1e-3)
    assert 1000 < ei_tube / single.bending_stiffness < 2000
    assert single.mass < 0.1 * 240 * section.area * 0.2002


def test_study_ring_tube_by_hand() -> None:
    ring = study_ring_tube(PARAMS)
    assert ring.spheres_per_ring == 15  # 2 x 2.75 sin(pi/15) >= 1.1 > 2 x 2.75 sin(pi/16)
    assert ring.centre_radius == pytest.approx(2.75e-3)
    p = ring.properties()
    a_b = math.pi * 0.605e-3**2
    i_b = a_b * 0.605e-3**2 / 4
    sum_i = 15 * i_b + a_b * 15 * 2.75e-3**2 / 2
    assert p.axial_stiffness == pytest.approx(7.6e8 * 1.1e-3 * 15 * a_b)
    assert p.bending_stiffness == pytest.approx(7.6e8 * 1.1e-3 * sum_i)
    assert p.failure_moment == pytest.approx(7.7e6 * sum_i / (2.75e-3 + 0.605e-3))
    # explicit sum over sphere positions equals n Rc^2 / 2
    y = 2.75e-3 * np.sin(2 * np.pi * np.arange(15) / 15 + 0.3)
    assert float(np.sum(y**2)) == pytest.approx(15 * 2.75e-3**2 / 2)


def test_ring_tube_refuses_sphere_thicker_than_wall() -> None:
    thick = PARAMS.model_copy(update={"sphere_geometric_radius": 0.6,
                                      "sphere_contact_radius": 0.7})
    with pytest.raises(InputError) as err:
        study_ring_tube(thick)
    assert err.value.field == "sphere_geometric_radius"


def test_chain_refuses_contact_radius_below_geometric() -> None:
    section, length = _homogeneous_tube()
    target = tube_properties(section, length, 240.0, 2.8e6, 1e6, 1e7, 5e6)
    with pytest.raises(InputError) as err:
        build_chain(target, 1e-3, 0.9e-3)
    assert err.value.field == "sphere_contact_radius"


def test_contact_range_of_the_study_spheres_by_hand() -> None:
    # contact spheres 2 x 0.65 = 1.3 mm reach, pitch 1.1 mm
    c = ContactRange.of(1.1e-3, 0.65e-3)
    assert c.normal == pytest.approx(0.2e-3)
    assert c.shear == pytest.approx(math.sqrt(1.3**2 - 1.1**2) * 1e-3)
    with pytest.raises(InputError) as err:
        ContactRange.of(1.4e-3, 0.65e-3)
    assert err.value.field == "sphere_contact_radius"


def test_study_target_breaks_where_edem_loses_the_contact() -> None:
    """The default straw: the ring tube's failure loads at the end of the bonds' contact,
    40x (bending) and 15x (shear) below the stress-only reading of the table."""
    a_b = math.pi * 0.605e-3**2
    sum_i = 15 * a_b * 0.605e-3**2 / 4 + a_b * 15 * 2.75e-3**2 / 2
    slip = math.sqrt(1.3**2 - 1.1**2) * 1e-3
    edem, stress = study_target(PARAMS), study_target(PARAMS, contact_range=False)
    assert edem.failure_moment == pytest.approx(7.6e8 * sum_i * 0.2e-3 / 2.75e-3)
    assert edem.shear_failure_force == pytest.approx(15 * 6.8e8 * a_b * slip)
    assert edem.tensile_failure_force == pytest.approx(15 * 7.6e8 * a_b * 0.2e-3)
    assert stress.failure_moment == pytest.approx(study_ring_tube(PARAMS).properties()
                                                  .failure_moment)
    assert 35 < stress.failure_moment / edem.failure_moment < 45
    assert 10 < stress.shear_failure_force / edem.shear_failure_force < 20
    for name in ("mass", "axial_stiffness", "bending_stiffness", "torsional_stiffness"):
        assert getattr(edem, name) == getattr(stress, name), name
    # in the study's 60 mm three-point bend: F = 4 M_f / l, deflection F l^3 / (48 EI)
    force = 4 * edem.failure_moment / 0.06
    assert 0.2 < force < 0.3
    assert force * 0.06**3 / (48 * edem.bending_stiffness) < 0.03  # vs 0.8 m stress-only


def test_the_contact_range_factor_is_the_break_strength_and_nothing_else() -> None:
    """bond_contact_range_factor scales the straw's three failure loads (the contact range
    governs them) and leaves its stiffness and mass; bond_normal_strength does not reach
    them (the stress criterion is ~40x higher)."""
    base = study_target(PARAMS)
    weak = study_target(PARAMS.model_copy(update={"bond_contact_range_factor": 0.75}))
    for name in ("failure_moment", "shear_failure_force", "tensile_failure_force"):
        assert getattr(weak, name) == pytest.approx(0.75 * getattr(base, name)), name
    for name in ("mass", "axial_stiffness", "bending_stiffness", "torsional_stiffness"):
        assert getattr(weak, name) == getattr(base, name), name
    assert study_target(PARAMS.model_copy(update={"bond_normal_strength": 0.5 * 7.7e6})) \
        == base
    with pytest.raises(InputError) as err:
        ContactRange.of(1.1e-3, 0.65e-3).scaled(0.0)
    assert err.value.field == "bond_contact_range_factor"


def test_coarse_graining_keeps_the_strain_at_break() -> None:
    """Stretch at tensile break per bond length, sigma / (kn L), is a property of the straw:
    the 3.3 mm smoke chain breaks at the same strain as the study-size chain."""
    for contact_range in (True, False):
        fine = study_chain(PARAMS, contact_range)
        coarse = coarse_grain(fine, 3.3e-3)

        def strain(c: StrawChain) -> float:
            return c.bond.normal_strength / (c.bond.normal_stiffness * c.spacing)

        assert strain(coarse) == pytest.approx(strain(fine), rel=1e-12)
    # default straw: ~0.26 (stress-only reading: ~11, eleven times its own length)
    assert 0.2 < strain(coarse_grain(study_chain(PARAMS), 3.3e-3)) < 0.3


def test_brazier_moment_by_hand() -> None:
    # Brazier (1927): M = (2 sqrt2 / 9) pi E r t^2 / sqrt(1 - nu^2), mean radius r, wall t
    section = TubeSection(6.6e-3, 5.5e-3)
    e = 2.0e6
    ei = e * section.second_moment
    r, t = (6.6e-3 + 5.5e-3) / 4, 0.55e-3
    assert brazier_moment(section, ei, 0.4) == pytest.approx(
        0.31427 * math.pi * e * r * t**2 / math.sqrt(1 - 0.16), rel=1e-4)
    with pytest.raises(InputError) as err:
        brazier_moment(section, ei, 0.5)
    assert err.value.field == "straw_poisson_ratio"


KINKED = DemParameters(straw_kink_factor=1.0)


def test_kinking_straw_kinks_below_its_failure_moment_and_tears_where_the_ring_tube_breaks(
) -> None:
    assert study_target(PARAMS).kink is None  # the study's straw does not kink
    target = study_target(KINKED)
    kink = target.kink
    assert kink is not None
    ring = study_ring_tube(PARAMS)
    assert kink.moment == pytest.approx(brazier_moment(
        TubeSection(6.6e-3, 5.5e-3), target.bending_stiffness, 0.4))
    assert 0.2 < kink.moment / target.failure_moment < 0.4  # 0.31
    assert target.peak_moment == kink.moment
    # elastic rotation of one ring pitch at the kink, plus the hinge's, is the pitch's
    # rotation at failure, M_f L / EI (= d_n / Rc with the contact range)
    pitch_rotation = target.failure_moment * ring.spacing / target.bending_stiffness
    assert pitch_rotation == pytest.approx(0.2e-3 / ring.centre_radius, rel=1e-9)
    assert kink.moment * ring.spacing / target.bending_stiffness + kink.rotation == \
        pytest.approx(pitch_rotation)
    # twice the factor, twice the moment; factor 0: no kink
    double = DemParameters(straw_kink_factor=2.0)
    doubled = study_kink(double, target, ring.spacing)
    assert doubled is not None and doubled.moment == pytest.approx(2 * kink.moment)
    assert study_target(DemParameters(straw_kink_factor=0.0)).kink is None
    # a kink at or above the failure moment is no kink
    assert study_kink(DemParameters(straw_kink_factor=5.0), target, ring.spacing) is None


def test_kink_is_carried_by_the_bond_and_kept_by_coarse_graining() -> None:
    fine = study_chain(KINKED)
    assert fine.bond.kink is not None and fine.bond.kink == study_target(KINKED).kink
    assert fine.properties().kink == fine.bond.kink
    coarse = coarse_grain(fine, 3.3e-3)
    assert coarse.bond.kink == fine.bond.kink  # a property of the straw, not the spheres
    assert coarse.properties().peak_moment == fine.properties().peak_moment
    with pytest.raises(InputError) as err:
        Kink(moment=1e-3, rotation=0.0)
    assert err.value.field == "kink_rotation"


def test_a_softening_kink_reaches_the_bond_line_and_a_plateau_writes_nothing_new() -> None:
    soft = study_target(DemParameters(straw_kink_factor=1.0, straw_kink_residual=0.4)).kink
    plateau = study_target(KINKED).kink
    assert soft is not None and plateau is not None
    assert soft.residual == 0.4 and plateau.residual == 1.0
    assert (soft.moment, soft.rotation) == (plateau.moment, plateau.rotation)
    chain = study_chain(DemParameters(straw_kink_factor=1.0, straw_kink_residual=0.4))
    line = bond_coeff(chain.bond, 0.1)
    assert line.endswith(f"kink {g(soft.moment)} {g(soft.rotation)} kink_residual 0.4")
    assert "kink_residual" not in bond_coeff(study_chain(KINKED).bond, 0.1)
    with pytest.raises(InputError) as err:
        Kink(moment=1e-3, rotation=0.05, residual=1.5)
    assert err.value.field == "kink_residual"
    with pytest.raises(ValidationError):
        DemParameters(straw_kink_residual=-0.1)


def test_a_chain_refuses_a_kink_that_softens_faster_than_its_bonds_unload() -> None:
    # kn J/2 = EI / L: the study's 1.1 mm bonds carry a residual of 0.3, coarse 6.7 mm ones
    # need at least 1 - (kn J/2) THETA / M_k, and say so
    fine = study_chain(DemParameters(straw_kink_factor=1.0, straw_kink_residual=0.3))
    kink = fine.bond.kink
    assert kink is not None and kink.moment * 0.7 / kink.rotation < fine.bond.bending_spring
    with pytest.raises(InputError) as err:
        coarse_grain(fine, 3.3e-3)
    assert err.value.field == "straw_kink_residual"
    coarse_spring = coarse_grain(study_chain(KINKED), 3.3e-3).bond.bending_spring
    least = 1.0 - coarse_spring * kink.rotation / kink.moment
    assert err.value.hint is not None and f"{least:.3g}" in err.value.hint
    coarse_grain(study_chain(DemParameters(straw_kink_factor=1.0,
                                           straw_kink_residual=least + 0.01)), 3.3e-3)


def test_the_kinking_example_params_file_makes_the_straw_kink() -> None:
    from pathlib import Path

    from solver.dem.materials import load_parameters

    path = Path(__file__).resolve().parents[2] / "examples" / "kinking_straw.yaml"
    assert study_target(load_parameters(path)).kink == study_target(KINKED).kink
