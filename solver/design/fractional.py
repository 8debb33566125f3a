"""Two-level fractional factorials 2^(k-p), the usual first stage of a sequential study.

A fraction is the full 2^(k-p) factorial in the first k - p ("basic") factors, with each
remaining factor set to a product of basic ones by its generator (``D = ABC``). The defining
relation is every product of the generator words; its shortest word is the resolution: III
aliases main effects with two-factor interactions, IV two-factor interactions with each
other, V leaves both clear (Montgomery, *Design and Analysis of Experiments*, ch. 8).

Without generators the half fraction whose last factor is the product of all others is used
(resolution k), the same cube a CCD uses for k >= 5, so completing it with axial points
gives exactly that CCD.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from solver.design.grids import full_grid
from solver.design.points import BasePoints, PointType, center_rows, repeat_kind
from solver.errors import InputError

_GENERATOR = re.compile(r"^\s*([A-Za-z])\s*=\s*(-?)\s*([A-Za-z]+)\s*$")


@dataclass(frozen=True)
class Fraction:
    """Generators as index sets: factor ``target`` = sign * prod(x[j] for j in ``word``)."""

    k: int
    generators: tuple[tuple[int, int, tuple[int, ...]], ...]  # (target, sign, word)

    @property
    def basic(self) -> list[int]:
        targets = {g[0] for g in self.generators}
        return [j for j in range(self.k) if j not in targets]

    def defining_words(self) -> list[frozenset[int]]:
        """Every word of the defining relation (products of generator words, I excluded)."""
        gens = [frozenset((t, *w)) for t, _, w in self.generators]
        words: list[frozenset[int]] = []
        for r in range(1, len(gens) + 1):
            for combo in itertools.combinations(gens, r):
                w: frozenset[int] = frozenset()
                for g in combo:
                    w = w ^ g
                words.append(w)
        return words

    @property
    def resolution(self) -> int:
        return min(len(w) for w in self.defining_words())

    def points(self) -> NDArray[np.float64]:
        basic = self.basic
        base = full_grid(2, len(basic))  # Yates order in the basic factors
        out = np.zeros((base.shape[0], self.k))
        out[:, basic] = base
        for t, sign, w in self.generators:
            out[:, t] = sign * np.prod(out[:, list(w)], axis=1)
        return out


def parse_generators(texts: Sequence[str] | None, symbols: Sequence[str]) -> Fraction:
    """``["D = ABC", "E = -AB"]`` -> a :class:`Fraction`; default: the half fraction."""
    k = len(symbols)
    if k < 3:
        raise InputError(f"a fractional factorial needs at least 3 factors, the study has {k}",
                         field="design.type", hint="use full_factorial")
    if not texts:
        return Fraction(k, ((k - 1, 1, tuple(range(k - 1))),))
    index = {s.upper(): j for j, s in enumerate(symbols)}
    gens: list[tuple[int, int, tuple[int, ...]]] = []
    for i, text in enumerate(texts):
        field = f"design.generators.{i}"
        m = _GENERATOR.match(text)
        if m is None:
            raise InputError(f"cannot read generator {text!r}", field=field,
                             hint="write it as 'D = ABC' with the factors' symbols")
        target, sign, word = m.group(1).upper(), m.group(2), m.group(3).upper()
        unknown = sorted({c for c in target + word if c not in index})
        if unknown:
            raise InputError(f"generator {text!r} names unknown factor symbols {unknown}",
                             field=field, hint=f"the symbols are {list(symbols)}")
        if len(set(word)) != len(word) or len(word) < 2 or target in word:
            raise InputError(f"generator {text!r} must set one factor to a product of two or "
                             "more other, distinct factors", field=field)
        gens.append((index[target], -1 if sign else 1, tuple(sorted(index[c] for c in word))))
    targets = [g[0] for g in gens]
    if len(set(targets)) != len(targets):
        raise InputError("two generators set the same factor", field="design.generators")
    for _, _, w in gens:
        if set(w) & set(targets):
            raise InputError("a generator's word may only use basic factors (those no "
                             "generator sets)", field="design.generators")
    if len(gens) > k - 2:
        raise InputError(f"{len(gens)} generators leave fewer than 2 basic factors",
                         field="design.generators")
    frac = Fraction(k, tuple(gens))
    if any(len(w) < 3 for w in frac.defining_words()):
        raise InputError("the generators alias two main effects (a defining word shorter "
                         "than 3)", field="design.generators")
    return frac


ROMAN = {3: "III", 4: "IV", 5: "V", 6: "VI", 7: "VII", 8: "VIII"}


def fractional_factorial(
    symbols: Sequence[str], generators: Sequence[str] | None, *, center_points: int | None
) -> BasePoints:
    frac = parse_generators(generators, symbols)
    pts = frac.points()
    p = len(frac.generators)
    words = ["I", *sorted("".join(symbols[j] for j in sorted(w)) for w in frac.defining_words())]
    res = frac.resolution
    notes = [
        f"fractional factorial 2^({len(symbols)}-{p}) ({len(pts)} runs), resolution "
        f"{ROMAN.get(res, str(res))}, defining relation {' = '.join(words)}",
    ]
    if center_points is None:
        center_points = 0
        notes.append("no center points: curvature cannot be detected (set center_points)")
    coded = np.vstack([pts, center_rows(center_points, len(symbols))])
    kinds: tuple[PointType, ...] = (
        repeat_kind("factorial", len(pts)) + repeat_kind("center", center_points)
    )
    return BasePoints(coded=coded, point_type=kinds, block=np.ones(len(coded), dtype=np.int64),
                      notes=tuple(notes))
