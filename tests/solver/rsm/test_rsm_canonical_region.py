"""The canonical analysis as the contract states it: absent for 2FI models, the stationary
point judged against the region the design explores (a CCD's axial reach, not the +-1 box)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from solver.data.results import ResultsTable
from solver.design import build_design
from solver.design.coding import to_actual
from solver.rsm import analyze_response
from solver.rsm.analysis import inside_design_region
from solver.study import Study, study_from_mapping


def _study(design: dict[str, Any], order: str = "quadratic", k: int = 2) -> Study:
    return study_from_mapping({
        "name": "region",
        "factors": [{"name": f"x{i}", "low": 0, "high": 10} for i in range(k)],
        "design": {"randomize": False, **design},
        "responses": [{"name": "y"}],
        "model": {"order": order},
    })


def _noiseless(study: Study, peak: tuple[float, ...]) -> ResultsTable:
    x = build_design(study).coded
    p = np.asarray(peak)
    y = 50.0 - ((x - p) ** 2 * [2.0, 1.0][: x.shape[1]]).sum(axis=1) + 0.3 * x[:, 0] * x[:, 1]
    y += np.where(np.abs(x).sum(axis=1) == 0, np.linspace(-0.05, 0.05, len(x)), 0.0)
    return ResultsTable(run_ids=[str(i + 1) for i in range(len(x))],
                        actual=to_actual(x, study.factors), coded=x, responses={"y": y})


def test_a_stationary_point_within_the_axial_reach_is_inside() -> None:
    study = _study({"type": "central_composite", "center_points": 5})  # alpha 1.414
    a = analyze_response(study, _noiseless(study, (1.3, 0.2)), "y")
    c = a.canonical
    assert c is not None and c.stationary_coded is not None
    assert 1.0 < abs(c.stationary_coded[0]) < 1.414
    assert c.nature == "maximum" and c.inside_region
    doc = a.to_dict()["canonical"]
    assert doc["inside_region"] is True and doc["nature"] == "maximum"


@pytest.mark.parametrize(
    ("design", "point", "inside"),
    [
        ({"type": "central_composite"}, (1.3, 0.0), True),
        ({"type": "central_composite"}, (1.3, 1.3), False),
        ({"type": "central_composite", "placement": "face_centred"}, (1.3, 0.0), False),
        ({"type": "full_factorial"}, (1.0, -1.0), True),
        ({"type": "full_factorial"}, (1.01, 0.0), False),
        ({"type": "none"}, (1.2, 0.0), False),
    ],
)
def test_inside_the_design_region(
    design: dict[str, Any], point: tuple[float, float], inside: bool
) -> None:
    assert inside_design_region(_study(design), np.array(point)) is inside


def test_no_canonical_analysis_for_a_2fi_model() -> None:
    study = _study({"type": "central_composite", "center_points": 5}, order="2fi")
    a = analyze_response(study, _noiseless(study, (0.2, 0.1)), "y")
    assert a.order == "2fi"
    assert a.canonical is None and a.to_dict()["canonical"] is None
