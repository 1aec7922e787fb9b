"""Monte Carlo campaigns: many disturbance realisations and initial errors, every controller on
the same seeds, run in parallel (local processes or a Dask cluster), resumable, summarised.

One *run* is one controller flying the paper's scenario (control-law.md section 13: spiral
reference, paper body, attitude loop) from a random initial position error under one seeded
disturbance realisation, simulated by :func:`offboard_fxt.sim.closed_loop.run_closed_loop` and
scored by the metrics of section 14. Run ``i`` of a campaign uses disturbance seed ``seed + i``
and an initial error drawn from the same seed, for every controller.

Layout of a campaign directory::

    campaign.json          settings (a restart with other settings is refused)
    runs/<ctrl>/NNNNN.json one finished run (written atomically; skipped on restart)
    runs.csv               one row per run
    summary.json / .md     median, p90 and worst of each metric per controller
    boxplots.png           distribution of each metric per controller
    settling_cdf.png       empirical CDF of the position settling time
    ic_spread.{json,md,png} settling time against initial error (``ic_spread`` campaigns)
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from offboard_fxt.errors import UserError
from offboard_fxt.types import AttitudeThrustCommand, Reference, VehicleState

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


SETTLE_MIN_DWELL_S = 1.0
"""A run counts as settled only if its error stays inside the band for at least this long before
the end of the run [s]. A settling time within the last second (19.96 s of a 20 s run for a
controller that crosses the band while oscillating) says the run ended, not that it settled."""


def settled_or_never(settle_s: Any, duration_s: float) -> float | None:
    """``settle_s`` if the run then stayed in the band for :data:`SETTLE_MIN_DWELL_S` before its
    end at ``duration_s`` [s], else None (never settled)."""
    if settle_s is None or not math.isfinite(float(settle_s)):
        return None
    return float(settle_s) if float(settle_s) <= duration_s - SETTLE_MIN_DWELL_S + 1e-9 else None


#: Metrics summarised (all "lower is better"), with their unit for tables.
SUMMARY_METRICS: dict[str, str] = {
    "settle_time_pos_s": "s",
    "rmse_pos_m": "m",
    "peak_pos_m": "m",
    "iae_pos": "m s",
    "rmse_att_rad": "rad",
    "chatter_index": "N m/s",
    "max_abs_torque": "N m",
    "energy_torque": "N^2 m^2 s",
}

#: Initial-error magnitudes of ``--ic-spread``: four decades [m].
IC_SPREAD_RANGE_M = (1e-2, 1e2)

_CASES = ("none", "1", "2")


# --------------------------------------------------------------------------- settings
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
        checks = [
            ("--duration", self.duration_s > 0 and math.isfinite(self.duration_s), "> 0"),
            ("--ic-error", self.ic_error_m >= 0 and math.isfinite(self.ic_error_m), ">= 0"),
            ("--ic-spread", self.ic_spread >= 0, ">= 0"),
            ("--latency-ms", self.latency_ms >= 0 and math.isfinite(self.latency_ms), ">= 0"),
            ("--control-rate", self.control_rate_hz > 0, "> 0"),
            ("dt_s", 0 < self.dt_s <= 0.01, "in (0, 0.01]"),
            ("--thrust-max", self.thrust_max_n is None
             or (self.thrust_max_n > 0 and math.isfinite(self.thrust_max_n)), "> 0"),
        ]
        for name, ok, want in checks:
            if not ok:
                raise UserError(f"{name}: must be {want}")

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


# --------------------------------------------------------------------------- latency
class StateDelay:
    """Wrap a position controller so that it sees the vehicle state ``latency_s`` late.

    Models the telemetry-to-setpoint delay of an offboard loop as a pure transport delay of the
    measured state (the reference is evaluated at the current time, as the offboard process
    does). States are buffered at the control ticks, so the delay actually applied is
    ``latency_s`` rounded up to a whole number of control periods; before the first delayed
    sample exists, the initial state is seen.

    Parameters
    ----------
    inner : PositionController
        The controller to wrap (its ``name``, ``observer`` and ``diagnostics`` show through).
    latency_s : float
        Delay [s] (>= 0).
    """

    def __init__(self, inner, latency_s: float) -> None:
        if not latency_s >= 0:
            raise ValueError(f"latency_s must be >= 0, got {latency_s!r}")
        self.inner = inner
        self.latency_s = float(latency_s)
        self.name = inner.name
        self.observer = getattr(inner, "observer", None)
        self._buf: deque[VehicleState] = deque()

    @property
    def diagnostics(self):
        """The wrapped controller's diagnostics."""
        return self.inner.diagnostics

    def reset(self, state: VehicleState, ref: Reference) -> None:
        """Reset the wrapped controller and the delay line at ``state``."""
        self._buf.clear()
        self._buf.append(state)
        self.inner.reset(state, ref)

    def update(self, t_s: float, state: VehicleState, ref: Reference) -> AttitudeThrustCommand:
        """Command of the wrapped controller from the newest state at least ``latency_s`` old."""
        self._buf.append(state)
        horizon = t_s - self.latency_s + 1e-9
        while len(self._buf) >= 2 and self._buf[1].t_s <= horizon:
            self._buf.popleft()
        return self.inner.update(t_s, self._buf[0], ref)


