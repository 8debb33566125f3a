"""A model order the runs cannot carry is refused up front; for an adaptive design the
runs that count are its budget, not its initial batch (the check refused every adaptive
quadratic study once: 8 initial runs < 10 coefficients)."""

from __future__ import annotations

from typing import Any

import pytest

from solver.design import build_design
from solver.design.capacity import check_runs_cover_model
from solver.errors import InputError
from solver.study import study_from_mapping


def _study(design: dict[str, Any]) -> Any:
    return study_from_mapping({
        "name": "capacity",
        "factors": [{"name": n, "low": 0.0, "high": 1.0} for n in ("a", "b", "c")],
        "design": design,
        "responses": [{"name": "y", "goal": "maximize"}],
        "model": {"order": "quadratic"},
    })


def test_an_adaptive_budget_that_covers_the_quadratic_passes() -> None:
    study = _study({"type": "adaptive", "budget": 14, "seed": 5,
                    "tolerance": {"patience": 1}})
    design = build_design(study)
    assert design.n_runs < 10  # the initial batch alone could not fit the quadratic
    check_runs_cover_model(study, design)


def test_an_adaptive_budget_below_the_coefficients_is_refused_on_the_budget() -> None:
    study = _study({"type": "adaptive", "budget": 9, "seed": 5,
                    "tolerance": {"patience": 1}})
    with pytest.raises(InputError) as caught:
        check_runs_cover_model(study, build_design(study))
    assert caught.value.field == "design.budget"
    assert "10 coefficients" in caught.value.message


def test_a_standard_design_short_of_runs_is_refused_on_the_model_order() -> None:
    study = _study({"type": "full_factorial", "levels": 2})
    with pytest.raises(InputError) as caught:
        check_runs_cover_model(study, build_design(study))
    assert caught.value.field == "model.order"
