"""Reading measured data: names or mapped columns, replicates grouped, bad input named."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from solver.discrepancy.measured import measured_from_text, read_measured
from solver.discrepancy.noise import measurement_noise
from solver.errors import InputError
from solver.study import Study

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"


def test_field_trials_group_into_one_setting(reference_study: Study) -> None:
    m = read_measured(EXAMPLES / "reference_field_validation.csv", reference_study)
    assert m.n_settings == 1
    assert m.setting(0) == {"rotor_speed": 2000.0, "forward_speed": 0.87, "clearance": 10.5}
    assert m.counts("chopping_rate").tolist() == [5]
    assert m.means("chopping_rate")[0] == pytest.approx(
        np.mean([91.25, 92.57, 91.73, 92.81, 90.38]))
    noise = measurement_noise(m, None)
    assert noise["chopping_rate"].sd == pytest.approx(
        np.std([91.25, 92.57, 91.73, 92.81, 90.38], ddof=1))
    assert noise["chopping_rate"].df == 4


def test_study_names_are_accepted_and_replicates_pooled(reference_study: Study) -> None:
    text = ("trial,replicate,rotor_speed,forward_speed,clearance,chopping_rate\n"
            "1,1,1800,0.8,8,90\n2,2,1800,0.8,8,92\n3,1,2200,1.2,12,95\n4,2,2200,1.2,12,96\n"
            "5,1,2000,1.0,10,\n")
    m = measured_from_text(text, reference_study)
    assert m.responses() == ["chopping_rate"]
    assert m.n_settings == 3
    assert m.counts("chopping_rate").tolist() == [2, 0, 2]
    # pooled: ((90-91)^2 + (92-91)^2 + (95-95.5)^2 + (96-95.5)^2) / 2
    assert measurement_noise(m, None)["chopping_rate"].sd == pytest.approx(np.sqrt(2.5 / 2))


@pytest.mark.parametrize(("text", "field", "words"), [
    ("rotor_speed,forward_speed,clearance,chopping_rate,torque\n2000,1,10,90,5\n",
     "measured.torque", "unknown column"),
    ("rotor_speed,forward_speed,clearance,chopping_rate\n2500,1,10,90\n",
     "measured.rotor_speed", "outside the study's factor box"),
    ("rotor_speed,forward_speed,chopping_rate\n2000,1,90\n", "measured", "clearance"),
    ("rotor_speed,forward_speed,clearance\n2000,1,10\n", "measured", "no response column"),
    ("rotor_speed,forward_speed,clearance,chopping_rate\n2000,x,10,90\n",
     "measured.forward_speed", "not a number"),
    ("rotor_speed,forward_speed,clearance,chopping_rate\n", "measured", "no rows"),
])
def test_bad_tables_name_the_field(reference_study: Study, text: str, field: str,
                                   words: str) -> None:
    with pytest.raises(InputError) as err:
        measured_from_text(text, reference_study)
    assert err.value.field == field
    assert words in err.value.message


def test_no_replicates_and_no_stated_noise_is_refused(reference_study: Study) -> None:
    m = measured_from_text("rotor_speed,forward_speed,clearance,chopping_rate\n"
                           "2000,1,10,90\n1800,1,10,88\n", reference_study)
    with pytest.raises(InputError) as err:
        measurement_noise(m, None)
    assert err.value.field == "noise.chopping_rate"
    assert measurement_noise(m, {"chopping_rate": 0.7})["chopping_rate"].sd == 0.7
    with pytest.raises(InputError) as err:
        measurement_noise(m, {"throwing_cv": 0.7})
    assert err.value.field == "noise"