# --------------------------------------------------------------------------- one run
def build_controller(label: str, *, mass_kg: float, g_m_s2: float,
                     thrust_max_n: float | None = None):
    """Controller of a campaign label (factory name or :data:`VARIANTS` key), default gains,
    default guards except an optional thrust ceiling [N]."""
    from offboard_fxt.control.factory import make_position_controller

    name, gains = resolve_label(label)
    limits = None if thrust_max_n is None else {"thrust_max_n": float(thrust_max_n)}
    return make_position_controller(name, mass_kg=mass_kg, g_m_s2=g_m_s2, gains=gains,
                                    limits=limits)


def fixed_time_bound(ctrl) -> float | None:
    """Ideal Theorem-6 position bound [s] of an FxT controller (None for other laws)."""
    from offboard_fxt.control.bounds import theorem6_bound
    from offboard_fxt.control.config import FxtGains

    inner = getattr(ctrl, "inner", ctrl)
    if getattr(inner, "name", "") != "fxt" or not isinstance(inner.gains, FxtGains):
        return None
    obs = getattr(inner, "observer", None)
    return float(theorem6_bound(inner.gains, obs.params if obs is not None else None))


def _finite_or_none(v: Any) -> Any:
    if isinstance(v, bool | np.bool_):
        return bool(v)
    if isinstance(v, int | float | np.floating | np.integer):
        f = float(v)
        return f if math.isfinite(f) else None
    return v


