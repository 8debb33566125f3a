"""How well a design supports a model: VIF, leverage, D- and G-efficiency, prediction variance.

Everything is computed from the model matrix X of the design for the given terms (coded
units), before any response exists, so a study can be judged (and a bad one rejected)
before a night of simulation is spent on it.

Definitions (the ones Design-Expert and JMP report):

* VIF_j = 1 / (1 - R_j^2), R_j^2 from regressing term j's column on all other model columns
  (centred R^2 when the model has an intercept), computed as [(X'X)^-1]_jj * SS_j with SS_j
  the centred sum of squares of the column. 1 means orthogonal to the other terms.
* leverage h_ii = diag(X (X'X)^-1 X'); a run with h_ii = 1 is fitted exactly whatever its
  response, so its residual carries no information.
* D-efficiency = 100 * |X'X|^(1/p) / n: the determinant per run, relative to a hypothetical
  orthogonal design whose model columns all have unit mean square (a 2-level factorial for
  a first-order model scores 100). Quadratic models score well below 100 even for good
  designs; compare designs for the same model and region, not across models.
* scaled prediction variance SPV(x) = n * f(x)' (X'X)^-1 f(x), the variance of the fitted
  mean at x in units of sigma^2 / n, so designs of different size compare fairly.
* G-efficiency = 100 * p / max_region SPV. The maximum is taken over a seeded sample of the
  region, the design's own runs inside it, and the 3^k grid of corners, edge and face
  centres (cube) or a shell of surface points and the axes' ends (sphere), so it can only
  underestimate the true maximum: G-efficiency is an upper bound, and at most 100 % when
  the region holds the design (mean leverage is p / n, so some run has n h_ii >= p).
* condition number of X'X (largest over smallest eigenvalue) in coded units.
"""

from __future__ import annotations

import functools
import math
import string
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from solver.design.build import base_points
from solver.errors import ModelError
from solver.rsm.terms import Term, model_matrix, model_terms, term_label
from solver.study.schema import DesignType, Study

LEVERAGE_ONE = 1.0 - 1e-8
VIF_LIMIT = 10.0


@dataclass(frozen=True)
class Region:
    """Where predictions are wanted, in coded units: a cube [-r, r]^k or a ball of radius r."""

    shape: Literal["cube", "sphere"]
    radius: float = 1.0

    def to_dict(self) -> dict[str, object]:
        return {"shape": self.shape, "radius": self.radius}


