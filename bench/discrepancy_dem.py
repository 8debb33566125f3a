"""The discrepancy workflow on the DEM model at smoke fidelity, bounded: one switch.

Blade wear is the switch whose effect a smoke run shows (30 mm worn: fewer bonds broken,
less chopped; tests/dem/test_device_physics.py). "Measured" data are DEM runs with 30 mm of
wear at two settings (A 1800 / 2200 rpm, B 1.0 m/s, C 10 cm) on seeds 101-102, which the
workflow does not see; it runs the study's model on seeds 1-2 with blade wear as the only
candidate (signature at 30 mm, one calibration run), nothing held out. At most 16 smoke runs,
two at a time. Not a confusion matrix: one trial, to show the same workflow code runs on
LIGGGHTS and what the numbers are there. Prints the verdict and writes the document
(default bench/results/discrepancy_dem.json):

    nice -n 10 .venv/bin/python -m bench.discrepancy_dem [--work DIR] [--out FILE]
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import time
from pathlib import Path

import numpy as np

from solver.discrepancy import Options, investigate, measured_from_text
from solver.discrepancy.dem import CANDIDATES, DemEffects
from solver.discrepancy.simulator import Candidate
from solver.study import study_from_mapping

ROOT = Path(__file__).resolve().parent.parent
DOC = {
    "name": "smoke-discrepancy-bench",
    "factors": [{"name": "rotor_speed", "low": 1800, "high": 2200, "unit": "rpm"},
                {"name": "forward_speed", "low": 0.8, "high": 1.2, "unit": "m/s"},
                {"name": "clearance", "low": 8, "high": 12, "unit": "cm"}],
    "design": {"type": "full_factorial", "levels": 2},
    "responses": [{"name": "chopping_rate", "unit": "%"}, {"name": "bonds_broken"}],
    "simulation": {"fidelity": "smoke",
                   "responses": {"chopping_rate": "chopping_rate_pct",
                                 "bonds_broken": "bonds_broken"},
                   "run": {"dumps": "none", "feed": {"stem_density_per_m2": 600}}},
}
SETTINGS = np.array([[1800.0, 1.0, 10.0], [2200.0, 1.0, 10.0]])
WEAR = 30.0


class BladeWearOnly(DemEffects):
    """The DEM model with blade wear as the only candidate, its signature at 30 mm only."""

    def candidates(self) -> list[Candidate]:
        c = CANDIDATES["blade_wear"][0]
        return [Candidate(c.name, c.kind, c.parameter, c.low, c.high, (WEAR,),
                          c.description)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, default=ROOT / "out" / "discrepancy-dem")
    ap.add_argument("--out", type=Path,
                    default=ROOT / "bench" / "results" / "discrepancy_dem.json")
    args = ap.parse_args()
    study = study_from_mapping(DOC)
    sim = BladeWearOnly(study, args.work, jobs=2)
    t0 = time.perf_counter()
    truth = sim.simulate(SETTINGS, {"blade_wear": WEAR}, [101, 102])
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["trial", "rotor_speed", "forward_speed", "clearance", *truth])
    for i, row in enumerate(SETTINGS):
        for j in range(2):
            w.writerow([2 * i + j + 1, *row, *[truth[r][i, j] for r in truth]])
    doc = investigate(study, measured_from_text(buf.getvalue(), study), sim,
                      Options(seeds=2, holdout=0, calibration_runs=1))
    wall = time.perf_counter() - t0
    print(f"DEM smoke, blade wear {WEAR:g} mm hidden: {doc['simulations']} simulated "
          f"(setting, seed) pairs, {wall:.0f} s")
    for name, d in doc["detected"].items():
        print(f"  {name}: residual {d['mean_residual']:+.3g} +- {d['mean_residual_se']:.2g}, "
              f"p {d['p']:.3g} (noise {d['noise_sd']:.3g}, seed scatter {d['seed_sd']:.3g})")
    print(f"  verdict {doc['verdict']} ({doc['reason']}), effect {doc['effect']}, "
          f"calibrated {doc['calibrated']}")
    for name, g in doc["gap_before"].items():
        after = (doc.get("gap_after") or {}).get(name)
        print(f"  gap {name}: RMSE {g['rmse']:.3g}" + (
            f" -> {after['rmse']:.3g}" if after else ""))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"wall_s": wall, "document": doc}, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
