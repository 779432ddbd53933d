"""The ``sweep:`` block of an experiment file: grids, random draws, metrics; the runs it expands to.

A sweep is many runs of one experiment, each with some fields set by their path
(the path syntax of ``--set``: ``controller.bandwidth``, ``robot.payload.mass``,
``disturbances.0.time``). The runs are the Cartesian product of the ``grid``
values; with ``random`` each grid point is run ``samples`` times, draw ``i``
taking its values from ``np.random.default_rng([seed, i])`` in the order the
draws are written, so every grid point sees the same draws (common random
numbers) and a draw does not depend on how many samples there are.

Each run has a ``run_id``: a hash of its parameters (the values it sets, and
its draw number), the same on every machine and in every order. A sweep's
*definition hash* covers the whole file (the experiment and the sweep block):
resuming into a folder written by another definition is refused. Each run's
*experiment key* (:func:`experiment_key`) says what the run is: its record
carries it, and a record is reused only for the run it names, made from the
same experiment and measured the same way.

Limits (each checked before anything is built: see docs/sweeps.md): at most
:data:`MAX_RUNS` runs and :data:`MAX_CHECKED_VALUES` grid and choice values;
a draw's range must be one float64 (or numpy's int64) holds.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["SweepBlock", "Run", "METRICS", "expand", "definition_hash", "run_id", "experiment_key",
           "MAX_RUNS", "MAX_CHECKED_VALUES"]

# Planning holds every run in memory (about 1.3 kB each) and takes 20-60 us per run to expand (a draw's
# generator is the larger part); every run is one record file in runs/. At 1e5 runs that is ~6 s and
# ~150 MB before the first run starts, and hours of compute at ~12 runs/s per core: past it, a sweep is
# more likely a typo (a 3000 x 3000 grid) than a plan; a larger study is several sweeps (a seed each).
MAX_RUNS = 100_000
# Every grid value and choice value is checked against the schema before anything runs, ~1 ms each
# (a whole experiment is validated per value): 5000 values is ~5 s of checks.
MAX_CHECKED_VALUES = 5_000
_INT64 = (-(2 ** 63), 2 ** 63 - 1)  # numpy's integers() draws int64
_NORMAL_REACH = 100.0  # a standard normal draw of numpy's ziggurat is below ~14 in size: 100 std is safe

#: The metrics a run can report: name -> (unit, meaning). Joint-wise figures are the worst joint's.
METRICS: dict[str, tuple[str, str]] = {
    "rms_error": ("rad", "RMS of e = q - q_des, worst joint"),
    "max_error": ("rad", "max |e|, worst joint"),
    "final_error": ("rad", "|e| at the last sample, worst joint"),
    "settling_time": ("s", "time to stay within 2 % of the error's largest distance from its final value (0: never left), worst joint; "
                      "nan: a joint's error was not finite"),
    "overshoot": ("rad", "how far a joint went past its final target, worst joint"),
    "saturation": ("-", "fraction of the samples at which some joint was at a limit"),
    "effort": ("N^2 m^2 s", "integral of |u|^2 dt, summed over the joints"),
    "energy": ("J", "integral of |u qd| dt, summed over the joints: the mechanical energy the actuators handle"),
    "peak_torque": ("N m", "max |u| over the joints"),
}
_DEFAULT_METRICS = ["rms_error", "max_error", "settling_time", "saturation", "effort", "energy"]


class _Block(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, validate_default=True)


class UniformDraw(_Block):
    """Uniform on [low, high)."""

    dist: Literal["uniform"] = Field(description="uniform [-]")
    low: float = Field(description="lower end [the field's unit]")
    high: float = Field(description="upper end, > low, with high - low below 1.8e308 [the field's unit]")

    @model_validator(mode="after")
    def _order(self):
        if not self.high > self.low:
            raise ValueError(f"high: expected a value above low = {self.low}, got {self.high}")
        if not math.isfinite(self.high - self.low):
            raise ValueError(f"high: expected high - low to be a float64 (below 1.8e308), got high - low = "
                             f"{self.high} - {self.low} = inf")
        return self


class LogUniformDraw(_Block):
    """log(x) uniform on [log low, log high): every decade equally likely."""

    dist: Literal["log_uniform"] = Field(description="log-uniform [-]")
    low: float = Field(gt=0, description="lower end, > 0 [the field's unit]")
    high: float = Field(gt=0, description="upper end, > low [the field's unit]")

    @model_validator(mode="after")
    def _order(self):
        if not self.high > self.low:
            raise ValueError(f"high: expected a value above low = {self.low}, got {self.high}")
        return self


class NormalDraw(_Block):
    """Gaussian with a mean and a standard deviation."""

    dist: Literal["normal"] = Field(description="normal [-]")
    mean: float = Field(description="mean [the field's unit]")
    std: float = Field(gt=0, description="standard deviation, > 0, with |mean| + 100 std below 1.8e308 "
                       "[the field's unit]")

    @model_validator(mode="after")
    def _reach(self):
        if not math.isfinite(abs(self.mean) + _NORMAL_REACH * self.std):
            raise ValueError(f"std: expected |mean| + {_NORMAL_REACH:g} std to be a float64 (below 1.8e308), "
                             f"got mean = {self.mean}, std = {self.std}")
        return self


class IntegerDraw(_Block):
    """Uniform on the integers low, ..., high (both included): seeds, counts."""

    dist: Literal["integer"] = Field(description="uniform integers [-]")
    low: int = Field(description="smallest, >= -2**63 [-]")
    high: int = Field(description="largest, >= low, <= 2**63 - 1 [-]")

    @model_validator(mode="after")
    def _order(self):
        for name in ("low", "high"):
            value = getattr(self, name)
            if not _INT64[0] <= value <= _INT64[1]:
                raise ValueError(f"{name}: expected an integer numpy can draw (int64: -2**63 to 2**63 - 1), "
                                 f"got {value}")
        if self.high < self.low:
            raise ValueError(f"high: expected a value >= low = {self.low}, got {self.high}")
        return self


class ChoiceDraw(_Block):
    """One of a list of values, equally likely."""

    dist: Literal["choice"] = Field(description="one of values [-]")
    values: list[Any] = Field(min_length=1, description="the values (any YAML value a field takes) [-]")


DRAWS = (UniformDraw, LogUniformDraw, NormalDraw, IntegerDraw, ChoiceDraw)
Draw = Annotated[Union[DRAWS], Field(discriminator="dist")]  # type: ignore[valid-type]


class RandomBlock(_Block):
    """Monte Carlo: ``samples`` draws of every field in ``draws``."""

    samples: int = Field(ge=1, le=MAX_RUNS, description=f"how many draws, at most {MAX_RUNS} [-]")
    seed: int = Field(0, ge=0, description="seeds the draws (not the experiment's own seed) [-]")
    draws: dict[str, Draw] = Field(min_length=1, description="field path -> distribution (`dist`: uniform, "
                                   "log_uniform, normal, integer, choice) [-]")


class SweepBlock(_Block):
    """Many runs of this experiment: a grid, random draws, or both; what to measure in each."""

    grid: dict[str, list[Any]] = Field(default_factory=dict, description="field path (as for `--set`) -> the "
                                       "values it takes; the runs are every combination [-]")
    random: RandomBlock | None = Field(None, description="random draws; with a grid, every grid point is run "
                                       "with every draw [-]")
    metrics: list[Literal[tuple(METRICS)]] = Field(  # type: ignore[valid-type]
        default_factory=lambda: list(_DEFAULT_METRICS), min_length=1,
        description=f"what each run reports, from: {', '.join(METRICS)} (units in docs/sweeps.md) [-]")
    success: dict[Literal[tuple(METRICS)], float] = Field(  # type: ignore[valid-type]
        default_factory=dict, description="a run succeeds when it reaches its end and each of these metrics "
        "is at most its bound, e.g. `{max_error: 0.001}` [metric's unit]")
    worst: Literal[tuple(METRICS)] | None = Field(  # type: ignore[valid-type]
        None, description="the metric that ranks the worst runs in the report; default the first metric [-]")

    @model_validator(mode="after")
    def _check(self):
        if not self.grid and self.random is None:
            raise ValueError("expected a grid, random draws, or both")
        for path, values in self.grid.items():
            if not values:
                raise ValueError(f"grid.{path}: expected at least one value, got []")
            try:
                seen = [json.dumps(v, sort_keys=True, allow_nan=False) for v in values]
            except ValueError:
                raise ValueError(f"grid.{path}: expected finite values, got {values!r:.60}") from None
            if len(set(seen)) != len(seen):
                raise ValueError(f"grid.{path}: a value is given twice ({values!r:.60}); runs must differ")
        if self.random is not None:
            for path, spec in self.random.draws.items():
                try:
                    json.dumps(getattr(spec, "values", None), allow_nan=False)
                except ValueError:
                    raise ValueError(f"random.draws.{path}.values: expected finite values") from None
            both = set(self.grid) & set(self.random.draws)
            if both:
                raise ValueError(f"random.draws: {sorted(both)[0]} is also in grid; a field is swept one way")
        # counted from the axis lengths, before anything is built: a refusal takes milliseconds
        size = self.size
        if size > MAX_RUNS:
            shape = " x ".join(str(len(v)) for v in self.grid.values())
            if self.random is not None:
                shape = f"{shape} grid points x {self.random.samples} draws" if shape else \
                    f"{self.random.samples} draws"
            raise ValueError(f"expected at most {MAX_RUNS} runs (docs/sweeps.md: split a larger study into "
                             f"several sweeps), got {size} ({shape})")
        checked = sum(len(v) for v in self.grid.values()) + sum(
            len(d.values) for d in (self.random.draws.values() if self.random else ()) if d.dist == "choice")
        if checked > MAX_CHECKED_VALUES:
            raise ValueError(f"expected at most {MAX_CHECKED_VALUES} grid and choice values in all (each is "
                             f"checked before the sweep runs; docs/sweeps.md), got {checked}")
        return self

    @property
    def parameters(self) -> list[str]:
        """The swept field paths, grid first, then draws; plus ``sample`` for random sweeps."""
        out = list(self.grid)
        if self.random is not None:
            out += ["sample", *self.random.draws]
        return out

    @property
    def size(self) -> int:
        """How many runs."""
        return math.prod(len(v) for v in self.grid.values()) * (self.random.samples if self.random else 1)


@dataclass(frozen=True)
class Run:
    """One run of a sweep.

    Attributes
    ----------
    index : int
        Its place in the sweep (grid order, then draw).
    run_id : str
        12 hex digits of a hash of ``parameters``.
    parameters : dict
        Field path -> value (and ``sample``: the draw number, for random sweeps).
    """

    index: int
    run_id: str
    parameters: dict[str, Any]

    @property
    def assignments(self) -> list[tuple[str, Any]]:
        """(path, value) to set in the experiment (``sample`` is not a field)."""
        return [(k, v) for k, v in self.parameters.items() if k != "sample"]

    def experiment(self, key: str) -> str:
        """This run's experiment key: 16 hex digits of the SHA-256 of the shared ``key`` and its assignments.

        Two runs with the same key ran the same experiment (the file's, with the same fields set to the same
        values, in the same order) measured the same way; the key is computed in microseconds, so a resume
        checks every record with it.

        Parameters
        ----------
        key : str
            :func:`experiment_key` of the sweep.

        Returns
        -------
        str
        """
        return hashlib.sha256(f"{key}:{_canonical(self.assignments)}".encode()).hexdigest()[:16]


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)


def run_id(parameters: dict[str, Any]) -> str:
    """The stable id of a run: 12 hex digits of the SHA-256 of its parameters as canonical JSON.

    Parameters
    ----------
    parameters : dict
        Field path -> plain value.

    Returns
    -------
    str
    """
    return hashlib.sha256(_canonical(parameters).encode()).hexdigest()[:12]


def definition_hash(data: dict[str, Any]) -> str:
    """16 hex digits of the SHA-256 of the whole experiment file (with its sweep block) as canonical JSON.

    Parameters
    ----------
    data : dict
        The parsed file, after ``--set``.

    Returns
    -------
    str
    """
    return hashlib.sha256(_canonical(data).encode()).hexdigest()[:16]


def experiment_key(data: dict[str, Any], metrics, success: dict[str, float]) -> str:
    """The part of every run's experiment key that the runs share: hex SHA-256 of the experiment and its measure.

    Parameters
    ----------
    data : dict
        The parsed file, after ``--set`` (its ``sweep`` block is left out: only ``metrics`` and
        ``success`` of it change what a run records).
    metrics : sequence of str
    success : dict
        Metric -> bound.

    Returns
    -------
    str
        64 hex digits; :meth:`Run.experiment` completes it for one run.
    """
    base = {k: v for k, v in data.items() if k != "sweep"}
    return hashlib.sha256(_canonical({"experiment": base, "metrics": list(metrics), "success": success})
                          .encode()).hexdigest()


def _draw(spec, rng: np.random.Generator) -> Any:
    if spec.dist == "uniform":
        return float(rng.uniform(spec.low, spec.high))
    if spec.dist == "log_uniform":
        return float(math.exp(rng.uniform(math.log(spec.low), math.log(spec.high))))
    if spec.dist == "normal":
        return float(rng.normal(spec.mean, spec.std))
    if spec.dist == "integer":
        return int(rng.integers(spec.low, spec.high, endpoint=True))
    return copy.deepcopy(spec.values[int(rng.integers(len(spec.values)))])


def draws(block: SweepBlock) -> list[dict[str, Any]]:
    """The random part of each run (``sample`` and the drawn values), or one empty dict without draws."""
    if block.random is None:
        return [{}]
    out = []
    for i in range(block.random.samples):
        rng = np.random.default_rng([block.random.seed, i])
        values: dict[str, Any] = {"sample": i}
        for path, spec in block.random.draws.items():
            value = _draw(spec, rng)
            if isinstance(value, float) and not math.isfinite(value):  # the schema's bounds make this unlikely
                raise ValueError(f"sweep.random.draws.{path}: draw {i} is {value} (not a float64); "
                                 "expected a narrower distribution")
            values[path] = value
        out.append(values)
    return out


def expand(block: SweepBlock) -> list[Run]:
    """Every run of a sweep, in order (grid points in row-major order, each with every draw).

    Parameters
    ----------
    block : SweepBlock

    Returns
    -------
    list of Run
    """
    paths = list(block.grid)
    random_part = draws(block)
    runs = []
    for combo in itertools.product(*(block.grid[p] for p in paths)):
        for extra in random_part:
            params = {**dict(zip(paths, copy.deepcopy(list(combo)))), **extra}
            runs.append(Run(len(runs), run_id(params), params))
    return runs


def apply_run(data: dict[str, Any], run: Run) -> dict[str, Any]:
    """A copy of the experiment data with the run's fields set (``--set`` semantics) and no sweep block.

    Parameters
    ----------
    data : dict
        The parsed file.
    run : Run

    Returns
    -------
    dict
    """
    from ._build import apply_override

    out = copy.deepcopy(data)
    out.pop("sweep", None)
    for path, value in run.assignments:
        apply_override(out, f"{path}={_canonical(value)}")
    return out
