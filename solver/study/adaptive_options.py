"""The options of an adaptive (surrogate-guided) design: ``design: {type: adaptive, ...}``.

They live apart from the other design options because only the adaptive loop reads them;
``solver.study.schema.Design`` holds them as optional fields and refuses them on any other
design type, so a study that sets ``budget`` on a Box-Behnken design is told so instead of
silently ignoring it.
"""

from __future__ import annotations

from enum import StrEnum
from typing import TYPE_CHECKING, Self

from pydantic import BaseModel, ConfigDict, Field, model_validator

if TYPE_CHECKING:
    from solver.study.schema import Study


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, use_enum_values=False)


class InitialKind(StrEnum):
    """The first batch: space-filling (Latin hypercube) or a small two-level factorial."""

    lhs = "lhs"
    factorial = "factorial"


class InitialDesign(_Strict):
    type: InitialKind = InitialKind.lhs
    runs: int | None = Field(
        default=None, ge=2, le=200,
        description="lhs: number of points (default 2k + 2); factorial: not used",
    )
    center_points: int = Field(default=1, ge=0, le=10, description="factorial: centre points")


class Acquisition(StrEnum):
    """How the next batch is chosen.

    ``ei``: expected improvement of the overall desirability D; ``ehvi``: expected
    hypervolume improvement of the responses' individual desirabilities (multi-objective);
    ``auto``: ehvi when the optimizer method is nsga2, else ei.
    """

    auto = "auto"
    ei = "ei"
    ehvi = "ehvi"


MIN_LOCATION_TOLERANCE = 1e-3  # the optimiser's own resolution in coded units
MIN_DESIRABILITY_TOLERANCE = 1e-4


class Tolerance(_Strict):
    """When the optimum counts as stable: between consecutive batches its location moved
    less than ``location`` (coded units, largest factor) and its overall desirability less
    than ``desirability``, ``patience`` times in a row."""

    location: float = Field(default=0.05, gt=0, le=2)
    desirability: float = Field(default=0.005, gt=0, lt=1)
    patience: int = Field(default=2, ge=1, le=20)

    @model_validator(mode="after")
    def _can_be_met(self) -> Self:
        if self.location < MIN_LOCATION_TOLERANCE:
            raise ValueError(
                f"location {self.location:g} is below the optimiser's resolution "
                f"({MIN_LOCATION_TOLERANCE:g} coded units): it cannot be met"
            )
        if self.desirability < MIN_DESIRABILITY_TOLERANCE:
            raise ValueError(
                f"desirability {self.desirability:g} is below {MIN_DESIRABILITY_TOLERANCE:g}, "
                "finer than the optimiser resolves D: it cannot be met"
            )
        return self




def initial_runs(initial: InitialDesign, k: int) -> int:
    """How many simulations the first batch takes for ``k`` factors."""
    if initial.type is InitialKind.factorial:
        return 2**k + initial.center_points
    return initial.runs if initial.runs is not None else 2 * k + 2


def check_adaptive(study: Study) -> None:
    """Refuse what no adaptive loop can do, before anything is queued (ValueError, for the
    study's validator): a budget below the first batch, a response without a goal, a
    stopping rule the budget can never reach."""
    d = study.design
    assert d.budget is not None  # Design's validator guarantees it
    k = len(study.factors)
    first = initial_runs(d.initial or InitialDesign(), k)
    if d.budget < first:
        raise ValueError(
            f"design.budget: {d.budget} is smaller than the initial design ({first} runs)"
        )
    if (d.initial or InitialDesign()).type is InitialKind.factorial and k > 7:
        raise ValueError(f"design.initial: a 2^{k} factorial is too large a first batch")
    for i, r in enumerate(study.responses):
        if r.goal.value == "none":
            raise ValueError(
                f"responses.{i}.goal: an adaptive design optimises every response; "
                f"{r.name!r} has no goal"
            )
    patience = (d.tolerance or Tolerance()).patience
    if first + patience > d.budget:
        raise ValueError(
            f"design.tolerance.patience: {patience} stable batches after the {first} initial "
            f"runs need at least {first + patience} simulations, more than the budget "
            f"{d.budget}: the stopping rule cannot be met"
        )
