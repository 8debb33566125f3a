"""The study document: one contract for the CLI file and the REST API body.

A study names its factors (with ranges in actual units), the design that places the runs, the
responses with their optimisation goals, how to choose the model, and which optimiser to use.
Validation is strict (unknown keys are errors) because a typo in a study file that silently
falls back to a default would cost a night of simulation.
"""

from __future__ import annotations

import re
import string
from enum import StrEnum
from typing import Annotated, Literal, Self

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, field_validator, model_validator

from solver.study.adaptive_options import Acquisition, InitialDesign, Tolerance, check_adaptive
from solver.study.text import Description, Label, Name

_IDENT = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,63}$")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, use_enum_values=False)


def _check_identifier(value: str) -> str:
    if not _IDENT.match(value):
        raise ValueError(
            "must start with a letter and hold only letters, digits and '_' (at most 64)"
        )
    return value


Identifier = Annotated[str, AfterValidator(_check_identifier)]


class Factor(_Strict):
    """A continuous factor varied between ``low`` and ``high`` (actual units)."""

    name: Identifier = Field(description="identifier used in run sheets and results")
    low: float
    high: float
    unit: Label = ""
    symbol: Label | None = Field(
        default=None, description="letter used in ANOVA tables; A, B, C ... by position"
    )
    column: Label | None = Field(
        default=None, description="column holding this factor in a results table (default: name)"
    )
    levels: tuple[float, ...] | None = Field(
        default=None,
        max_length=100,
        description="fixed actual levels the design may use instead of the coded ones "
        "(e.g. the only speeds a gearbox offers); design points snap to the nearest",
    )

    @model_validator(mode="after")
    def _range(self) -> Self:
        if not self.high > self.low:
            raise ValueError(f"high ({self.high}) must be greater than low ({self.low})")
        if self.levels is not None:
            if len(self.levels) < 2:
                raise ValueError("levels needs at least two values")
            if sorted(self.levels) != list(self.levels) or len(set(self.levels)) != len(
                self.levels
            ):
                raise ValueError("levels must be strictly increasing")
        return self

    @property
    def center(self) -> float:
        return (self.high + self.low) / 2.0

    @property
    def half_range(self) -> float:
        return (self.high - self.low) / 2.0

    @property
    def results_column(self) -> str:
        return self.column or self.name


class DesignType(StrEnum):
    central_composite = "central_composite"
    box_behnken = "box_behnken"
    full_factorial = "full_factorial"
    none = "none"  # no standard design: the runs are whatever the results table holds
    fractional_factorial = "fractional_factorial"
    adaptive = "adaptive"


class CcdPlacement(StrEnum):
    """Where the axial points go relative to the factor box."""

    circumscribed = "circumscribed"  # axial points outside the box (alpha > 1)
    inscribed = "inscribed"  # the box is the axial extent; factorial points shrink
    face_centred = "face_centred"  # alpha = 1


class AlphaRule(StrEnum):
    rotatable = "rotatable"
    orthogonal = "orthogonal"
    spherical = "spherical"
    practical = "practical"


