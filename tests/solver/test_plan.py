"""The cost model and ``demdoe plan``: fit, estimate, schedule, deadline, bad input."""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path

import pytest

from solver.cli import plan_commands
from solver.cli.main import main
from solver.dem.cost import CostModel, estimate, fit, load_model
from solver.dem.model.plan import plan_run
from solver.dem.model.spec import RunSpec
from solver.dem.parallel import decompose, max_ranks
from solver.errors import InputError

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "examples" / "chopper_smoke_study.yaml"


def _model_file(tmp_path: Path, **over: object) -> Path:
    doc = {"schema": "demdoe.cost-model/2", "rates": {"smoke": 1.0e6, "bench": 2.0e6},
           "serial_fractions": {"smoke": 0.25}, "overhead_s": 3.0, "source": "test"}
    doc.update(over)
    path = tmp_path / "cost.json"
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize("a", [0.3, 1.7])  # 1.7: two ranks slower than one, as at smoke
def test_fit_recovers_the_rates_and_serial_share_it_was_made_with(a: float) -> None:
    rate = 1.5e6
    runs = []
    for w in (2.0e7, 3.0e7):
        t1 = w / rate
        runs.append({"fidelity": "smoke", "ranks": 1, "particle_steps": w, "liggghts_s": t1,
                     "wall_s": t1 + 2.0})
        runs.append({"fidelity": "smoke", "ranks": 2, "particle_steps": w,
                     "liggghts_s": t1 * (1 + a) / 2, "wall_s": t1 * (1 + a) / 2 + 2.5})
    model = fit(runs, "synthetic")
    assert model.rates["smoke"] == pytest.approx(rate, rel=1e-12)
    assert model.serial_fractions == {"smoke": pytest.approx(a, rel=1e-12)}
    assert model.overhead_s == pytest.approx(2.0)
    assert model.speedup(2, "smoke") == pytest.approx(2 / (1 + a))
    # bench has no runs: it takes smoke's share (the nearest measured), and says so
    assert model.serial_fraction_for("bench") == (pytest.approx(a, rel=1e-12), "smoke")
    with pytest.raises(InputError):
        fit([r for r in runs if r["ranks"] == 2], "no serial runs")


def test_estimate_is_work_over_rate_times_amdahl(tmp_path: Path) -> None:
    model = load_model(_model_file(tmp_path))
    spec = RunSpec(rotor_speed_rpm=2000, forward_speed_m_s=1.0, clearance_cm=10, cores=2)
    plan = plan_run(spec)
    # independent: straws fed over the run x spheres per straw x steps
    work = (plan.feed_rate_stems_s * plan.steps * plan.time_step_s + 1) \
        * plan.chain.sphere_count * plan.steps
    e = estimate(spec, model)
    assert e.ranks == 2 and e.particle_steps == pytest.approx(work)
    assert e.wall_s == pytest.approx(3.0 + work / (1.0e6 * 2 / 1.25))
    assert e.core_hours == pytest.approx(e.wall_s * 2 / 3600)
    # the study preset has no measured rate: the nearest in sphere size is used, and said
    study = estimate(spec.model_copy(update={"fidelity": "study", "cores": None}), model)
    # smoke and bench share a sphere size; bench is the nearer in width
    assert study.rate_fidelity == "bench" and study.ranks == 32
    assert study.scaling_fidelity == "smoke"  # the one fidelity with a measured share
    assert study.wall_s == pytest.approx(
        3.0 + study.particle_steps / (2.0e6 * 32 / (1 + 0.25 * 31)))


def test_each_fidelity_has_its_own_serial_share() -> None:
    """A small deck's second rank can cost more than it saves while a wider deck's pays: one
    share for all would get one of them wrong."""
    runs = []
    for name, a in (("smoke", 1.7), ("bench", 0.4)):
        w, rate = 3.0e7, 3.0e6
        runs.append({"fidelity": name, "ranks": 1, "particle_steps": w, "liggghts_s": w / rate,
                     "wall_s": w / rate + 1.0})
        runs.append({"fidelity": name, "ranks": 2, "particle_steps": w,
                     "liggghts_s": w / rate * (1 + a) / 2, "wall_s": w / rate * (1 + a) / 2 + 1.0})
    model = fit(runs, "synthetic")
    assert model.speedup(2, "smoke") == pytest.approx(2 / 2.7)
    assert model.speedup(2, "bench") == pytest.approx(2 / 1.4)
    assert model.serial_fraction_for("study") == (pytest.approx(0.4), "bench")


def test_a_model_file_of_the_old_schema_or_a_bad_share_is_refused(tmp_path: Path) -> None:
    for over in ({"schema": "demdoe.cost-model/1"}, {"serial_fractions": {"smoke": -0.5}},
                 {"serial_fractions": {"nowhere": 0.5}}):
        with pytest.raises(InputError) as caught:
            load_model(_model_file(tmp_path, **over))
        assert caught.value.field == "cost_model"


