"""A straw as a chain of bonded spheres that is mechanically the hollow tube it stands for.

The chain is only worth simulating if it bends, stretches, twists, weighs and breaks like the
straw. A parallel bond of radius R_B and length L with stiffness per area kn behaves like a
short solid rod of modulus kn L (axial spring kn A_b over length L), so a chain of them has
EA = kn A_b L and EI = kn I_b L. Matching both EA and EI of the tube fixes I_b / A_b, hence
R_B = 2 sqrt(EI / EA), independently of the sphere size; that is what lets coarse and
study-size chains describe the same straw (solver/dem/coarse_grain.py). The derivation and
the study's figures are in docs/straw-model.md.

Everything here is SI (m, kg, N, Pa). The study's table (millimetres) enters only through
:class:`solver.dem.materials.DemParameters` and its ``*_m`` properties.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from solver.dem.materials import DemParameters
from solver.errors import InputError


def _require_positive(value: float, field: str, what: str) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise InputError(f"{what} must be a positive number, got {value!r}", field=field)


@dataclass(frozen=True)
class TubeSection:
    """Cross-section of a hollow straw (m); ``inner_diameter=0`` is a solid rod."""

    outer_diameter: float
    inner_diameter: float

    def __post_init__(self) -> None:
        _require_positive(self.outer_diameter, "straw_outer_diameter", "outer diameter")
        if not (math.isfinite(self.inner_diameter) and self.inner_diameter >= 0.0):
            raise InputError(f"inner diameter must be >= 0, got {self.inner_diameter!r}",
                             field="straw_inner_diameter")
        if self.inner_diameter >= self.outer_diameter:
            raise InputError(
                f"inner diameter {self.inner_diameter:g} m must be smaller than the outer "
                f"diameter {self.outer_diameter:g} m", field="straw_inner_diameter")

    @property
    def area(self) -> float:
        """A_t = pi/4 (Do^2 - Di^2), m^2."""
        return math.pi / 4.0 * (self.outer_diameter**2 - self.inner_diameter**2)

    @property
    def second_moment(self) -> float:
        """I_t = pi/64 (Do^4 - Di^4), m^4 (bending about a diameter)."""
        return math.pi / 64.0 * (self.outer_diameter**4 - self.inner_diameter**4)

    @property
    def polar_moment(self) -> float:
        """J_t = 2 I_t, m^4 (torsion of a circular tube)."""
        return 2.0 * self.second_moment

    @property
    def radius_of_gyration(self) -> float:
        """sqrt(I_t / A_t) = sqrt(Do^2 + Di^2) / 4, m."""
        return math.sqrt(self.second_moment / self.area)

    @property
    def section_modulus(self) -> float:
        """I_t / (Do/2), m^3: bending moment per outer-fibre stress."""
        return self.second_moment / (self.outer_diameter / 2.0)


@dataclass(frozen=True)
class Kink:
    """Where a hollow straw stops bending elastically, and where its kinked wall tears.

    A tube in bending ovalises (Brazier 1927): the flattening section loses stiffness until,
    at the moment ``moment``, it kinks, far below the moment its wall's strength would
    carry. A chain of spheres keeps its "section" round, so our bond carries the kink
    itself: its bending moment is capped at ``moment`` and the rotation beyond it
    accumulates at that bond (a hinge) until, after ``rotation``, the wall tears (bond_style
    parallel ``kink M THETA``; break mode ``kink``). Both are properties of the straw, not
    of the spheres: coarse-graining keeps them.

    A real kink softens: the flattened section carries less the further it folds. With
    ``residual`` below 1 the cap falls linearly with the hinge's rotation, to ``residual``
    x ``moment`` when the wall tears (``kink_residual``); 1 keeps the plateau.
    """

    moment: float  # M_k, N m
    rotation: float  # hinge rotation past M_k at which the kinked wall tears, rad
    residual: float = 1.0  # moment carried at the tear / M_k

    def __post_init__(self) -> None:
        _require_positive(self.moment, "kink_moment", "kink moment")
        _require_positive(self.rotation, "kink_rotation", "kink rotation")
        if not 0.0 <= self.residual <= 1.0:
            raise InputError(f"kink residual must be in [0, 1], got {self.residual:g}",
                             field="kink_residual",
                             hint="the share of the kink moment the hinge carries when it "
                             "tears: 1 for a plateau, less for a softening kink")


def brazier_moment(section: TubeSection, bending_stiffness: float, poisson: float) -> float:
    """Brazier's limit moment of an elastic tube, M_k = (2 sqrt2 / 9) pi E r t^2 / sqrt(1 - nu^2)
    (mean radius r, wall t), with E = EI / I_t: the modulus of the tube of this EI."""
    _require_positive(bending_stiffness, "bending_stiffness", "bending stiffness")
    if not -1.0 < poisson < 0.5:
        raise InputError(f"Poisson ratio must lie in (-1, 0.5), got {poisson!r}",
                         field="straw_poisson_ratio")
    wall = (section.outer_diameter - section.inner_diameter) / 2.0
    mean_radius = (section.outer_diameter + section.inner_diameter) / 4.0
    modulus = bending_stiffness / section.second_moment
    return (2.0 * math.sqrt(2.0) / 9.0 * math.pi * modulus * mean_radius * wall**2
            / math.sqrt(1.0 - poisson**2))


@dataclass(frozen=True)
class StrawProperties:
    """What a straw model must reproduce, whatever it is made of (SI units)."""

    length: float  # m
    mass: float  # kg
    axial_stiffness: float  # EA, N
    bending_stiffness: float  # EI, N m^2
    torsional_stiffness: float  # GJ, N m^2
    failure_moment: float  # pure-bending moment at first failure, N m
    tensile_failure_force: float  # pure-tension force at failure, N
    shear_failure_force: float  # transverse shear force at failure, N
    kink: Kink | None = None  # None: bends elastically up to failure_moment

    @property
    def governing_kink(self) -> Kink | None:
        """The kink, if the straw kinks before it fails in bending (else it never shows)."""
        if self.kink is not None and self.kink.moment < self.failure_moment:
            return self.kink
        return None

    @property
    def peak_moment(self) -> float:
        """The largest bending moment the straw carries: its kink's, if it kinks first."""
        kink = self.governing_kink
        return self.failure_moment if kink is None else kink.moment

    def relative_differences(self, other: StrawProperties) -> dict[str, float]:
        """(other - self) / self for every numeric property, to say how far a model is off
        (the kink's moment and rotation as ``kink_moment`` and ``kink_rotation``)."""
        out: dict[str, float] = {}
        for name in self.__dataclass_fields__:
            if name == "kink":
                continue
            mine, theirs = getattr(self, name), getattr(other, name)
            out[name] = (theirs - mine) / mine
        if self.kink is not None and other.kink is not None:
            out["kink_moment"] = other.kink.moment / self.kink.moment - 1.0
            out["kink_rotation"] = other.kink.rotation / self.kink.rotation - 1.0
        return out