@dataclass(frozen=True)
class DesignQuality:
    n_runs: int
    n_terms: int
    terms: list[str]
    vif: dict[str, float | None]
    leverage: list[float]
    d_efficiency: float
    condition_number: float | None
    spv_min: float | None
    spv_mean: float | None
    spv_max: float | None
    g_efficiency: float | None
    region: Region
    aliased: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready: infinities and undefined values become ``None``."""
        return {
            "n_runs": self.n_runs,
            "n_terms": self.n_terms,
            "terms": list(self.terms),
            "vif": {k: _finite(v) for k, v in self.vif.items()},
            "leverage": [_finite(h) for h in self.leverage],
            "d_efficiency": _finite(self.d_efficiency),
            "condition_number": _finite(self.condition_number),
            "scaled_prediction_variance": {
                "min": _finite(self.spv_min),
                "mean": _finite(self.spv_mean),
                "max": _finite(self.spv_max),
                "region": self.region.to_dict(),
            },
            "g_efficiency": _finite(self.g_efficiency),
            "aliased": list(self.aliased),
            "warnings": list(self.warnings),
        }


def _finite(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def default_symbols(k: int) -> list[str]:
    letters = [c for c in string.ascii_uppercase if c != "I"]
    return letters[:k]


def quality_region(study: Study) -> Region:
    """The region a study's predictions are judged on: the smallest one holding every run.

    A Box-Behnken design is judged on the sphere through its outermost runs. A central
    composite design on whichever of the sphere or the cube holding all runs is smaller in
    volume: a circumscribed CCD (any alpha > 1) on the sphere of radius max(alpha, sqrt k),
    because the cube [-alpha, alpha]^k adds corners no run comes near (judged there a
    k = 3 orthogonal-alpha CCD showed a G-efficiency of 7 %); a face-centred or inscribed
    CCD on the factor box. Factorials on the cube. Containing the runs keeps G-efficiency
    <= 100 %.
    """
    d = study.design
    base = base_points(study).coded
    k = base.shape[1]
    sphere = Region("sphere", float(np.max(np.linalg.norm(base, axis=1))))
    cube = Region("cube", max(1.0, float(np.max(np.abs(base)))))
    if d.type is DesignType.box_behnken:
        return sphere
    if d.type is DesignType.central_composite:
        sphere_volume = math.pi ** (k / 2) / math.gamma(k / 2 + 1) * sphere.radius**k
        cube_volume = (2.0 * cube.radius) ** k
        return sphere if sphere_volume < cube_volume else cube
    return cube


def in_region(points: NDArray[np.float64], region: Region) -> NDArray[np.bool_]:
    tol = 1e-9 * max(1.0, region.radius)
    if region.shape == "sphere":
        return np.asarray(np.linalg.norm(points, axis=1) <= region.radius + tol)
    return np.asarray(np.all(np.abs(points) <= region.radius + tol, axis=1))


def region_points(
    region: Region, k: int, *, n_points: int, seed: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(uniform sample of the region, extra boundary points where the maximum tends to be)."""
    rng = np.random.default_rng(seed)
    r = region.radius
    centre = np.zeros((1, k))
    if region.shape == "cube":
        uniform = rng.uniform(-r, r, size=(n_points, k))
        if 3**k <= 6561:  # corners, edge and face centres: the 3^k grid
            grid = np.meshgrid(*[[-r, 0.0, r]] * k, indexing="ij")
            special = np.stack(grid).reshape(k, -1).T
        else:
            special = rng.choice([-r, r], size=(n_points, k))
        return uniform, np.vstack([special, centre])
    direction = rng.standard_normal((n_points, k))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    uniform = direction * (r * rng.uniform(size=(n_points, 1)) ** (1.0 / k))
    shell = rng.standard_normal((n_points, k))
    shell = r * shell / np.linalg.norm(shell, axis=1, keepdims=True)
    axes = np.vstack([np.eye(k) * r, -np.eye(k) * r])
    return uniform, np.vstack([shell, axes, centre])


def scaled_prediction_variance(
    coded: NDArray[np.float64], terms: Sequence[Term], points: NDArray[np.float64]
) -> NDArray[np.float64]:
    """n f(x)'(X'X)^-1 f(x) at each row of ``points`` for the design ``coded``.

    Public so reports can draw variance dispersion and fraction-of-design-space plots from
    the same numbers the quality summary uses.
    """
    x = model_matrix(np.asarray(coded, dtype=float), terms)
    xtx_inv = np.linalg.inv(x.T @ x).astype(np.float64)
    return _spv(x, xtx_inv, model_matrix(np.atleast_2d(np.asarray(points, dtype=float)), terms))


def _spv(
    x: NDArray[np.float64], xtx_inv: NDArray[np.float64], f: NDArray[np.float64]
) -> NDArray[np.float64]:
    return np.asarray(x.shape[0] * np.einsum("ij,jk,ik->i", f, xtx_inv, f), dtype=float)


def aliased_terms(x: NDArray[np.float64]) -> list[int]:
    """Columns that are linear combinations of the columns before them."""
    out: list[int] = []
    kept: list[int] = []
    rank = 0
    for j in range(x.shape[1]):
        r = int(np.linalg.matrix_rank(x[:, [*kept, j]]))
        if r > rank:
            kept.append(j)
            rank = r
        else:
            out.append(j)
    return out


