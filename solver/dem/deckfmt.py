"""How our decks write numbers and our bond style's coefficients: one definition for the
device decks (solver/dem/model) and the calibration decks (solver/dem/calibration), so a
bond written for a virtual test is the bond the machine runs with."""

from __future__ import annotations

import math

from solver.dem.straw import BondParameters


def g(value: float) -> str:
    """A number as the deck prints it: 9 significant digits, no locale, no surprises."""
    if not math.isfinite(value):
        raise ValueError(f"non-finite number {value!r} cannot enter a deck")
    return f"{value + 0.0:.9g}"  # + 0.0 turns -0.0 into 0.0


def bond_coeff(bond: BondParameters, damping: float, bond_type: int = 1) -> str:
    """``bond_coeff`` of bond_style parallel (docs/liggghts-build.md), with the kink if the
    straw kinks."""
    line = (f"bond_coeff {bond_type} {g(bond.normal_stiffness)} {g(bond.tangential_stiffness)} "
            f"{g(bond.normal_strength)} {g(bond.tangential_strength)} radius {g(bond.radius)} "
            f"damp {g(damping)}")
    if bond.kink is not None:
        line += f" kink {g(bond.kink.moment)} {g(bond.kink.rotation)}"
        if bond.kink.residual != 1.0:
            line += f" kink_residual {g(bond.kink.residual)}"
    return line