def tube_properties(
    section: TubeSection,
    length: float,
    density: float,
    youngs_modulus: float,
    shear_modulus: float,
    tensile_strength: float,
    shear_strength: float,
) -> StrawProperties:
    """Euler-Bernoulli tube of a homogeneous wall: the target a chain is built to match."""
    for value, field in ((length, "straw_model_length"), (density, "straw_density"),
                         (youngs_modulus, "youngs_modulus"), (shear_modulus, "shear_modulus"),
                         (tensile_strength, "tensile_strength"),
                         (shear_strength, "shear_strength")):
        _require_positive(value, field, field.replace("_", " "))
    return StrawProperties(
        length=length,
        mass=density * section.area * length,
        axial_stiffness=youngs_modulus * section.area,
        bending_stiffness=youngs_modulus * section.second_moment,
        torsional_stiffness=shear_modulus * section.polar_moment,
        failure_moment=tensile_strength * section.section_modulus,
        tensile_failure_force=tensile_strength * section.area,
        shear_failure_force=shear_strength * section.area,
    )


@dataclass(frozen=True)
class BondParameters:
    """One parallel bond (Potyondy and Cundall 2004, as the study writes it), SI units."""

    radius: float  # R_B, m
    normal_stiffness: float  # kn, N/m^3
    tangential_stiffness: float  # kt, N/m^3
    normal_strength: float  # sigma_max, Pa
    tangential_strength: float  # tau_max, Pa
    kink: Kink | None = None  # the straw's kink, carried by every bond of the chain

    def __post_init__(self) -> None:
        _require_positive(self.radius, "bond_radius", "bond radius")
        _require_positive(self.normal_stiffness, "bond_normal_stiffness_per_area", "kn")
        _require_positive(self.tangential_stiffness, "bond_tangential_stiffness_per_area", "kt")
        _require_positive(self.normal_strength, "bond_normal_strength", "sigma_max")
        _require_positive(self.tangential_strength, "bond_tangential_strength", "tau_max")
        self._check_kink_softening()

    def _check_kink_softening(self) -> None:
        """A softening kink must soften slower than its bond unloads elastically.

        Why: the bond's rotation is its elastic part plus the hinge's. Where the cap falls
        faster with the hinge's rotation than kn J/2 gives back (M_k (1 - RHO) / THETA >=
        kn J/2) the softening branch has no equilibrium, and the bond tears the moment it
        kinks (the native code does so). kn J/2 = EI / L falls as the spheres grow, so a
        coarse chain allows less softening than the study's: refuse rather than silently
        turn a softening straw brittle."""
        kink = self.kink
        if kink is None or kink.residual == 1.0:
            return
        slope = kink.moment * (1.0 - kink.residual) / kink.rotation
        if slope >= self.bending_spring:
            least = 1.0 - self.bending_spring * kink.rotation / kink.moment
            raise InputError(
                f"a kink residual of {kink.residual:g} softens faster ({slope:.3g} N m/rad) "
                f"than a bond of this chain unloads ({self.bending_spring:.3g} N m/rad): "
                "the kink would tear as it forms", field="straw_kink_residual",
                hint=f"at least {least:.3g} at this sphere size, or smaller spheres")

    @property
    def area(self) -> float:
        """A = pi R_B^2, m^2."""
        return math.pi * self.radius**2

    @property
    def second_moment(self) -> float:
        """I_b = pi R_B^4 / 4 = J/2, m^4 (the study's bending increment uses kn J/2)."""
        return math.pi * self.radius**4 / 4.0

    @property
    def polar_moment(self) -> float:
        """J = pi R_B^4 / 2, m^4."""
        return math.pi * self.radius**4 / 2.0

    @property
    def axial_spring(self) -> float:
        """kn A, N/m: force per unit stretch of one bond."""
        return self.normal_stiffness * self.area

    @property
    def shear_spring(self) -> float:
        """kt A, N/m: force per unit transverse displacement of one bond."""
        return self.tangential_stiffness * self.area

    @property
    def bending_spring(self) -> float:
        """kn J/2, N m/rad: moment per unit relative rotation about a transverse axis."""
        return self.normal_stiffness * self.second_moment

    @property
    def twisting_spring(self) -> float:
        """kt J, N m/rad: moment per unit relative rotation about the bond axis."""
        return self.tangential_stiffness * self.polar_moment

    @property
    def failure_moment(self) -> float:
        """Pure bending breaks when sigma_max = 2 M R_B / J, i.e. M_f = sigma_max I_b / R_B."""
        return self.normal_strength * self.second_moment / self.radius

    @property
    def failure_twist_moment(self) -> float:
        """Pure twist breaks when tau_max = 2 M_n R_B / J (the study's criterion as written)."""
        return self.tangential_strength * self.polar_moment / (2.0 * self.radius)