class Design(_Strict):
    type: DesignType
    center_points: int | None = Field(
        default=None,
        ge=0,
        le=50,
        description="centre points in total (CCD: split over blocks as evenly as possible); "
        "default: the design's customary number",
    )
    placement: CcdPlacement = CcdPlacement.circumscribed
    alpha: AlphaRule | Annotated[float, Field(gt=0, le=10)] = AlphaRule.rotatable
    axial_center_points: int | None = Field(
        default=None, ge=0, le=20, description="CCD: centre points in the axial block"
    )
    blocks: int = Field(default=1, ge=1, le=16)
    levels: Literal[2, 3] = Field(default=2, description="full factorial: 2 or 3 levels")
    replicates: int = Field(default=1, ge=1, le=10)
    randomize: bool = True
    seed: int = Field(default=1, ge=0)
    generators: tuple[str, ...] | None = Field(
        default=None,
        description="fractional_factorial: generators such as 'D = ABC' (default: the half "
        "fraction whose last factor is the product of the others)",
    )
    budget: int | None = Field(default=None, ge=2, le=1000,
                               description="adaptive: most simulations the study may spend")
    initial: InitialDesign | None = Field(default=None, description="adaptive: first batch")
    tolerance: Tolerance | None = Field(default=None, description="adaptive: stopping rule")
    acquisition: Acquisition | None = None
    max_batch: int | None = Field(default=None, ge=1, le=64)

    @model_validator(mode="after")
    def _adaptive_keys(self) -> Self:
        keys = ("acquisition", "budget", "initial", "max_batch", "tolerance")
        given = [key for key in keys if getattr(self, key) is not None]
        if self.type is DesignType.adaptive:
            if self.budget is None:
                raise ValueError("budget: an adaptive design needs a budget (most simulations)")
        elif given:
            raise ValueError(f"{given[0]}: only an adaptive design takes {given}")
        if self.generators is not None and self.type is not DesignType.fractional_factorial:
            raise ValueError("generators: only a fractional_factorial design takes generators")
        return self

    @property
    def is_standard(self) -> bool:
        """Whether the design's runs can be built from the study alone (a textbook design),
        so that a results table can be checked against them; not so for ``none``."""
        return self.type in (DesignType.central_composite, DesignType.box_behnken,
                             DesignType.full_factorial)

    @model_validator(mode="after")
    def _options_fit_type(self) -> Self:
        if self.type is DesignType.none and self.blocks > 1:
            raise ValueError("blocks: without a standard design the results table's block "
                             "column says which runs form blocks; leave blocks out")
        if self.type is DesignType.central_composite and self.blocks not in (1, 2, 3):
            raise ValueError(
                "blocks: a central composite design has 1 block, 2 (factorial and axial) or 3 "
                "(the factorial in two halves)"
            )
        return self


class Goal(StrEnum):
    maximize = "maximize"
    minimize = "minimize"
    target = "target"
    in_range = "in_range"
    none = "none"


class Response(_Strict):
    name: Identifier
    unit: Label = ""
    column: Label | None = Field(default=None, description="results-table column (default: name)")
    goal: Goal = Goal.none
    lower: float | None = Field(default=None, description="lower limit of the desirability ramp")
    upper: float | None = Field(default=None, description="upper limit of the desirability ramp")
    target: float | None = None
    weight: float = Field(default=1.0, ge=0.1, le=10.0, description="shape of the ramp")
    weight_upper: float | None = Field(
        default=None, ge=0.1, le=10.0, description="target goals: shape above the target"
    )
    importance: int = Field(default=3, ge=1, le=5)

    @model_validator(mode="after")
    def _limits(self) -> Self:
        g = self.goal
        if g is Goal.target and self.target is None:
            raise ValueError("goal 'target' needs a target value")
        if g is Goal.in_range and (self.lower is None or self.upper is None):
            raise ValueError("goal 'in_range' needs both lower and upper")
        if self.lower is not None and self.upper is not None and not self.upper > self.lower:
            raise ValueError(f"upper ({self.upper}) must be greater than lower ({self.lower})")
        if self.target is not None:
            if self.lower is not None and self.target < self.lower:
                raise ValueError("target must not be below lower")
            if self.upper is not None and self.target > self.upper:
                raise ValueError("target must not be above upper")
        return self

    @property
    def results_column(self) -> str:
        return self.column or self.name


class ModelOrder(StrEnum):
    auto = "auto"
    mean = "mean"
    linear = "linear"
    two_fi = "2fi"
    quadratic = "quadratic"
    cubic = "cubic"


class Reduction(StrEnum):
    none = "none"
    p_value = "p_value"
    aicc = "aicc"


class Transform(StrEnum):
    none = "none"
    auto = "auto"  # Box-Cox recommendation applied when its interval excludes 1
    log = "log"
    sqrt = "sqrt"
    inverse = "inverse"


class ModelSpec(_Strict):
    order: ModelOrder = ModelOrder.auto
    reduction: Reduction = Reduction.none
    alpha_out: float = Field(default=0.1, gt=0, lt=1, description="p-value to remove a term")
    transform: Transform = Transform.none
    confidence: float = Field(default=0.95, gt=0.5, lt=1)