def _leverage(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Hat diagonal from the SVD, well defined even when X is rank deficient."""
    u, s, _ = np.linalg.svd(x, full_matrices=False)
    rank = int(np.sum(s > s.max() * max(x.shape) * np.finfo(float).eps)) if s.size else 0
    return np.asarray(np.sum(u[:, :rank] ** 2, axis=1), dtype=float)


@functools.lru_cache(maxsize=16)
def _region_sample(
    region: Region, k: int, n_points: int, seed: int, terms: tuple[Term, ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The model matrices of the region's seeded points (:func:`region_points`: the uniform
    sample, and the extra points), kept read-only for the next design judged on the same
    region and model.

    They depend on the region, the model and the seed only, not on the design, and
    computing them was most of a judgement's time, which was most of an API preview's CPU
    (a 3-factor Box-Behnken for the quadratic: 11.4 ms afresh, 1.9 ms with these kept;
    docs/service.md, Load). A model matrix is computed row by row, so the same rows give
    the same numbers cached or afresh (tests/solver/design/test_design_quality.py compares
    the two bit for bit).
    """
    uniform, special = region_points(region, k, n_points=n_points, seed=seed)
    f_uniform, f_special = model_matrix(uniform, terms), model_matrix(special, terms)
    f_uniform.setflags(write=False)
    f_special.setflags(write=False)
    return f_uniform, f_special


def design_quality(
    coded: NDArray[np.float64],
    terms: Sequence[Term],
    *,
    symbols: Sequence[str] | None = None,
    region: Region | None = None,
    n_points: int = 4000,
    seed: int = 0,
) -> DesignQuality:
    """Quality of the design ``coded`` (n, k) for the model ``terms``; see module docstring.

    A judgement is a function of its arguments only, so the last ones are kept
    (:func:`_judged`) and a design judged again is answered from there, a copy each time
    (its lists and mappings the caller's own). An API preview is sent again for every edit
    of a document and most edits (names, units, the simulation block) leave the design as
    it was; judging it was most of a preview's CPU, the prediction variance over the
    region's 8,000 points most of that (py-spy; docs/service.md, Load)."""
    coded = np.atleast_2d(np.asarray(coded, dtype=float))
    judged = _judged(coded.tobytes(), coded.shape, tuple(map(tuple, terms)),
                     None if symbols is None else tuple(symbols), region, n_points, seed)
    return replace(judged, terms=list(judged.terms), vif=dict(judged.vif),
                   leverage=list(judged.leverage), aliased=list(judged.aliased),
                   warnings=list(judged.warnings))


@functools.lru_cache(maxsize=64)
def _judged(
    data: bytes,
    shape: tuple[int, ...],
    terms: tuple[Term, ...],
    symbols: tuple[str, ...] | None,
    region: Region | None,
    n_points: int,
    seed: int,
) -> DesignQuality:
    """:func:`_design_quality` of the design whose float64 values are ``data`` (C order);
    kept, never handed out (:func:`design_quality` copies it)."""
    coded = np.frombuffer(data, dtype=float).reshape(shape)
    return _design_quality(coded, terms, symbols=symbols, region=region, n_points=n_points,
                           seed=seed)


def _design_quality(
    coded: NDArray[np.float64],
    terms: Sequence[Term],
    *,
    symbols: Sequence[str] | None,
    region: Region | None,
    n_points: int,
    seed: int,
) -> DesignQuality:
    """The judgement itself (:func:`design_quality`)."""
    n, k = coded.shape
    if any(len(t) != k for t in terms):
        raise ModelError(f"model terms are for another number of factors than the design's {k}",
                         field="model")
    syms = list(symbols) if symbols is not None else default_symbols(k)
    region = region or Region("cube", 1.0)
    labels = [term_label(t, syms) for t in terms]
    x = model_matrix(coded, terms)
    p = x.shape[1]
    has_intercept = any(not any(t) for t in terms)
    warnings: list[str] = []
    lev = _leverage(x)
    ones = [i + 1 for i, h in enumerate(lev) if h >= LEVERAGE_ONE]
    if ones:
        warnings.append(f"leverage 1 at row(s) {ones}: these runs are fitted exactly; "
                        "replicate them or add runs")
    aliased = [labels[j] for j in aliased_terms(x)]
    if n < p:
        warnings.append(f"{n} runs for {p} model terms: the model cannot be estimated")
    elif n == p:
        warnings.append("as many runs as terms: no residual degrees of freedom")
    if aliased:
        warnings.append(f"aliased terms {aliased}: not estimable with this design")
        return DesignQuality(
            n_runs=n, n_terms=p, terms=labels,
            vif={lab: None for lab, t in zip(labels, terms, strict=True) if any(t)},
            leverage=lev.tolist(), d_efficiency=0.0, condition_number=math.inf,
            spv_min=None, spv_mean=None, spv_max=None, g_efficiency=None, region=region,
            aliased=aliased, warnings=warnings,
        )
    xtx = x.T @ x
    xtx_inv = np.linalg.inv(xtx).astype(np.float64)
    vif: dict[str, float | None] = {}
    for j, (lab, t) in enumerate(zip(labels, terms, strict=True)):
        if not any(t):
            continue
        col = x[:, j]
        ss = float(np.sum((col - col.mean()) ** 2) if has_intercept else np.sum(col**2))
        vif[lab] = float(xtx_inv[j, j] * ss)
    high = [lab for lab, v in vif.items() if v is not None and v > VIF_LIMIT]
    if high:
        warnings.append(f"VIF above {VIF_LIMIT:g} for {high}: those terms are correlated")
    _, logdet = np.linalg.slogdet(xtx)
    d_eff = 100.0 * math.exp(logdet / p) / n
    eig = np.linalg.eigvalsh(xtx)
    cond = float(eig.max() / eig.min())
    inside = in_region(coded, region)
    if not inside.all():
        warnings.append(
            f"{int((~inside).sum())} run(s) lie outside the {region.shape} of radius "
            f"{region.radius:.4g}: G-efficiency may exceed 100 %"
        )
    f_uniform, f_special = _region_sample(region, k, n_points, seed, tuple(map(tuple, terms)))
    # the maximum is often at a design point: the runs inside the region are points too
    f_special = np.vstack([f_special, model_matrix(coded[inside], terms)])
    spv_u = _spv(x, xtx_inv, f_uniform)
    spv_all = np.concatenate([spv_u, _spv(x, xtx_inv, f_special)])
    spv_max = float(spv_all.max())
    return DesignQuality(
        n_runs=n,
        n_terms=p,
        terms=labels,
        vif=vif,
        leverage=lev.tolist(),
        d_efficiency=d_eff,
        condition_number=cond,
        spv_min=float(spv_all.min()),
        spv_mean=float(spv_u.mean()),
        spv_max=spv_max,
        g_efficiency=100.0 * p / spv_max,
        region=region,
        aliased=[],
        warnings=warnings,
    )


def study_design_quality(study: Study, coded: NDArray[np.float64]) -> tuple[str, DesignQuality]:
    """The quality of ``study``'s design (its ``coded`` runs) for the model it asks for, on
    the study's own region (``quality_region``), and the model order judged.

    An ``auto`` order is judged as quadratic: the largest model the analysis may pick for a
    response-surface design, so a design that supports it supports the smaller ones too. The
    one judgement ``demdoe design --json`` prints and the API's preview returns.
    """
    order = study.model.order.value
    judged = "quadratic" if order == "auto" else order
    quality = design_quality(
        coded,
        model_terms(len(study.factors), judged),
        symbols=study.symbols(),
        region=quality_region(study),
    )
    return judged, quality