def bond_for(target: StrawProperties, spacing: float) -> BondParameters:
    """The inverse mapping: a bond that gives a chain of this spacing the target's EA, EI, GJ,
    failure moment and shear failure force.

    EA = kn A L and EI = kn I_b L together fix R_B = 2 sqrt(EI/EA); then kn = EA/(A L),
    kt = GJ/(J L), sigma_max = M_f R_B / I_b, tau_max = F_s / A. The tensile failure force
    sigma_max A = 4 M_f / R_B is then implied, not chosen (one strength, two failure modes).
    """
    _require_positive(spacing, "spacing", "bond spacing")
    radius = 2.0 * math.sqrt(target.bending_stiffness / target.axial_stiffness)
    area = math.pi * radius**2
    second = math.pi * radius**4 / 4.0
    return BondParameters(
        radius=radius,
        normal_stiffness=target.axial_stiffness / (area * spacing),
        tangential_stiffness=target.torsional_stiffness / (2.0 * second * spacing),
        normal_strength=target.failure_moment * radius / second,
        tangential_strength=target.shear_failure_force / area,
        kink=target.kink,
    )


@dataclass(frozen=True)
class StrawChain:
    """A straight chain of equal spheres joined by identical bonds to their neighbours.

    ``contact_radius`` is the one radius LIGGGHTS knows: it detects contacts and, with the
    density the deck sets, gives the sphere's mass, so :meth:`density` is quoted for it.
    """

    sphere_count: int
    spacing: float  # L, bond length at formation, m
    geometric_radius: float  # m
    contact_radius: float  # m
    sphere_mass: float  # kg
    bond: BondParameters

    def __post_init__(self) -> None:
        if self.sphere_count < 2:
            raise InputError(f"a chain needs at least 2 spheres, got {self.sphere_count}",
                             field="sphere_count")
        _require_positive(self.spacing, "spacing", "sphere spacing")
        _require_positive(self.geometric_radius, "sphere_geometric_radius", "geometric radius")
        _require_positive(self.sphere_mass, "sphere_mass", "sphere mass")
        if not self.contact_radius >= self.geometric_radius:
            raise InputError(
                f"contact radius {self.contact_radius:g} m is smaller than the geometric "
                f"radius {self.geometric_radius:g} m", field="sphere_contact_radius")

    @property
    def length(self) -> float:
        """N L: each sphere stands for one spacing of straw."""
        return self.sphere_count * self.spacing

    @property
    def mass(self) -> float:
        return self.sphere_count * self.sphere_mass

    @property
    def bond_count(self) -> int:
        return self.sphere_count - 1

    @property
    def sphere_inertia(self) -> float:
        """2/5 m r^2 about a diameter, kg m^2, for the radius the engine uses."""
        return 0.4 * self.sphere_mass * self.contact_radius**2

    @property
    def rest_overlap(self) -> float:
        """2 r_contact - L, m: bonded neighbours overlap this much at rest. The deck must
        exclude bonded pairs from the granular contact, or they push apart from step one."""
        return 2.0 * self.contact_radius - self.spacing

    def density(self, radius: float | None = None) -> float:
        """Particle density, kg/m^3, that gives each sphere its mass at ``radius``
        (default: the contact radius, the one LIGGGHTS uses for mass)."""
        r = self.contact_radius if radius is None else radius
        _require_positive(r, "radius", "radius")
        return self.sphere_mass / (4.0 / 3.0 * math.pi * r**3)

    def positions(
        self, start: ArrayLike = (0.0, 0.0, 0.0), direction: ArrayLike = (1.0, 0.0, 0.0)
    ) -> NDArray[np.float64]:
        """Sphere centres (N x 3, m) from ``start`` along ``direction`` (any orientation).

        Centre i sits at start + (i + 1/2) L d, so the chain occupies exactly [0, N L].
        """
        origin = np.asarray(start, dtype=float).reshape(3)
        axis = np.asarray(direction, dtype=float).reshape(3)
        norm = float(np.linalg.norm(axis))
        if not (math.isfinite(norm) and norm > 0.0):
            raise InputError("the straw direction must be a non-zero vector", field="direction")
        steps = (np.arange(self.sphere_count, dtype=float) + 0.5) * self.spacing
        return origin + steps[:, None] * (axis / norm)[None, :]

    def bond_pairs(self) -> list[tuple[int, int]]:
        """Zero-based (i, i+1) pairs, one bond each."""
        return [(i, i + 1) for i in range(self.bond_count)]

    def properties(self) -> StrawProperties:
        """The forward mapping: what this chain is, as a beam."""
        b, L = self.bond, self.spacing
        return StrawProperties(
            length=self.length,
            mass=self.mass,
            axial_stiffness=b.normal_stiffness * b.area * L,
            bending_stiffness=b.normal_stiffness * b.second_moment * L,
            torsional_stiffness=b.tangential_stiffness * b.polar_moment * L,
            failure_moment=b.failure_moment,
            tensile_failure_force=b.normal_strength * b.area,
            shear_failure_force=b.tangential_strength * b.area,
            kink=b.kink,
        )