class LinearConstraint(_Strict):
    """``sum(coefficients[f] * f) <= upper`` and/or ``>= lower``, factors in actual units."""

    coefficients: dict[Label, float] = Field(max_length=10)
    lower: float | None = None
    upper: float | None = None

    @model_validator(mode="after")
    def _bounds(self) -> Self:
        if self.lower is None and self.upper is None:
            raise ValueError("a constraint needs lower, upper or both")
        if not self.coefficients:
            raise ValueError("coefficients must name at least one factor")
        return self


class Compromise(StrEnum):
    pseudo_weights = "pseudo_weights"
    asf = "asf"
    knee = "knee"


OptimizerMethod = Literal["desirability", "nsga2"]


class Optimizer(_Strict):
    method: OptimizerMethod = "desirability"
    starts: int = Field(
        default=20, ge=1, le=10000, description="local searches, from the best of a screened sample"
    )
    top: int = Field(default=5, ge=1, le=100, description="solutions reported")
    seed: int = Field(default=1, ge=0)
    constraints: tuple[LinearConstraint, ...] = Field(default=(), max_length=50)
    population: int = Field(default=60, ge=8, le=2000)
    generations: int = Field(default=120, ge=1, le=10000)
    compromise: Compromise = Compromise.pseudo_weights
    compromise_weights: tuple[float, ...] | None = Field(
        default=None,
        max_length=20, description="per response, for pseudo_weights and asf; default importance"
    )


class Study(_Strict):
    name: Name
    description: Description = ""
    factors: tuple[Factor, ...] = Field(min_length=1, max_length=10)
    design: Design = Field(
        default=Design(type=DesignType.none),
        description="how the runs were placed; leave out for data without a standard design "
        "(historical or irregular runs): the analysis then needs only the factors' ranges",
    )
    responses: tuple[Response, ...] = Field(min_length=1, max_length=20)
    model: ModelSpec = ModelSpec()
    optimizer: Optimizer = Optimizer()
    simulation: dict[str, object] | None = Field(
        default=None, description="the DEM simulation block (fidelity, physics switches)"
    )

    @field_validator("name")
    @classmethod
    def _name_ok(cls, v: str) -> str:
        if not v.strip():
            raise ValueError("must not be empty")
        return v

    @model_validator(mode="after")
    def _cross_checks(self) -> Self:
        names = [f.name for f in self.factors] + [r.name for r in self.responses]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"names must be unique across factors and responses: {dup}")
        k = len(self.factors)
        t = self.design.type
        if t is DesignType.box_behnken and not 3 <= k <= 7:
            raise ValueError(f"design: Box-Behnken needs 3 to 7 factors, the study has {k}")
        if t is DesignType.box_behnken and self.design.blocks > 1:
            from solver.design.bbd import allowed_blocks  # local: the design imports this

            if self.design.blocks not in allowed_blocks(k):
                raise ValueError(
                    f"design.blocks: a {k}-factor Box-Behnken design is run in "
                    f"{' or '.join(map(str, allowed_blocks(k)))} block(s) here, not "
                    f"{self.design.blocks} (Box & Behnken's orthogonal blocks: 3 for four "
                    "factors, 2 for five)")
        if t is DesignType.central_composite and not 2 <= k <= 8:
            raise ValueError(f"design: a central composite needs 2 to 8 factors, the study has {k}")
        symbols = [f.symbol for f in self.factors if f.symbol]
        if len(set(symbols)) != len(symbols):
            raise ValueError("factor symbols must be unique")
        factor_names = {f.name for f in self.factors}
        for i, c in enumerate(self.optimizer.constraints):
            unknown = sorted(set(c.coefficients) - factor_names)
            if unknown:
                raise ValueError(f"optimizer.constraints[{i}] names unknown factors {unknown}")
        w = self.optimizer.compromise_weights
        if w is not None and len(w) != len(self.responses):
            raise ValueError("optimizer.compromise_weights needs one weight per response")
        if t is DesignType.adaptive:
            check_adaptive(self)
        return self

    def symbols(self) -> list[str]:
        """Letters for the factors as Design-Expert names them (A, B, ..., skipping I)."""
        letters = [c for c in string.ascii_uppercase if c != "I"]
        return [f.symbol or letters[i] for i, f in enumerate(self.factors)]