def run_one(task: RunTask) -> dict[str, Any]:
    """Simulate one run and return its row (metrics of control-law.md section 14 + run info).

    Non-finite metric values (e.g. a settling time of a run that never settled) become None.
    """
    from offboard_fxt.disturbances import make_disturbance
    from offboard_fxt.model import PAPER_QUAD
    from offboard_fxt.sim.closed_loop import run_closed_loop
    from offboard_fxt.sim.scenario import PAPER_REFERENCE

    spec = task.spec
    quad = PAPER_QUAD
    ctrl = build_controller(task.controller, mass_kg=quad.mass_kg, g_m_s2=quad.g_m_s2,
                            thrust_max_n=spec.thrust_max_n)
    if spec.latency_ms > 0:
        ctrl = StateDelay(ctrl, spec.latency_ms / 1000.0)
    dist = make_disturbance(spec.case, spec.duration_s, seed=task.seed, dt_s=spec.dt_s)
    p0 = PAPER_REFERENCE(0.0).pos_enu_m + np.asarray(task.ic_error_enu_m)
    t0 = time.perf_counter()
    res = run_closed_loop(
        ctrl,
        PAPER_REFERENCE,
        spec.duration_s,
        quad=quad,
        disturbance=dist,
        control_rate_hz=spec.control_rate_hz,
        dt_s=spec.dt_s,
        initial_pos_enu_m=p0,
    )
    wall = time.perf_counter() - t0
    metrics = res.metrics(fixed_time_bound_s=fixed_time_bound(ctrl))
    sat = float(np.mean(res.saturated)) if len(res.saturated) else 0.0
    row: dict[str, Any] = {
        "controller": task.controller,
        "run": task.index,
        "level": task.level,
        "seed": task.seed,
        "e0_x_m": task.ic_error_enu_m[0],
        "e0_y_m": task.ic_error_enu_m[1],
        "e0_z_m": task.ic_error_enu_m[2],
        "e0_norm_m": float(np.linalg.norm(task.ic_error_enu_m)),
        "latency_ms": spec.latency_ms,
        "diverged": bool(res.meta.get("diverged", False)),
        "invalid_commands": int(res.meta.get("invalid_commands", 0)),
        "saturated_fraction": sat,
        "wall_s": wall,
    }
    for k, v in metrics.items():
        if isinstance(v, list | tuple | np.ndarray):
            for i, vi in enumerate(v):
                row[f"{k}_{i}"] = _finite_or_none(vi)
        else:
            row[k] = _finite_or_none(v)
    for k in ("settle_time_pos_s", "settle_time_att_s"):
        if k in row:
            row[k] = settled_or_never(row[k], spec.duration_s)
    if row["diverged"]:
        # a diverged run never settled, whatever its truncated record says
        row["settle_time_pos_s"] = None
    return row


# --------------------------------------------------------------------------- store
class RunStore:
    """Finished runs of a campaign directory: one JSON file each, written atomically."""

    def __init__(self, out_dir: Path) -> None:
        self.root = Path(out_dir)
        self.runs_dir = self.root / "runs"

    def path(self, task: RunTask) -> Path:
        """File of a task's result."""
        return self.runs_dir / task.controller / f"{task.key}.json"

    def done(self, task: RunTask) -> bool:
        """Whether the task already has a result on disk."""
        return self.path(task).is_file()

    def save(self, task: RunTask, row: dict[str, Any]) -> None:
        """Write a row (tmp file + rename, so an interrupted write leaves no partial result)."""
        p = self.path(task)
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_suffix(".tmp")
        tmp.write_text(json.dumps(row, sort_keys=True))
        os.replace(tmp, p)

    def load(self, task: RunTask) -> dict[str, Any]:
        """Row of a finished task."""
        return json.loads(self.path(task).read_text())

    def check_spec(self, spec: CampaignSpec) -> None:
        """Record the settings, or refuse a directory holding a campaign with other settings."""
        self.root.mkdir(parents=True, exist_ok=True)
        f = self.root / "campaign.json"
        mine = spec.to_dict()
        if f.is_file():
            try:
                theirs = json.loads(f.read_text())
            except json.JSONDecodeError:
                raise UserError(f"{f}: not a campaign settings file (invalid JSON)") from None
            diff = [k for k in mine if theirs.get(k) != mine[k]]
            if diff:
                what = ", ".join(f"{k}={theirs.get(k)!r} (now {mine[k]!r})" for k in diff)
                raise UserError(
                    f"{self.root} holds a campaign with other settings: {what}; "
                    "use another --out or the same settings"
                )
        else:
            f.write_text(json.dumps(mine, indent=2, sort_keys=True))