def sphere_count_for(length: float, geometric_radius: float) -> int:
    """Touching geometric spheres fill the length: N = round(length / 2r), at least 2."""
    _require_positive(length, "straw_model_length", "straw length")
    _require_positive(geometric_radius, "sphere_geometric_radius", "geometric radius")
    return max(2, round(length / (2.0 * geometric_radius)))


def build_chain(
    target: StrawProperties, geometric_radius: float, contact_radius: float | None = None
) -> StrawChain:
    """A chain of spheres of this size that has the target's mass, EA, EI, GJ and strengths.

    The spacing is length / N (not exactly 2r when 2r does not divide the length) so the
    chain is exactly as long as the straw; the bond is :func:`bond_for` that spacing.
    """
    contact = geometric_radius if contact_radius is None else contact_radius
    count = sphere_count_for(target.length, geometric_radius)
    spacing = target.length / count
    return StrawChain(
        sphere_count=count,
        spacing=spacing,
        geometric_radius=geometric_radius,
        contact_radius=contact,
        sphere_mass=target.mass / count,
        bond=bond_for(target, spacing),
    )


def study_bond(params: DemParameters) -> BondParameters:
    """The study's bond as its table gives it (R_B = disk scale x geometric radius)."""
    return BondParameters(
        radius=params.bond_radius_m,
        normal_stiffness=params.bond_normal_stiffness_per_area,
        tangential_stiffness=params.bond_tangential_stiffness_per_area,
        normal_strength=params.bond_normal_strength,
        tangential_strength=params.bond_tangential_strength,
    )


