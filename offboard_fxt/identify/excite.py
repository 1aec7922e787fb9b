"""The identification excitation: bounded thrust and attitude steps added to a closed-loop command.

The excitation is an additive term on the position controller's output around hover, so the
position loop stays closed (an open-loop step would let the vehicle drift): the controller
keeps the vehicle over its reference and the autopilot sees the sum. Three windows, in order:

1. thrust: a random telegraph signal of +-``thrust_amplitude`` (normalized) with dwell times
   drawn from ``thrust_dwell_s`` (broadband: the lag and the dead time both show);
2. roll: doublets +A, -A, 0 of ``tilt_step_deg`` with dwell times from ``tilt_dwell_s``;
3. pitch: the same.

Pure: no sockets, clocks or prints; the schedule is a function of vehicle time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from offboard_fxt import frames
from offboard_fxt.types import AttitudeThrustCommand, Reference, VehicleState

MAX_THRUST_AMPLITUDE = 0.10
"""Largest thrust excitation, normalized units (10 % of full thrust)."""
MAX_TILT_STEP_DEG = 8.0
"""Largest attitude step [deg]."""
MAX_WINDOW_S = 20.0
"""Longest excitation window [s]."""


@dataclass(frozen=True)
class ExcitationConfig:
    """Sizes and durations of the excitation (each bounded, checked at construction).

    Attributes
    ----------
    thrust_amplitude : float
        Thrust step size, normalized (0 < a <= 0.10).
    tilt_step_deg : float
        Roll and pitch step size [deg] (0 < a <= 8).
    thrust_s, roll_s, pitch_s : float
        Window durations [s] (0 <= d <= 20; 0 skips the window).
    thrust_dwell_s, tilt_dwell_s : tuple of float
        Dwell times drawn uniformly from these [s].
    seed : int
        Seed of the dwell draws (the schedule is reproducible).
    """

    thrust_amplitude: float = 0.08
    tilt_step_deg: float = 3.0
    thrust_s: float = 16.0
    roll_s: float = 6.0
    pitch_s: float = 6.0
    thrust_dwell_s: tuple[float, float] = (0.08, 0.3)
    tilt_dwell_s: tuple[float, float] = (0.35, 0.7)
    seed: int = 1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.thrust_amplitude) and 0 < self.thrust_amplitude <= MAX_THRUST_AMPLITUDE):
            raise ValueError(f"thrust amplitude must be in (0, {MAX_THRUST_AMPLITUDE:g}] (normalized), "
                             f"got {self.thrust_amplitude!r}")
        if not (math.isfinite(self.tilt_step_deg) and 0 < self.tilt_step_deg <= MAX_TILT_STEP_DEG):
            raise ValueError(f"tilt step must be in (0, {MAX_TILT_STEP_DEG:g}] deg, got {self.tilt_step_deg!r}")
        for name in ("thrust_s", "roll_s", "pitch_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0 <= v <= MAX_WINDOW_S):
                raise ValueError(f"{name} must be in [0, {MAX_WINDOW_S:g}] s, got {v!r}")
        for name in ("thrust_dwell_s", "tilt_dwell_s"):
            lo, hi = getattr(self, name)
            if not (0.02 <= lo <= hi <= 5.0):
                raise ValueError(f"{name} must satisfy 0.02 <= low <= high <= 5 s, got {(lo, hi)!r}")

    @property
    def duration_s(self) -> float:
        """Total excitation time [s]."""
        return self.thrust_s + self.roll_s + self.pitch_s


@dataclass(frozen=True)
class Excitation:
    """The excitation at one instant: additive thrust (normalized), roll and pitch [rad]."""

    thrust: float = 0.0
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    window: str = ""


@dataclass(frozen=True)
class Schedule:
    """Piecewise-constant excitation over ``[0, duration_s]`` (time from the excitation start).

    Attributes
    ----------
    t_start_s : ndarray
        Start of each piece [s].
    thrust, roll_rad, pitch_rad : ndarray
        Value of each piece.
    window : tuple of str
        Window of each piece (``thrust``, ``roll``, ``pitch``).
    duration_s : float
        End of the last piece [s].
    """

    t_start_s: np.ndarray
    thrust: np.ndarray
    roll_rad: np.ndarray
    pitch_rad: np.ndarray
    window: tuple[str, ...]
    duration_s: float
    windows_s: dict[str, tuple[float, float]] = field(default_factory=dict)

    def at(self, t_s: float) -> Excitation:
        """Excitation at ``t_s`` seconds after the start (zero outside ``[0, duration_s)``)."""
        if not (0.0 <= t_s < self.duration_s) or self.t_start_s.size == 0:
            return Excitation()
        i = int(np.searchsorted(self.t_start_s, t_s, side="right")) - 1
        return Excitation(float(self.thrust[i]), float(self.roll_rad[i]), float(self.pitch_rad[i]),
                          self.window[i])


def make_schedule(cfg: ExcitationConfig) -> Schedule:
    """Draw the excitation schedule of ``cfg`` (reproducible from ``cfg.seed``)."""
    rng = np.random.default_rng(cfg.seed)
    starts, thr, roll, pitch, win = [], [], [], [], []
    windows: dict[str, tuple[float, float]] = {}
    t = 0.0
    if cfg.thrust_s > 0:
        t0, sign = t, 1.0
        while t < t0 + cfg.thrust_s:
            starts.append(t)
            thr.append(sign * cfg.thrust_amplitude)
            roll.append(0.0)
            pitch.append(0.0)
            win.append("thrust")
            t += float(rng.uniform(*cfg.thrust_dwell_s))
            sign = -sign
        t = min(t, t0 + cfg.thrust_s)
        windows["thrust"] = (t0, t)
    a = math.radians(cfg.tilt_step_deg)
    for axis, dur in (("roll", cfg.roll_s), ("pitch", cfg.pitch_s)):
        if dur <= 0:
            continue
        t0, k = t, 0
        while t < t0 + dur:
            level = (a, -a, 0.0)[k % 3]
            starts.append(t)
            thr.append(0.0)
            roll.append(level if axis == "roll" else 0.0)
            pitch.append(level if axis == "pitch" else 0.0)
            win.append(axis)
            t += float(rng.uniform(*cfg.tilt_dwell_s))
            k += 1
        t = min(t, t0 + dur)
        windows[axis] = (t0, t)
    return Schedule(np.array(starts), np.array(thr), np.array(roll), np.array(pitch), tuple(win), t, windows)


def _rot(axis: int, angle_rad: float) -> np.ndarray:
    q = np.zeros(4)
    q[0] = math.cos(angle_rad / 2)
    q[1 + axis] = math.sin(angle_rad / 2)
    return q


class ExcitedController:
    """A position controller with the excitation added to its command (the loop stays closed).

    The thrust term is added in newtons (``thrust_amplitude * m g / hover``, the link's linear
    thrust model, so the normalized thrust sent moves by the scheduled amount); the attitude terms
    rotate the commanded attitude about its own body x (roll) and y (pitch) axes.

    Parameters
    ----------
    inner : PositionController
        The controller that flies the vehicle.
    schedule : Schedule
        The excitation.
    start_s : float
        Reference time of the schedule: trajectory time at which it starts [s].
    newton_per_unit : float
        Newtons per unit of normalized thrust (``m g / hover``).
    t0_of : callable () -> float
        Vehicle time of the trajectory's zero (the runtime sets it at arming).
    """

    def __init__(self, inner, schedule: Schedule, start_s: float, newton_per_unit: float) -> None:
        self.inner = inner
        self.name = f"{inner.name}+excitation"
        self.schedule = schedule
        self.start_s = start_s
        self.newton_per_unit = newton_per_unit
        self.t_zero_s = math.nan
        self.last = Excitation()

    def reset(self, state: VehicleState, ref: Reference) -> None:
        """Reset the inner controller; the schedule's clock starts at this state's time."""
        self.t_zero_s = state.t_s
        self.inner.reset(state, ref)

    @property
    def diagnostics(self):
        """The inner controller's diagnostics."""
        return self.inner.diagnostics

    def update(self, t_s: float, state: VehicleState, ref: Reference) -> AttitudeThrustCommand:
        """The inner command plus the excitation at ``t_s``."""
        cmd = self.inner.update(t_s, state, ref)
        ex = self.schedule.at(t_s - self.t_zero_s - self.start_s) if math.isfinite(self.t_zero_s) else Excitation()
        self.last = ex
        if not cmd.valid or (ex.thrust == 0.0 and ex.roll_rad == 0.0 and ex.pitch_rad == 0.0):
            return cmd
        q = np.asarray(cmd.q_wxyz, dtype=float)
        if ex.roll_rad:
            q = frames.quat_mul(q, _rot(0, ex.roll_rad))
        if ex.pitch_rad:
            q = frames.quat_mul(q, _rot(1, ex.pitch_rad))
        return AttitudeThrustCommand(
            t_s=cmd.t_s, q_wxyz=np.asarray(q, dtype=float),
            thrust_n=max(0.0, cmd.thrust_n + ex.thrust * self.newton_per_unit),
            body_rate_flu_rad_s=cmd.body_rate_flu_rad_s,
            accel_cmd_enu_m_s2=cmd.accel_cmd_enu_m_s2, valid=cmd.valid, saturated=cmd.saturated,
        )
