"""The surrogate backend: fitted response surfaces evaluated as if they were the simulator.

Users plan with it (how long will a study take, how many runs fail, is the design good
enough for the noise they expect) and the service's tests and benchmarks run on it. The
models are either given as coefficients over coded terms (``{"Intercept": 96.6, "A": 1.2,
"A^2": -2.1}``, labels as Design-Expert prints them) or fitted by least squares to a results
CSV. Noise is seeded per run and failures per attempt, so a study replays identically,
centre-point replicates still differ from each other, and a transient failure
(``fail_retryable``) may pass when the run is retried.
"""

from __future__ import annotations

import threading
import time
import zlib
from pathlib import Path
from typing import Literal, Self

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from solver.backends.base import run_identity
from solver.data.results import read_results
from solver.design.coding import to_coded
from solver.errors import InputError, SimulationError
from solver.rsm.terms import Term, model_matrix, model_terms, parse_term
from solver.study.load import validation_error_to_input_error
from solver.study.paths import ServerPath
from solver.study.schema import Study

DEFAULT_TIME_LIMIT_S = 600.0


class SurrogateSpec(BaseModel):
    """The ``simulation`` block of a study that uses the surrogate backend."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    backend: Literal["surrogate"]
    models: dict[str, dict[str, float]] | None = Field(
        default=None, description="response -> {coded term label: coefficient}"
    )
    results_csv: ServerPath | None = Field(
        default=None, description="results table to fit each response to, by least squares"
    )
    order: Literal["linear", "2fi", "quadratic"] = "quadratic"
    noise_sd: float | dict[str, float] = Field(
        default=0.0, description="standard deviation of Gaussian noise, one or per response"
    )
    seed: int = Field(default=0, ge=0)
    cost_s: float = Field(default=0.0, ge=0, le=86400, description="wall time of one run")
    cost_mode: Literal["sleep", "cpu"] = Field(
        default="sleep", description="spend cost_s waiting, or busy on one core like a solver"
    )
    time_limit_s: float | None = Field(default=None, gt=0)
    fail_probability: float = Field(default=0.0, ge=0, le=1)
    fail_retryable: bool = False

    @model_validator(mode="after")
    def _one_source(self) -> Self:
        if (self.models is None) == (self.results_csv is None):
            raise ValueError("give exactly one of models (coefficients) or results_csv")
        sds = self.noise_sd.values() if isinstance(self.noise_sd, dict) else [self.noise_sd]
        if any(sd < 0 for sd in sds):
            raise ValueError("noise_sd must not be negative")
        return self


class SurrogateBackend:
    """Evaluates one quadratic (or lower) model per response at a design point."""

    def __init__(
        self,
        study: Study,
        spec: SurrogateSpec,
        terms: dict[str, list[Term]],
        coefficients: dict[str, NDArray[np.float64]],
    ):
        self.study = study
        self.spec = spec
        self._terms = terms
        self._beta = coefficients

    @classmethod
    def from_study(cls, study: Study) -> SurrogateBackend:
        try:
            spec = SurrogateSpec.model_validate(study.simulation or {})
        except ValidationError as err:
            e = validation_error_to_input_error(err)
            field = "simulation" if e.field in (None, "study") else f"simulation.{e.field}"
            raise InputError(e.message, field=field, hint=e.hint) from None
        names = [r.name for r in study.responses]
        if isinstance(spec.noise_sd, dict):
            unknown = sorted(set(spec.noise_sd) - set(names))
            if unknown:
                raise InputError(
                    f"noise_sd names unknown responses {unknown}", field="simulation.noise_sd"
                )
        if spec.models is not None:
            terms, beta = _from_coefficients(study, spec.models)
        else:
            assert spec.results_csv is not None
            terms, beta = _fit_csv(study, Path(spec.results_csv), spec.order)
        return cls(study, spec, terms, beta)

    @property
    def time_limit_s(self) -> float:
        if self.spec.time_limit_s is not None:
            return self.spec.time_limit_s
        return max(DEFAULT_TIME_LIMIT_S, 20.0 * self.spec.cost_s)

    def predict(self, point: dict[str, float]) -> dict[str, float]:
        """The noiseless model values at ``point`` (actual units)."""
        x = np.array([[_factor_value(point, f.name) for f in self.study.factors]])
        coded = to_coded(x, self.study.factors)
        return {
            name: float((model_matrix(coded, self._terms[name]) @ self._beta[name])[0])
            for name in self._terms
        }

    def run(
        self, point: dict[str, float], run_dir: Path, cancel: threading.Event | None = None
    ) -> dict[str, float]:
        run_dir.mkdir(parents=True, exist_ok=True)
        log = run_dir / "surrogate.log"
        name, numbered = run_identity(run_dir)
        attempt = numbered if numbered is not None else _next_attempt(run_dir)
        run_key = zlib.crc32(name.encode())
        # Failures are drawn per attempt (a transient crash may pass on retry); the noise per
        # run only, so a retried run reports what its first attempt would have.
        fails = np.random.default_rng([self.spec.seed, run_key, attempt]).random()
        rng = np.random.default_rng([self.spec.seed, run_key])
        lines = [f"surrogate run {name} attempt {attempt}: " + _fmt(point)]
        _spend(self.spec.cost_s, self.spec.cost_mode, cancel)
        if fails < self.spec.fail_probability:
            lines.append("simulated solver failure (fail_probability)")
            log.write_text("\n".join(lines) + "\n", encoding="utf-8")
            raise SimulationError(
                "the simulated solver failed",
                field="simulation.fail_probability",
                log_tail="\n".join(lines),
                retryable=self.spec.fail_retryable,
            )
        out = self.predict(point)
        for name in out:
            sd = self._noise_sd(name)
            if sd > 0:
                out[name] += float(rng.normal(0.0, sd))
        lines.append("responses: " + _fmt(out))
        log.write_text("\n".join(lines) + "\n", encoding="utf-8")
        return out

    def _noise_sd(self, response: str) -> float:
        sd = self.spec.noise_sd
        return float(sd.get(response, 0.0)) if isinstance(sd, dict) else float(sd)


def _next_attempt(run_dir: Path) -> int:
    """Count this call in the run directory: the attempt number seeds the failure draw (a
    directory per attempt carries its number in its name instead)."""
    counter = run_dir / "surrogate.attempts"
    try:
        n = int(counter.read_text(encoding="utf-8").strip() or 0) + 1
    except (OSError, ValueError):
        n = 1
    counter.write_text(f"{n}\n", encoding="utf-8")
    return n


def _factor_value(point: dict[str, float], name: str) -> float:
    if name not in point:
        raise SimulationError(f"the point has no value for factor {name!r}", retryable=False)
    return float(point[name])


def _spend(seconds: float, mode: str, cancel: threading.Event | None) -> None:
    """Take ``seconds`` of wall time, returning early with an error when cancelled."""
    if seconds <= 0:
        return
    end = time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        if mode == "cpu":
            _burn(min(left, 0.05))
        elif cancel is not None:
            cancel.wait(min(left, 0.05))
        else:
            time.sleep(min(left, 0.05))
        if cancel is not None and cancel.is_set():
            raise SimulationError("the run was cancelled", retryable=False)


def _burn(seconds: float) -> None:
    end = time.perf_counter() + seconds
    x = 0.0
    while time.perf_counter() < end:
        x = (x + 1.000001) * 0.999999


def _from_coefficients(
    study: Study, models: dict[str, dict[str, float]]
) -> tuple[dict[str, list[Term]], dict[str, NDArray[np.float64]]]:
    symbols = study.symbols()
    names = [r.name for r in study.responses]
    missing = [n for n in names if n not in models]
    unknown = sorted(set(models) - set(names))
    if missing or unknown:
        raise InputError(
            f"models must give every response: missing {missing}, unknown {unknown}",
            field="simulation.models",
        )
    terms: dict[str, list[Term]] = {}
    beta: dict[str, NDArray[np.float64]] = {}
    for name in names:
        ts: list[Term] = []
        bs: list[float] = []
        for label, value in models[name].items():
            try:
                t = parse_term(label, symbols)
            except ValueError as err:
                raise InputError(
                    str(err), field=f"simulation.models.{name}.{label}",
                    hint=f"terms over the factor symbols {symbols}, e.g. Intercept, A, AB, A^2",
                ) from None
            if sum(t) > 2:
                raise InputError(
                    f"term {label!r} is above second order",
                    field=f"simulation.models.{name}.{label}",
                )
            if t in ts:
                raise InputError(
                    f"term {label!r} is given twice", field=f"simulation.models.{name}.{label}"
                )
            ts.append(t)
            bs.append(float(value))
        terms[name] = ts
        beta[name] = np.asarray(bs)
    return terms, beta


def _fit_csv(
    study: Study, path: Path, order: str
) -> tuple[dict[str, list[Term]], dict[str, NDArray[np.float64]]]:
    table = read_results(path, study)
    k = len(study.factors)
    ts = model_terms(k, order)
    terms: dict[str, list[Term]] = {}
    beta: dict[str, NDArray[np.float64]] = {}
    for r in study.responses:
        ok = table.observed(r.name)
        x = model_matrix(table.coded[ok], ts)
        if int(ok.sum()) < len(ts) or np.linalg.matrix_rank(x) < len(ts):
            raise InputError(
                f"{int(ok.sum())} runs with {r.name} cannot fit the {order} model "
                f"({len(ts)} terms)",
                field="simulation.results_csv",
                hint="a lower order, or more runs",
            )
        b, *_ = np.linalg.lstsq(x, table.responses[r.name][ok], rcond=None)
        terms[r.name] = list(ts)
        beta[r.name] = np.asarray(b, dtype=float)
    return terms, beta


def _fmt(values: dict[str, float]) -> str:
    return ", ".join(f"{k}={v:.6g}" for k, v in values.items())