def study_section(params: DemParameters) -> TubeSection:
    return TubeSection(params.outer_diameter_m, params.inner_diameter_m)


def study_single_chain(params: DemParameters) -> StrawChain:
    """What the study's numbers mean if its straw were one line of spheres (it cannot have
    been: see docs/straw-model.md). Spheres touch (L = 2 r_geo) and carry the table's density."""
    r = params.geometric_radius_m
    count = sphere_count_for(params.length_m, r)
    return StrawChain(
        sphere_count=count,
        spacing=2.0 * r,
        geometric_radius=r,
        contact_radius=params.contact_radius_m,
        sphere_mass=params.straw_density * 4.0 / 3.0 * math.pi * r**3,
        bond=study_bond(params),
    )


@dataclass(frozen=True)
class RingTube:
    """The study's straw as it most likely was: rings of touching spheres filling the wall,
    ring after ring along the axis, one axial bond per sphere between neighbouring rings.
    Only the axial bonds carry EA, EI and GJ; ring (hoop) bonds are ignored here."""

    rings: int
    spheres_per_ring: int
    centre_radius: float  # radius of the circle through sphere centres, m
    spacing: float  # ring pitch = axial bond length, m
    sphere_mass: float  # kg
    bond: BondParameters

    def properties(self) -> StrawProperties:
        """Axial bonds in parallel: EA = kn L n A, EI = kn L (n I_b + A sum y_i^2), with
        sum y_i^2 = n Rc^2 / 2; first failure at the outermost bond (y = Rc), whose stress
        is kn L kappa (Rc + R_B) (its axial force plus its own bending moment)."""
        b, n, L, rc = self.bond, self.spheres_per_ring, self.spacing, self.centre_radius
        bending_sum = n * b.second_moment + b.area * n * rc**2 / 2.0
        return StrawProperties(
            length=self.rings * L,
            mass=self.rings * n * self.sphere_mass,
            axial_stiffness=b.normal_stiffness * L * n * b.area,
            bending_stiffness=b.normal_stiffness * L * bending_sum,
            torsional_stiffness=b.tangential_stiffness * L * (n * b.polar_moment
                                                             + b.area * n * rc**2),
            failure_moment=b.normal_strength * bending_sum / (rc + b.radius),
            tensile_failure_force=n * b.normal_strength * b.area,
            shear_failure_force=n * b.tangential_strength * b.area,
        )


