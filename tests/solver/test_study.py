"""The study document: valid documents load, every invalid one names its field."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import yaml

from solver.errors import InputError
from solver.study import DesignType, load_study, study_from_mapping


def _doc(path: Path) -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load(path.read_text())
    return data


def test_reference_study_loads(reference_study_path: Path) -> None:
    study = load_study(reference_study_path)
    assert study.design.type is DesignType.box_behnken
    assert [f.name for f in study.factors] == ["rotor_speed", "forward_speed", "clearance"]
    assert study.symbols() == ["A", "B", "C"]
    assert study.factors[0].center == 2000 and study.factors[0].half_range == 200


@pytest.mark.parametrize(
    ("mutate", "field", "reason"),
    [
        (lambda d: d["factors"][0].update(high=1700), "factors.0", "greater than low"),
        (lambda d: d["factors"][1].update(name="1bad"), "factors.1.name", "start with a letter"),
        (lambda d: d["design"].update(type="latin_cube"), "design.type", "box_behnken"),
        (lambda d: d["design"].update(center_points=-1), "design.center_points", "greater"),
        (lambda d: d["responses"][0].update(weight=20), "responses.0.weight", "less than"),
        (lambda d: d["responses"][0].update(importance=0), "responses.0.importance", "greater"),
        (lambda d: d["responses"][0].update(goal="target"), "responses.0", "target value"),
        (lambda d: d.update(colour="red"), "colour", "Extra inputs"),
        (lambda d: d["factors"].pop() and d["factors"].pop(), "design", "Box-Behnken needs 3"),
        (lambda d: d["responses"][1].update(name="clearance"), "study", "unique"),
        (lambda d: d["model"].update(order="quartic"), "model.order", "quadratic"),
    ],
)
def test_invalid_documents_name_the_field(
    reference_study_path: Path, mutate: Any, field: str, reason: str
) -> None:
    doc = copy.deepcopy(_doc(reference_study_path))
    mutate(doc)
    with pytest.raises(InputError) as exc:
        study_from_mapping(doc)
    assert exc.value.field == field
    assert reason in exc.value.message


def test_constraint_with_unknown_factor_is_refused(reference_study_path: Path) -> None:
    doc = _doc(reference_study_path)
    doc["optimizer"]["constraints"] = [{"coefficients": {"torque": 1.0}, "upper": 3}]
    with pytest.raises(InputError, match="unknown factors"):
        study_from_mapping(doc)


def test_unparseable_file_is_an_input_error(tmp_path: Path) -> None:
    bad = tmp_path / "s.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(InputError) as exc:
        load_study(bad)
    assert exc.value.field == "study"
    with pytest.raises(InputError, match="no such file"):
        load_study(tmp_path / "absent.yaml")


def test_json_and_yaml_give_the_same_study(reference_study_path: Path, tmp_path: Path) -> None:
    import json

    study = load_study(reference_study_path)
    p = tmp_path / "s.json"
    p.write_text(json.dumps(study.model_dump(mode="json")))
    assert load_study(p) == study
