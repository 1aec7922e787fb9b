"""Campaign settings and tasks: what a campaign runs (every controller on the same seeds and
initial errors) and which controller labels it accepts."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from offboard_fxt.cliargs import SEED_MAX
from offboard_fxt.errors import UserError
from offboard_fxt.fieldspec import FieldSpec
from offboard_fxt.mission.fields import THRUST_MAX_N
from offboard_fxt.sim.scenario import SIM_CONTROL_RATE, SIM_DURATION

#: Controller labels a campaign accepts: the factory's names plus ``geometric-obs`` (the
#: geometric controller with the observer's estimate fed forward).
VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "geometric-obs": ("geometric", {"use_observer": True}),
}

def controller_labels() -> tuple[str, ...]:
    """Every controller name the command line accepts (``sim --controller`` and ``campaign
    --controllers``): the factory's names plus the :data:`VARIANTS`."""
    from offboard_fxt.control.config import CONTROLLER_NAMES

    return tuple(CONTROLLER_NAMES) + tuple(VARIANTS)


def resolve_label(label: str) -> tuple[str, dict[str, Any] | None]:
    """(factory name, gains or None) of a controller label."""
    return VARIANTS.get(label, (label, None))


#: Initial-error magnitudes of ``--ic-spread``: four decades [m].
IC_SPREAD_RANGE_M = (1e-2, 1e2)

_CASES = ("none", "1", "2")

# --------------------------------------------------------------------------- settings
#: Range of each numeric setting (the command line's options take the same bounds).
CAMPAIGN_FIELDS: dict[str, FieldSpec] = {
    "duration_s": SIM_DURATION,
    "seed": FieldSpec("seed", "number", "", 1, minimum=0, maximum=SEED_MAX,
                      description="Seed of run 0 (run i uses seed + i)."),
    "ic_error_m": FieldSpec("ic_error_m", "number", "m", 0.5, minimum=0.0,
                            maximum=IC_SPREAD_RANGE_M[1],
                            description="Half-width of the uniform initial error per axis."),
    "ic_spread": FieldSpec("ic_spread", "number", "", 0, minimum=0, maximum=100,
                           description="Number of initial-error magnitudes (0 = plain campaign)."),
    "latency_ms": FieldSpec("latency_ms", "number", "ms", 0.0, minimum=0.0, maximum=1000.0,
                            description="Age of the state the controller sees."),
    "control_rate_hz": SIM_CONTROL_RATE,
    "dt_s": FieldSpec("dt_s", "number", "s", 1e-3, exclusive_minimum=0.0, maximum=0.01,
                      description="Plant / attitude-loop step."),
    "thrust_max_n": FieldSpec("thrust_max_n", "number", "N", None, exclusive_minimum=0.0,
                              maximum=THRUST_MAX_N, description="Thrust ceiling of the guards."),
}
_INTEGER_FIELDS = ("seed", "ic_spread")
_FLAGS = {"duration_s": "--duration", "seed": "--seed", "ic_error_m": "--ic-error",
          "ic_spread": "--ic-spread", "latency_ms": "--latency-ms",
          "control_rate_hz": "--control-rate", "thrust_max_n": "--thrust-max"}

RUNS_MAX = 100_000
"""Largest number of runs per controller of one campaign."""


