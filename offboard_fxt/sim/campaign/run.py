"""One campaign run: a controller (optionally behind a state delay) flying the paper's scenario
under one seeded disturbance, scored by the metrics of control-law.md section 14."""

from __future__ import annotations

import math
import time
from collections import deque
from typing import Any

import numpy as np

from offboard_fxt.sim.campaign.spec import RunTask, resolve_label
from offboard_fxt.types import AttitudeThrustCommand, Reference, VehicleState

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


