"""Deck pieces every virtual test shares: header, materials, contact and bond, data file.

Conventions are the device model's (solver/dem/model/deck.py) and docs/liggghts-build.md:
``newton off on`` (granular history off, our bond history on), bonded neighbours excluded
from the contact (``exclude molecule all``: they overlap at rest), two atom types (1 straw,
2 steel of the fixtures). Only numbers we computed enter a deck, printed by :func:`g`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from solver.dem.adhesion import cohesion_energy_density
from solver.dem.deckfmt import bond_coeff, g
from solver.dem.materials import DemParameters, effective_modulus
from solver.dem.straw import StrawChain

DATA_FILE = "straw.data"
BREAKS_FILE = "bond_breaks.txt"
GRAVITY = 9.81
BOND_DAMPING = 0.1
"""Fraction of critical bond damping, as the device presets use."""
CONTACT_MODEL = "hertz tangential history"
STEEL_TYPE = 2
ROLLER_TYPE = 3


@dataclass(frozen=True)
class Box:
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


CHAIN_BLOCK_SPHERES = 5
"""A piece of this many spheres has four bonds in a row: one block of the bond style's."""


def header(box_file: str, dt: float, skin: float, *, piece_spheres: int) -> list[str]:
    """The deck's settings up to the data file. Pieces long enough for the bond style's
    four-bond blocks (``piece_spheres`` >= 5) turn LIGGGHTS' spatial sort of atoms off:
    each piece's spheres then stay in the order they were read, and a block loads its
    atoms a..a+4 as whole rows (docs/liggghts-build.md, "The four-bond blocks"). Shorter
    pieces (the repose heap's) keep the default sort, which changes nothing for them."""
    sort = " sort 0 0.0" if piece_spheres >= CHAIN_BLOCK_SPHERES else ""
    return [
        "units           si",
        # LIGGGHTS refuses E outside 5 MPa..1 GPa unless told: straw 2.8 MPa, steel 205 GPa
        "soft_particles  yes",
        "hard_particles  yes",
        "atom_style      hybrid granular bond",
        f"atom_modify     map array{sort}",
        "boundary        f f f",
        "newton          off on",
        "communicate     single vel yes",
        f"read_data       {box_file}",
        f"neighbor        {g(skin)} bin",
        "neigh_modify    delay 0 exclude molecule all",
        f"timestep        {g(dt)}",
    ]


def cohesion_density(params: DemParameters, chain: StrawChain, surface_energy: float) -> float:
    """sjkr2 k whose pull-off is the JKR 1.5 pi gamma R* at this chain's contact radius."""
    e_s, nu_s = params.straw_youngs_modulus, params.straw_poisson_ratio
    rc = chain.contact_radius
    return cohesion_energy_density(surface_energy, rc, rc,
                                   effective_modulus(e_s, nu_s, e_s, nu_s), "sjkr2")


def contact(params: DemParameters, chain: StrawChain, *, cohesion: float = 0.0,
            breaks_file: str = BREAKS_FILE) -> list[str]:
    """Materials (straw, steel), pair style, bond style and coefficients."""
    p = params
    e = (p.straw_youngs_modulus, p.blade_youngs_modulus, p.blade_youngs_modulus)
    nu = (p.straw_poisson_ratio, p.blade_poisson_ratio, p.blade_poisson_ratio)
    sb_e = p.restitution_straw_blade
    cor = _table(p.restitution_straw_straw, sb_e, sb_e, 0.5)
    mu = _table(p.static_friction_straw_straw, p.static_friction_straw_blade, 0.0, 0.0)
    rr = _table(p.rolling_friction_straw_straw, p.rolling_friction_straw_blade, 0.0, 0.0)
    lines = [
        "# materials: type 1 straw, 2 steel fixtures, 3 rollers (steel, frictionless)",
        "fix m_e all property/global youngsModulus peratomtype " + " ".join(map(g, e)),
        "fix m_nu all property/global poissonsRatio peratomtype " + " ".join(map(g, nu)),
        "fix m_cor all property/global coefficientRestitution peratomtypepair 3 "
        + " ".join(map(g, cor)),
        "fix m_mu all property/global coefficientFriction peratomtypepair 3 "
        + " ".join(map(g, mu)),
        "fix m_rr all property/global coefficientRollingFriction peratomtypepair 3 "
        + " ".join(map(g, rr)),
    ]
    keyword = ""
    if cohesion > 0.0:
        lines.append("fix m_coh all property/global cohesionEnergyDensity peratomtypepair 3 "
                     f"{g(cohesion)} 0 0 0 0 0 0 0 0")
        keyword = " cohesion sjkr2"
    b = chain.bond
    lines += [
        f"pair_style gran model {CONTACT_MODEL}{keyword} rolling_friction cdt",
        "pair_coeff * *",
        f"bond_style parallel events {breaks_file}",
        bond_coeff(b, BOND_DAMPING),
        "compute bonds all bond/parallel",
    ]
    return lines


def _table(straw: float, straw_steel: float, straw_roller: float,
           steel: float) -> tuple[float, ...]:
    """The symmetric 3 x 3 per-type-pair table, row by row (fixtures never touch each
    other, so their own entries only need to be valid)."""
    return (straw, straw_steel, straw_roller,
            straw_steel, steel, steel,
            straw_roller, steel, steel)


def wall_model() -> str:
    return f"model {CONTACT_MODEL} rolling_friction cdt"


def write_data(path: Path, chain: StrawChain, pieces: Sequence[NDArray[np.float64]],
               box: Box) -> Path:
    """Each piece (n x 3 centres) a molecule with bonds between consecutive spheres. A deck
    of single spheres still gets room for one bond per atom: the bond style wants it."""
    diameter = 2.0 * chain.contact_radius
    density = chain.density()
    atoms: list[str] = []
    bonds: list[str] = []
    tag = 0
    for mol, centres in enumerate(pieces, start=1):
        first = tag + 1
        for x, y, z in centres:
            tag += 1
            atoms.append(f"{tag} 1 {g(x)} {g(y)} {g(z)} {g(diameter)} {g(density)} {mol}")
        for a in range(first, tag):
            bonds.append(f"{len(bonds) + 1} 1 {a} {a + 1}")
    lines = [
        "demdoe virtual calibration test", "",
        f"{len(atoms)} atoms", "3 atom types", f"{len(bonds)} bonds", "1 bond types",
        *([] if bonds else ["1 extra bond per atom"]), "",
        f"{g(box.lo[0])} {g(box.hi[0])} xlo xhi",
        f"{g(box.lo[1])} {g(box.hi[1])} ylo yhi",
        f"{g(box.lo[2])} {g(box.hi[2])} zlo zhi",
        "", "Atoms", "", *atoms,
    ]
    if bonds:
        lines += ["", "Bonds", "", *bonds]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    return path