@dataclass(frozen=True)
class CampaignSpec:
    """Settings of a campaign (everything that changes a run's result).

    Attributes
    ----------
    case : {"none", "1", "2"}
        Disturbance case of control-law.md section 13.
    duration_s : float
        Simulated time per run [s].
    seed : int
        Seed of run 0; run ``i`` uses ``seed + i``.
    ic_error_m : float
        Half-width of the uniform random initial position error per axis [m]
        (0.5 matches the paper's initial errors of 0.5 m per axis).
    ic_spread : int
        0 for a plain campaign; ``M > 0`` for ``M`` initial-error magnitudes log-spaced over
        :data:`IC_SPREAD_RANGE_M`, in random directions.
    latency_ms : float
        Age of the state the controller sees [ms] (telemetry + processing delay, lumped).
    control_rate_hz : float
        Position-loop rate [Hz].
    dt_s : float
        Plant / attitude-loop step [s].
    thrust_max_n : float or None
        Collective thrust ceiling of the shared guards (:class:`~offboard_fxt.control.config.Limits`)
        for every controller that uses them [N]; None = the default (unlimited, as in the paper's
        model). ``pid`` keeps PX4's own ``MPC_THR_MAX`` (39.2 N on the paper body).
    """

    case: str = "2"
    duration_s: float = 20.0
    seed: int = 1
    ic_error_m: float = 0.5
    ic_spread: int = 0
    latency_ms: float = 0.0
    control_rate_hz: float = 250.0
    dt_s: float = 1e-3
    thrust_max_n: float | None = None

    def __post_init__(self) -> None:
        if str(self.case) not in _CASES:
            raise UserError(f"--case: expected one of none, 1, 2, got {self.case!r}")
        object.__setattr__(self, "case", str(self.case))
        for name, spec in CAMPAIGN_FIELDS.items():
            v = getattr(self, name)
            if v is None and name == "thrust_max_n":
                continue
            bad = isinstance(v, bool) or not isinstance(v, int | float)
            if not bad:
                try:
                    bad = not (math.isfinite(float(v)) and spec.in_range(float(v)))
                except OverflowError:
                    bad = True
            if bad or (spec.name in _INTEGER_FIELDS and v != int(v)):
                raise UserError(f"{_FLAGS.get(name, name)}: expected {spec.range_text()}, found {v!r}")

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping (for ``campaign.json``)."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class RunTask:
    """One run to simulate (picklable: sent to worker processes or Dask workers).

    Attributes
    ----------
    controller : str
        Controller label (factory name or a :data:`VARIANTS` key).
    index : int
        Run index within the campaign (the same index = the same seed for every controller).
    level : int
        Initial-error magnitude index in ``ic_spread`` campaigns (0 otherwise).
    seed : int
        Disturbance and initial-error seed.
    ic_error_enu_m : tuple of 3 floats
        Initial position minus reference position at t = 0 [m].
    spec : CampaignSpec
        The campaign settings.
    """

    controller: str
    index: int
    level: int
    seed: int
    ic_error_enu_m: tuple[float, float, float]
    spec: CampaignSpec

    @property
    def key(self) -> str:
        """File stem of the finished run (``NNNNN`` or ``LL-NNNNN``)."""
        return f"{self.index:05d}" if not self.spec.ic_spread else f"{self.level:02d}-{self.index:05d}"


def ic_spread_magnitudes(m: int) -> np.ndarray:
    """``m`` initial-error magnitudes log-spaced over :data:`IC_SPREAD_RANGE_M` [m]."""
    lo, hi = IC_SPREAD_RANGE_M
    if m == 1:
        return np.array([lo])
    return np.logspace(math.log10(lo), math.log10(hi), m)


def initial_error(spec: CampaignSpec, seed: int, level: int = 0) -> np.ndarray:
    """Initial position error of run ``seed`` [m], the same for every controller.

    Plain campaigns: uniform in ``[-ic_error_m, ic_error_m]^3``. ``ic_spread`` campaigns:
    magnitude ``ic_spread_magnitudes(M)[level]`` along a uniformly random direction.
    Drawn from its own stream (``SeedSequence([seed, 7, level])``), independent of the
    disturbance's ``default_rng(seed)``.
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7, int(level)]))
    if spec.ic_spread:
        u = rng.standard_normal(3)
        u /= float(np.linalg.norm(u))
        return ic_spread_magnitudes(spec.ic_spread)[level] * u
    return rng.uniform(-spec.ic_error_m, spec.ic_error_m, 3)


def make_tasks(controllers: Sequence[str], runs: int, spec: CampaignSpec) -> list[RunTask]:
    """Every (controller, level, run) of the campaign, run-major so partial results stay
    balanced across controllers."""
    levels = range(spec.ic_spread) if spec.ic_spread else range(1)
    tasks = []
    for level in levels:
        for i in range(runs):
            seed = spec.seed + i
            e0 = tuple(float(v) for v in initial_error(spec, seed, level))
            for c in controllers:
                tasks.append(RunTask(c, i, level, seed, e0, spec))
    return tasks


def check_controllers(names: Iterable[str]) -> list[str]:
    """Validate controller labels (UserError listing the valid ones)."""
    valid = list(controller_labels())
    out = []
    for n in names:
        n = n.strip()
        if not n:
            continue
        if n not in valid:
            raise UserError(f"--controllers: unknown controller {n!r}; expected some of {', '.join(valid)}")
        if n not in out:
            out.append(n)
    if not out:
        raise UserError("--controllers: give at least one controller")
    return out

