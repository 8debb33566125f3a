"""POST /studies/preview gives a DEM study's predicted run time from the cost model."""

from __future__ import annotations

import yaml

from solver.dem.cost import study_run_estimates
from solver.study import study_from_mapping
from tests.service.conftest import Service
from tests.service.helpers import EXAMPLES


def test_preview_of_a_dem_study_estimates_its_runs(svc: Service) -> None:
    doc = yaml.safe_load((EXAMPLES / "chopper_smoke_study.yaml").read_text())
    r = svc.client.post("/studies/preview", json=doc, headers=svc.headers("alice"))
    assert r.status_code == 200, r.text
    walls = [e.wall_s for e in study_run_estimates(study_from_mapping(doc))]
    assert r.json()["n_runs"] == len(walls) == 9
    assert r.json()["estimated_run_s"] == sum(walls) / len(walls) > 0