def test_a_chamber_too_narrow_for_the_ranks_is_refused() -> None:
    plan = plan_run(RunSpec(rotor_speed_rpm=2000, forward_speed_m_s=1.0, clearance_cm=10))
    most = max_ranks(plan)
    assert decompose(plan, most).grid == (1, most, 1)
    with pytest.raises(InputError) as caught:
        decompose(plan, most + 1)
    assert caught.value.field == "cores" and str(most) in caught.value.message


def test_schedule_places_longest_first() -> None:
    # 5 -> a, 4 -> b, 3 -> b (7), 3 -> a (8), 3 -> b (10); the optimum {5,4} {3,3,3} is 9
    assert plan_commands.schedule([5, 4, 3, 3, 3], 2) == 10
    assert plan_commands.schedule([1.0] * 6, 3) == 2.0
    assert plan_commands.schedule([7.0], 4) == 7.0


def test_deadline_is_the_next_such_time() -> None:
    now = dt.datetime(2026, 12, 21, 20, 0, tzinfo=dt.UTC)
    assert plan_commands.parse_deadline("07:00", now) == now.replace(day=22, hour=7)
    assert plan_commands.parse_deadline("21:30", now) == now.replace(hour=21, minute=30)
    with pytest.raises(InputError) as caught:
        plan_commands.parse_deadline("7 am", now)
    assert caught.value.field == "--deadline"


def test_plan_of_the_smoke_study(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    path = _model_file(tmp_path)
    monkeypatch.setattr("solver.dem.cost.MODEL_FILE", path)
    doc = plan_commands.plan_study(STUDY, cores=4, nodes=2, model_path=path)
    assert len(doc["runs"]) == 9 and doc["concurrent_runs"] == 8  # 4 one-rank runs a node
    walls = [r["wall_s"] for r in doc["runs"]]
    assert doc["study_wall_s"] == pytest.approx(plan_commands.schedule(walls, 8))
    assert max(walls) < doc["study_wall_s"] <= 2 * max(walls)
    assert main(["plan", str(STUDY), "--cores", "2", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["concurrent_runs"] == 2
    # a deadline one minute away cannot hold nine runs of this length on two cores
    soon = (dt.datetime.now(dt.UTC) + dt.timedelta(minutes=1)).strftime("%H:%M")
    monkeypatch.setattr("solver.dem.cost.MODEL_FILE", _model_file(tmp_path, rates={
        "smoke": 1.0e4}))
    assert main(["plan", str(STUDY), "--cores", "2", "--deadline", soon]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--deadline" in err[0]


def test_plan_says_what_its_study_fidelity_figures_rest_on(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """Measured at the fidelity, 32 ranks are still an extrapolation from 2; not measured,
    the rate and the share are another fidelity's. The output says which, and the model's
    source (where a window-measured rate says so)."""
    measured = _model_file(tmp_path, rates={"smoke": 1.0e6, "study": 1.2e7},
                           serial_fractions={"smoke": 1.5, "study": 0.1},
                           source="bench.scale, study from its first 1500 steps")
    monkeypatch.setattr("solver.dem.cost.MODEL_FILE", measured)
    assert main(["plan", str(STUDY), "--fidelity", "study", "--cores", "32"]) == 0
    out = capsys.readouterr().out
    assert "Amdahl's law carried past them" in out and "32 ranks" in out
    assert "no rate measured" not in out and "no 1- against 2-rank" not in out
    assert "cost model: bench.scale, study from its first 1500 steps" in out
    monkeypatch.setattr("solver.dem.cost.MODEL_FILE", _model_file(tmp_path))
    assert main(["plan", str(STUDY), "--fidelity", "study", "--cores", "32"]) == 0
    out = capsys.readouterr().out
    assert "no rate measured at study; used the rate of bench" in out
    assert "no 1- against 2-rank runs measured at study" in out
    assert "Amdahl's law carried past them" not in out


def test_plan_refuses_runs_larger_than_a_node(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    study = tmp_path / "study.yaml"
    study.write_text(STUDY.read_text().replace(
        "simulation:\n  fidelity: smoke\n",
        "simulation:\n  fidelity: smoke\n  run: {cores: 3}\n"))
    with pytest.raises(InputError) as caught:
        plan_commands.plan_study(study, cores=2, nodes=1, model_path=_model_file(tmp_path))
    assert caught.value.field == "--cores"


def test_the_shipped_model_loads() -> None:
    model = load_model()
    assert isinstance(model, CostModel) and "smoke" in model.rates
    assert model.serial_fractions and min(model.serial_fractions.values()) >= 0.0


def test_a_study_asking_more_ranks_than_its_chamber_takes_is_refused() -> None:
    import yaml

    from solver.backends import get_backend
    from solver.study import study_from_mapping

    doc = yaml.safe_load(STUDY.read_text())
    doc["simulation"]["run"] = {"cores": 9}
    with pytest.raises(InputError) as caught:
        get_backend(study_from_mapping(doc))
    assert caught.value.field == "simulation.run.cores"
    assert "at most 5" in caught.value.message
    doc["simulation"]["run"] = {"cores": 2}
    point = {"rotor_speed": 2000.0, "forward_speed": 1.0, "clearance": 10.0}
    assert get_backend(study_from_mapping(doc)).cores(point) == 2  # type: ignore[attr-defined]