def study_ring_tube(params: DemParameters, spheres_per_ring: int | None = None) -> RingTube:
    """The ring-tube reading of the study: spheres of the wall's thickness on the circle
    Do - 2 r_geo (= the table's 5.5 mm 'inner diameter'), as many as fit without overlap."""
    r = params.geometric_radius_m
    if 2.0 * params.sphere_geometric_radius > params.straw_wall_thickness * (1.0 + 1e-9):
        raise InputError(
            f"a sphere of diameter {2 * params.sphere_geometric_radius:g} mm is larger than "
            f"the wall ({params.straw_wall_thickness:g} mm)", field="sphere_geometric_radius",
            hint="a ring tube needs spheres no thicker than the wall; use a chain instead")
    centre = params.outer_diameter_m / 2.0 - r
    fit = math.floor(math.pi / math.asin(min(1.0, r / centre)))  # chord 2 Rc sin(pi/n) >= 2r
    count = fit if spheres_per_ring is None else spheres_per_ring
    if count < 3:
        raise InputError(f"a ring needs at least 3 spheres, got {count}",
                         field="spheres_per_ring")
    return RingTube(
        rings=sphere_count_for(params.length_m, r),
        spheres_per_ring=count,
        centre_radius=centre,
        spacing=2.0 * r,
        sphere_mass=params.straw_density * 4.0 / 3.0 * math.pi * r**3,
        bond=study_bond(params),
    )


@dataclass(frozen=True)
class ContactRange:
    """How far a bonded pair of the study's spheres may move apart before EDEM loses the bond.

    EDEM Bonding V2 keeps a bond as part of its pair's contact, and a contact exists only
    while the two contact spheres (r_c, larger than the physical radius "since the bonds can
    act when the particles are no longer physically in contact") overlap. So besides the
    stress criterion a bond is gone once the centres are more than r_c1 + r_c2 apart: for the
    study's 0.65 mm contact radius on a 1.1 mm pitch, after 0.2 mm of stretch (18 % strain)
    or 0.69 mm of sideways slip. With the study's stiffnesses that happens at
    kn 0.2 mm = 0.15 MPa and kt 0.69 mm = 0.47 MPa, long before the 7.7 / 7.2 MPa of its
    table (which need ~1 cm of stretch per 1.1 mm bond, or 17 rad of bend): in the study's
    own EDEM runs the contact range, not the critical stress, is what broke the straw.
    """

    normal: float  # stretch of the centre distance at which the contact is lost, m
    shear: float  # sideways slip of one centre past the other at which it is lost, m

    @classmethod
    def of(cls, spacing: float, contact_radius: float) -> ContactRange:
        reach = 2.0 * contact_radius
        if not reach > spacing:
            raise InputError(
                f"contact spheres of radius {contact_radius:g} m do not overlap at the "
                f"sphere pitch {spacing:g} m, so no bond could form",
                field="sphere_contact_radius")
        return cls(normal=reach - spacing, shear=math.sqrt(reach**2 - spacing**2))

    def scaled(self, factor: float) -> ContactRange:
        """The bond lost after ``factor`` x this stretch and slip
        (``bond_contact_range_factor``): the one knob of the break strength where the
        contact range, not the critical stress, breaks the straw (the study's table)."""
        _require_positive(factor, "bond_contact_range_factor", "contact range factor")
        return ContactRange(normal=self.normal * factor, shear=self.shear * factor)