# --------------------------------------------------------------------------- execution
def execute(
    tasks: Sequence[RunTask],
    store: RunStore,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    on_done: Callable[[RunTask, dict[str, Any]], None] | None = None,
    connect_timeout_s: float = 10.0,
) -> int:
    """Run the tasks that are not finished yet; save each result as it arrives.

    Parameters
    ----------
    tasks : sequence of RunTask
        Tasks (finished ones are skipped).
    store : RunStore
        Where results go.
    workers : int, optional
        Local worker processes (default: every core). 1 runs in this process.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``, or a ``LocalCluster``'s
        address); when given, runs are submitted there instead of to local processes.
    on_done : callable, optional
        Called ``on_done(task, row)`` after each result is saved (progress reporting).
    connect_timeout_s : float
        How long to try to reach the Dask scheduler [s].

    Returns
    -------
    int
        Number of runs simulated now.
    """
    todo = [t for t in tasks if not store.done(t)]
    if not todo:
        return 0
    if scheduler:
        return _execute_dask(todo, store, scheduler, on_done, connect_timeout_s)
    n = workers if workers and workers > 0 else (os.cpu_count() or 1)
    if n == 1:
        for t in todo:
            row = run_one(t)
            store.save(t, row)
            if on_done:
                on_done(t, row)
        return len(todo)
    with ProcessPoolExecutor(max_workers=min(n, len(todo))) as pool:
        futs = {pool.submit(run_one, t): t for t in todo}
        try:
            for fut in as_completed(futs):
                t = futs[fut]
                row = fut.result()
                store.save(t, row)
                if on_done:
                    on_done(t, row)
        except BaseException:
            for f in futs:
                f.cancel()
            raise
    return len(todo)


