"""The synthetic backend: declared effects as stated, seeded scatter, refused documents."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from solver.backends.select import get_backend
from solver.backends.synthetic import SyntheticBackend
from solver.errors import InputError
from solver.study import Study


def test_an_effect_adds_its_signature(synthetic: SyntheticBackend) -> None:
    x = np.array([[1800.0, 1.2, 12.0], [2000.0, 1.0, 10.0]])  # coded (-1, 1, 1), centre
    base = synthetic.mean(x, {})
    on = synthetic.mean(x, {"straw_ground": 0.5})
    # straw_ground: chopping_rate += s (1.6 B + 0.6 AB)
    assert (on["chopping_rate"] - base["chopping_rate"]).tolist() == pytest.approx(
        [0.5 * (1.6 - 0.6), 0.0])
    wear = synthetic.mean(x, {"blade_wear": 4.0})  # exponent 1.5: gain 8
    assert wear["chopping_rate"][1] - base["chopping_rate"][1] == pytest.approx(8 * -0.05)
    with pytest.raises(InputError) as err:
        synthetic.mean(x, {"flux": 1.0})
    assert err.value.field == "effects"


def test_seeds_scatter_and_repeat(synthetic: SyntheticBackend) -> None:
    x = np.tile([[2000.0, 1.0, 10.0]], (400, 1)) + np.arange(400)[:, None] * [0.5, 0, 0]
    a = synthetic.simulate(x, {}, [1, 2])
    b = synthetic.simulate(x, {"air_drag": 0.1}, [1, 2])
    # common random numbers: the same seed draws the same noise whatever the effects
    noise_a = a["chopping_rate"] - synthetic.mean(x, {})["chopping_rate"][:, None]
    noise_b = b["chopping_rate"] - synthetic.mean(x, {"air_drag": 0.1})["chopping_rate"][:, None]
    assert noise_a == pytest.approx(noise_b)
    assert float(np.std(noise_a)) == pytest.approx(0.3, rel=0.1)
    assert not np.allclose(noise_a[:, 0], noise_a[:, 1])


def test_it_is_a_backend_for_the_workers(synthetic_study: Study, tmp_path: Path) -> None:
    backend = get_backend(synthetic_study)
    point = {"rotor_speed": 2000.0, "forward_speed": 1.0, "clearance": 10.0}
    one = backend.run(point, tmp_path / "run-1")
    assert set(one) == {"chopping_rate", "throwing_cv"}
    assert one == backend.run(point, tmp_path / "run-1")  # the directory seeds the run
    assert one != backend.run(point, tmp_path / "run-2")
    assert (tmp_path / "run-1" / "synthetic.log").is_file()


@pytest.mark.parametrize(("change", "field"), [
    ({"responses": {"chopping_rate": {"Intercept": 1.0}}}, "simulation.responses"),
    ({"on": {"nothing": 1.0}}, "simulation"),
    ({"effects": {"x": {"signature": {"chopping_rate": {"Q": 1.0}}}}},
     "simulation.effects.x.signature.chopping_rate.Q"),
    ({"effects": {"x": {"low": 0.1, "signature": {"chopping_rate": {"A": 1.0}}}}},
     "simulation.effects.x"),
])
def test_bad_documents_name_the_field(synthetic_study: Study, change: dict[str, object],
                                      field: str) -> None:
    sim = {**dict(synthetic_study.simulation or {}), **change}
    with pytest.raises(InputError) as err:
        SyntheticBackend.from_study(synthetic_study.model_copy(update={"simulation": sim}))
    assert err.value.field == field