def ring_tube_contact_limited(ring: RingTube, contact: ContactRange) -> StrawProperties:
    """The ring tube's failure loads when a bond is also lost at the end of its contact.

    Tension: every axial bond stretches by the same amount, F = n kn A d_n. Shear: every
    bond slips by the same amount, F = n kt A d_s. Bending: the outermost bond's centres
    (y = Rc) separate by kappa Rc L, so the tube lets go at kappa = d_n / (Rc L), i.e.
    M = EI kappa = kn S d_n / Rc with S = n I_b + A n Rc^2/2 (the bond's own rotation does
    not move the centres apart). Each is the smaller of this and the stress criterion.
    """
    stress = ring.properties()
    b, n, rc = ring.bond, ring.spheres_per_ring, ring.centre_radius
    bending_sum = n * b.second_moment + b.area * n * rc**2 / 2.0
    return replace(
        stress,
        failure_moment=min(stress.failure_moment,
                           b.normal_stiffness * bending_sum * contact.normal / rc),
        tensile_failure_force=min(stress.tensile_failure_force,
                                  n * b.normal_stiffness * b.area * contact.normal),
        shear_failure_force=min(stress.shear_failure_force,
                                n * b.tangential_stiffness * b.area * contact.shear),
    )


def study_kink(params: DemParameters, ring: StrawProperties, pitch: float) -> Kink | None:
    """The study straw's kink: ``straw_kink_factor`` x Brazier's moment of the table's tube
    (the section the chain's mass stands for) at the modulus of the ring tube's EI.

    It tears where the ring tube would have broken: one ring pitch L of it fails at the
    rotation M_f L / EI (with the contact range, the outermost wall bond's centres part by
    d_n), so the hinge tears after (M_f - M_k) L / EI past the kink, unless
    ``straw_kink_tear_rotation`` gives that rotation (a measured fold angle). None if the
    factor is 0 or the straw would fail before it kinks.
    """
    if params.straw_kink_factor == 0.0:
        return None
    moment = params.straw_kink_factor * brazier_moment(
        study_section(params), ring.bending_stiffness, params.straw_poisson_ratio)
    if moment >= ring.failure_moment:
        return None
    rotation = (params.straw_kink_tear_rotation
                or (ring.failure_moment - moment) * pitch / ring.bending_stiffness)
    return Kink(moment=moment, rotation=rotation, residual=params.straw_kink_residual)


def study_target(params: DemParameters, contact_range: bool = True) -> StrawProperties:
    """The straw our chains reproduce by default: stiffness and strength of the study's
    ring tube as EDEM ran it (stress criterion and loss of contact, :class:`ContactRange`),
    mass of the tube in its table (rho A_t L, the tube the chain stands for), and, if
    ``straw_kink_factor`` > 0, the kink a hollow stem has before either (:func:`study_kink`;
    docs/straw-model.md section 7).

    ``contact_range=False`` is the stress-only reading of the table (failure loads ~40x and
    15x higher): a straw that stretches ~11x its length before breaking, which blade
    impacts cannot break (docs/straw-model.md section 3). Kept for comparison, not a model.
    """
    tube = study_ring_tube(params)
    ring = (ring_tube_contact_limited(tube, ContactRange.of(
        tube.spacing, params.contact_radius_m).scaled(params.bond_contact_range_factor))
            if contact_range else tube.properties())
    tube_mass = params.straw_density * study_section(params).area * params.length_m
    return StrawProperties(
        kink=study_kink(params, ring, tube.spacing),
        length=params.length_m,
        mass=tube_mass,
        axial_stiffness=ring.axial_stiffness,
        bending_stiffness=ring.bending_stiffness,
        torsional_stiffness=ring.torsional_stiffness,
        failure_moment=ring.failure_moment,
        tensile_failure_force=ring.tensile_failure_force,
        shear_failure_force=ring.shear_failure_force,
    )


def study_chain(params: DemParameters, contact_range: bool = True) -> StrawChain:
    """The default straw of our decks: the study's sphere size, the study's straw."""
    return build_chain(study_target(params, contact_range), params.geometric_radius_m,
                       params.contact_radius_m)