def _execute_dask(todo, store, scheduler, on_done, connect_timeout_s) -> int:
    try:
        from distributed import Client
        from distributed import as_completed as dask_as_completed
    except ImportError:
        raise UserError(
            "--scheduler needs dask.distributed: pip install 'offboard-fxt[campaign]'"
        ) from None
    try:
        client = Client(scheduler, timeout=f"{connect_timeout_s}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise UserError(f"--scheduler: cannot reach Dask scheduler {scheduler!r}: {exc}") from None
    try:
        futs = client.map(run_one, todo, pure=False)
        owner = {f.key: t for f, t in zip(futs, todo, strict=True)}
        for fut in dask_as_completed(futs):
            t = owner[fut.key]
            row = fut.result()
            store.save(t, row)
            if on_done:
                on_done(t, row)
    finally:
        client.close()
    return len(todo)


# --------------------------------------------------------------------------- summary
@dataclass
class CampaignResult:
    """Rows of a finished campaign and their summary.

    Attributes
    ----------
    spec : CampaignSpec
        Settings.
    controllers : list of str
        Controller labels, in the order asked.
    rows : list of dict
        One row per run.
    summary : dict
        ``summary[controller][metric] = {"median", "p90", "worst", "n", "n_missing"}``.
    ic_table : dict
        ``ic_spread`` campaigns: ``ic_table[controller] = [{"e0_m", "median_s", "worst_s",
        "n_not_settled"}, ...]`` per magnitude (empty otherwise).
    fixed_time_bound_s : float or None
        FxT's position bound of Theorem 6 for the gains used (from the FxT runs' metrics).
    files : dict
        Paths of the written outputs.
    """

    spec: CampaignSpec
    controllers: list[str]
    rows: list[dict[str, Any]]
    summary: dict[str, dict[str, dict[str, Any]]]
    ic_table: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    fixed_time_bound_s: float | None = None
    files: dict[str, str] = field(default_factory=dict)


def _stats(values: list[Any]) -> dict[str, Any]:
    """Median, p90 and worst (max) of the finite values; missing ones (never settled,
    non-finite) count as worse than any value, so p90/worst become None (= "not reached")
    when they fall among them."""
    n = len(values)
    fin = np.sort(np.array([float(v) for v in values if v is not None and math.isfinite(v)]))
    missing = n - len(fin)

    def q(p: float):
        if n == 0:
            return None
        # rank among all runs with the missing ones sorted last (as +inf)
        r = p * (n - 1)
        lo, hi = math.floor(r), math.ceil(r)
        if hi >= len(fin):
            return None
        return float(fin[lo] + (fin[hi] - fin[lo]) * (r - lo))

    return {
        "median": q(0.5),
        "p90": q(0.9),
        "worst": (float(fin[-1]) if len(fin) else None) if missing == 0 else None,
        "n": n,
        "n_missing": missing,
    }


def summarize(rows: list[dict[str, Any]], controllers: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Median, p90 and worst of each :data:`SUMMARY_METRICS` entry per controller."""
    out: dict[str, dict[str, Any]] = {}
    for c in controllers:
        mine = [r for r in rows if r["controller"] == c]
        out[c] = {m: _stats([r.get(m) for r in mine]) for m in SUMMARY_METRICS}
        out[c]["diverged"] = {"count": sum(bool(r.get("diverged")) for r in mine), "n": len(mine)}
    return out


def ic_spread_table(rows, controllers, m: int) -> dict[str, list[dict[str, Any]]]:
    """Settling time against initial-error magnitude, per controller."""
    mags = ic_spread_magnitudes(m)
    out: dict[str, list[dict[str, Any]]] = {}
    for c in controllers:
        out[c] = []
        for lev, e0 in enumerate(mags):
            vals = [r.get("settle_time_pos_s") for r in rows if r["controller"] == c and r["level"] == lev]
            s = _stats(vals)
            fin = [v for v in vals if v is not None]
            out[c].append({
                "e0_m": float(e0),
                "median_s": s["median"],
                "worst_s": s["worst"],
                "best_s": float(min(fin)) if fin else None,
                "n": s["n"],
                "n_not_settled": s["n_missing"],
            })
    return out


def _fmt(v: Any, none: str = "-") -> str:
    if v is None:
        return none
    if isinstance(v, float):
        a = abs(v)
        return f"{v:.3g}" if 1e-3 <= a < 1e4 or a == 0 else f"{v:.2e}"
    return str(v)


def summary_markdown(result: CampaignResult, command: str | None = None) -> str:
    """The summary as a markdown table (median / p90 / worst per metric, one row per controller)."""
    s = result.spec
    n = max((v["settle_time_pos_s"]["n"] for v in result.summary.values()), default=0)
    lines = [
        f"Monte Carlo campaign: case {s.case}, {n} runs per controller, {s.duration_s:g} s each, "
        f"control {s.control_rate_hz:g} Hz, latency {s.latency_ms:g} ms, "
        + ("" if s.thrust_max_n is None else f"thrust <= {s.thrust_max_n:g} N, ")
        + (f"initial errors {IC_SPREAD_RANGE_M[0]:g}-{IC_SPREAD_RANGE_M[1]:g} m ({s.ic_spread} magnitudes)"
           if s.ic_spread else f"initial errors uniform in +-{s.ic_error_m:g} m per axis")
        + f", seeds {s.seed}..{s.seed + max(n - 1, 0)}.",
        "",
    ]
    if command:
        lines += [f"Command: `{command}`", ""]
    lines.append("Each cell: median / p90 / worst. `never`: not settled (inside the band for the last "
                 f"{SETTLE_MIN_DWELL_S:g} s) within the run, counted as worst; `-`: no value.")
    lines.append("")
    head = "| controller | " + " | ".join(f"{m} [{u}]" for m, u in SUMMARY_METRICS.items()) + " | diverged |"
    lines += [head, "|" + "---|" * (len(SUMMARY_METRICS) + 2)]
    for c in result.controllers:
        cells = []
        for m in SUMMARY_METRICS:
            st = result.summary[c][m]
            none = "never" if m.startswith("settle") else "-"
            cells.append(" / ".join(_fmt(st[k], none) for k in ("median", "p90", "worst")))
        dv = result.summary[c]["diverged"]
        lines.append(f"| {c} | " + " | ".join(cells) + f" | {dv['count']}/{dv['n']} |")
    if result.fixed_time_bound_s is not None:
        lines += ["", f"FxT position fixed-time bound (Theorem 6, ideal): {result.fixed_time_bound_s:.3g} s."]
    if result.ic_table:
        lines += ["", ic_spread_markdown(result)]
    return "\n".join(lines) + "\n"


def ic_spread_markdown(result: CampaignResult) -> str:
    """Settling time [s] against initial error: median (worst) per controller and magnitude."""
    first = next(iter(result.ic_table.values()))
    mags = [r["e0_m"] for r in first]
    lines = [
        "Position settling time [s] against initial error |e0| (median, worst in brackets; "
        "never = not settled within the run):",
        "",
        "| controller | " + " | ".join(f"{m:g} m" for m in mags) + " |",
        "|" + "---|" * (len(mags) + 1),
    ]
    for c, rows in result.ic_table.items():
        cells = [f"{_fmt(r['median_s'], 'never')} ({_fmt(r['worst_s'], 'never')})" for r in rows]
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_rows_csv(rows: list[dict[str, Any]], path: Path) -> None:
    """All rows, one per run, with the union of keys as columns (empty = not available)."""
    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})


def _figures(result: CampaignResult, out: Path) -> dict[str, str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = {}
    ctrls = result.controllers
    metrics = list(SUMMARY_METRICS)
    ncol = 4
    nrow = math.ceil(len(metrics) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.4 * nrow), squeeze=False)
    for ax, m in zip(axes.flat, metrics, strict=False):
        data = []
        for c in ctrls:
            v = [r.get(m) for r in result.rows if r["controller"] == c]
            data.append([x for x in v if x is not None and math.isfinite(x)])
        ax.boxplot([d if d else [np.nan] for d in data], tick_labels=ctrls, whis=(0, 100))
        for i, c in enumerate(ctrls):
            n_all = sum(1 for r in result.rows if r["controller"] == c)
            missing = n_all - len(data[i])
            if missing:  # runs without a value (never settled): say so under the box
                ax.annotate(f"n/s {missing}/{n_all}", (i + 1, 0.02), xycoords=("data", "axes fraction"),
                            ha="center", fontsize=7, color="tab:red")
        pos = [x for d in data for x in d if x > 0]
        if pos and max(pos) / max(min(pos), 1e-300) > 100:
            ax.set_yscale("log")
        ax.set_title(f"{m} [{SUMMARY_METRICS[m]}]", fontsize=9)
        ax.tick_params(axis="x", labelrotation=30, labelsize=8)
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(metrics):]:
        ax.axis("off")
    fig.suptitle(f"Monte Carlo, case {result.spec.case}: whiskers span min..max")
    fig.tight_layout()
    p = out / "boxplots.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    files["boxplots"] = str(p)

    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for c in ctrls:
        v = [r.get("settle_time_pos_s") for r in result.rows if r["controller"] == c]
        n = len(v)
        fin = np.sort([x for x in v if x is not None])
        if n:
            x = np.r_[0.0, fin, result.spec.duration_s]
            y = np.r_[np.arange(len(fin) + 1) / n, len(fin) / n]
            ax.step(x, y, where="post", label=f"{c} ({len(fin)}/{n} settled)")
    if result.fixed_time_bound_s is not None:
        ax.axvline(result.fixed_time_bound_s, color="k", ls="--", lw=1, label="FxT bound")
    ax.set_xlabel("position settling time (2 cm band) [s]")
    ax.set_ylabel("fraction of runs settled")
    ax.set_xlim(0, result.spec.duration_s)
    ax.set_ylim(0, 1.02)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Empirical CDF of settling time (runs never settled stay below 1)")
    fig.tight_layout()
    p = out / "settling_cdf.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    files["settling_cdf"] = str(p)

    if result.ic_table:
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        for c, rows in result.ic_table.items():
            e0 = [r["e0_m"] for r in rows]
            med = [np.nan if r["median_s"] is None else r["median_s"] for r in rows]
            worst = [result.spec.duration_s if r["worst_s"] is None else r["worst_s"] for r in rows]
            best = [np.nan if r["best_s"] is None else r["best_s"] for r in rows]
            line = ax.plot(e0, med, "o-", label=c)[0]
            ax.fill_between(e0, best, worst, color=line.get_color(), alpha=0.15)
        if result.fixed_time_bound_s is not None:
            ax.axhline(result.fixed_time_bound_s, color="k", ls="--", lw=1, label="FxT bound (Thm 6)")
        ax.axhline(result.spec.duration_s, color="grey", ls=":", lw=1, label="end of run")
        ax.set_xscale("log")
        ax.set_xlabel("initial position error |e0| [m]")
        ax.set_ylabel("position settling time [s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title("Settling time vs initial error (median, band = min..max)")
        fig.tight_layout()
        p = out / "ic_spread.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files["ic_spread"] = str(p)
    return files


def collect(tasks: Sequence[RunTask], store: RunStore, controllers: Sequence[str],
            spec: CampaignSpec, *, figures: bool = True, command: str | None = None) -> CampaignResult:
    """Load every finished task, summarise, and write ``runs.csv``, ``summary.json``,
    ``summary.md`` and the figures into the store's directory."""
    rows = [store.load(t) for t in tasks if store.done(t)]
    for r in rows:  # runs stored by an earlier version may hold a settling time at the very end
        for k in ("settle_time_pos_s", "settle_time_att_s"):
            if k in r:
                r[k] = settled_or_never(r[k], spec.duration_s)
    summary = summarize(rows, controllers)
    bounds = [r.get("fixed_time_bound_s") for r in rows if r["controller"] == "fxt"]
    bound = next((b for b in bounds if b is not None), None)
    result = CampaignResult(spec, list(controllers), rows, summary, fixed_time_bound_s=bound)
    if spec.ic_spread:
        result.ic_table = ic_spread_table(rows, controllers, spec.ic_spread)
    out = store.root
    write_rows_csv(rows, out / "runs.csv")
    result.files["runs_csv"] = str(out / "runs.csv")
    payload = {
        "settings": spec.to_dict(),
        "controllers": list(controllers),
        "fixed_time_bound_s": bound,
        "summary": summary,
    }
    if result.ic_table:
        payload["ic_spread"] = result.ic_table
        (out / "ic_spread.json").write_text(json.dumps(result.ic_table, indent=2))
        (out / "ic_spread.md").write_text(ic_spread_markdown(result) + "\n")
        result.files["ic_spread_md"] = str(out / "ic_spread.md")
    (out / "summary.json").write_text(json.dumps(payload, indent=2))
    (out / "summary.md").write_text(summary_markdown(result, command))
    result.files["summary_json"] = str(out / "summary.json")
    result.files["summary_md"] = str(out / "summary.md")
    if figures and rows:
        result.files.update(_figures(result, out))
    return result


def run_campaign(
    controllers: Sequence[str],
    runs: int,
    spec: CampaignSpec,
    out_dir: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    on_done: Callable[[RunTask, dict[str, Any]], None] | None = None,
    figures: bool = True,
    command: str | None = None,
) -> CampaignResult:
    """Run (or resume) a campaign and write its outputs.

    Parameters
    ----------
    controllers : sequence of str
        Controller labels (factory names, or ``geometric-obs``).
    runs : int
        Runs per controller (per initial-error magnitude in ``ic_spread`` campaigns).
    spec : CampaignSpec
        Settings.
    out_dir : path
        Campaign directory (created; finished runs in it are kept and skipped).
    workers, scheduler, on_done
        See :func:`execute`.
    figures : bool
        Write the PNG figures.
    command : str, optional
        The command line, recorded in ``summary.md``.

    Returns
    -------
    CampaignResult
    """
    controllers = check_controllers(controllers)
    if runs < 1:
        raise UserError("--runs: must be at least 1")
    store = RunStore(Path(out_dir))
    store.check_spec(spec)
    tasks = make_tasks(controllers, runs, spec)
    execute(tasks, store, workers=workers, scheduler=scheduler, on_done=on_done)
    return collect(tasks, store, controllers, spec, figures=figures, command=command)
