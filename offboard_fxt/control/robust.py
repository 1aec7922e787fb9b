"""What a position loop needs to fly a real vehicle rather than the paper's ideal one: the
thrust the vehicle really applied (a first-order motor lag behind a transport delay), a state
predicted forward over the loop delay, setpoints limited to what the vehicle can follow, a
velocity it can trust, and the moment of lift-off.

Pure objects (no clock, no I/O); times are vehicle times [s]. Each is off (the paper's ideal
loop) unless configured, see :class:`~offboard_fxt.control.config.LoopOptions`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np


class _CommandHistory:
    """Commands stored with the vehicle time they take effect, oldest first (the first one, at
    ``-inf``, is the state at the start): what :class:`ThrustLag` and :class:`AxisLag` walk."""

    _cmds: list

    def _record(self, t_eff_s: float, value) -> None:
        cmds = self._cmds
        if cmds and t_eff_s <= cmds[-1][0]:
            # a newer command for the same (or an earlier) time replaces the pending one
            while len(cmds) > 1 and cmds[-1][0] >= t_eff_s:
                cmds.pop()
        cmds.append((float(t_eff_s), value))

    def _active(self, t_s: float) -> int:
        """Index of the command active at ``t_s`` (the last one taking effect at or before it)."""
        cmds = self._cmds
        i = 0
        while i + 1 < len(cmds) and cmds[i + 1][0] <= t_s:
            i += 1
        return i


class ThrustLag(_CommandHistory):
    """Applied thrust = commanded thrust through a transport delay and a first-order lag.

    Each command is stored with the vehicle time it takes effect (``t_eff``: the time it was
    computed for, which includes the transport delay when the state is predicted); the applied
    thrust ``T_a`` obeys ``tau T_a' = T_c(t) - T_a`` with ``T_c`` piecewise constant. The exact
    solution per piece gives the mean applied thrust over any interval, which is what the
    observer (eq (21)) integrates.

    Parameters
    ----------
    tau_s : float
        Time constant [s]; 0 = the motors follow at once (the paper's assumption).
    t0_s : float
        Vehicle time of the initial state.
    thrust0_n : float
        Thrust applied (and commanded) at ``t0_s`` [N].
    """

    def __init__(self, tau_s: float, t0_s: float, thrust0_n: float) -> None:
        if not (tau_s >= 0.0 and math.isfinite(tau_s)):
            raise ValueError(f"tau_s must be >= 0, got {tau_s!r}")
        self.tau_s = float(tau_s)
        self.t_s = float(t0_s)
        self.applied_n = float(thrust0_n)
        self._cmds: list[tuple[float, float]] = [(-math.inf, float(thrust0_n))]

    def push(self, t_eff_s: float, thrust_n: float) -> None:
        """Record a command that acts from vehicle time ``t_eff_s`` on."""
        self._record(t_eff_s, float(thrust_n))

    def replace_last(self, thrust_n: float) -> None:
        """Replace the thrust of the newest command [N] (a later stage changed what was sent)."""
        t_eff, _ = self._cmds[-1]
        self._cmds[-1] = (t_eff, float(thrust_n))

    def _walk(self, t1_s: float) -> tuple[int, float, float]:
        """The lag from ``t_s`` to ``t1_s`` (> ``t_s``), changing nothing: the index of the
        command active at ``t1_s``, the applied thrust then [N] and its integral [N s]. Per
        piece of constant command ``tc`` and length ``h`` the exact solution:
        ``a1 = tc + (a0 - tc) e``, integral ``tc h + (a0 - tc) tau (1 - e)``, ``e = exp(-h/tau)``.
        (One loop, no helper call per piece: it runs twice a tick.)"""
        cmds = self._cmds
        n = len(cmds)
        tau = self.tau_s
        t = self.t_s
        i = self._active(t)
        a = self.applied_n
        total = 0.0
        while t < t1_s:
            t_next = cmds[i + 1][0] if i + 1 < n else math.inf
            end = min(t1_s, t_next)
            h = end - t
            if h > 0.0:
                tc = cmds[i][1]
                if tau <= 0.0:
                    a, integ = tc, tc * h
                else:
                    e = math.exp(-h / tau)
                    a, integ = tc + (a - tc) * e, tc * h + (a - tc) * tau * (1.0 - e)
                total += integ
            t = end
            if end == t_next:
                i += 1
        return i, a, total

    def advance(self, t1_s: float) -> float:
        """Advance the lag state to ``t1_s``; return the mean applied thrust over the step [N].

        With no elapsed time it returns the applied thrust now.
        """
        t0 = self.t_s
        if not t1_s > t0:
            return self.applied_n
        i, a, total = self._walk(t1_s)
        del self._cmds[:i]
        self.t_s = t1_s
        self.applied_n = a
        return total / (t1_s - t0)

    def predict(self, t1_s: float) -> tuple[float, float]:
        """Applied thrust at ``t1_s`` and its mean over ``[t_s, t1_s]`` without advancing [N]."""
        t0 = self.t_s
        if not t1_s > t0:
            return self.applied_n, self.applied_n
        _, a, total = self._walk(t1_s)
        return a, total / (t1_s - t0)


class AxisLag(_CommandHistory):
    """The thrust axis behind the commanded one: per world axis (ENU) a first-order lag of the
    attitude loop's time constant, the commands (unit axes) stored like :class:`ThrustLag`'s.

    Each tick it starts from the measured axis, so only the commands still to act matter: the
    three components share their command times, so the walk over the pieces and each piece's
    exponential are done once (the per-component algebra is :meth:`ThrustLag._walk`'s).

    Parameters
    ----------
    tau_s : float
        Time constant [s] (> 0 where it is used: the prediction).
    t0_s : float
        Vehicle time of the initial state.
    axis0 : sequence of 3 floats
        Axis applied (and commanded) at ``t0_s`` (unit vector, ENU).
    """

    def __init__(self, tau_s: float, t0_s: float, axis0) -> None:
        if not (tau_s >= 0.0 and math.isfinite(tau_s)):
            raise ValueError(f"tau_s must be >= 0, got {tau_s!r}")
        self.tau_s = float(tau_s)
        self.t_s = float(t0_s)
        x, y, z = (float(v) for v in axis0)
        self._cmds: list[tuple[float, tuple[float, float, float]]] = [(-math.inf, (x, y, z))]

    def push(self, t_eff_s: float, axis) -> None:
        """Record a commanded axis (3 floats) that acts from vehicle time ``t_eff_s`` on."""
        x, y, z = axis
        self._record(t_eff_s, (float(x), float(y), float(z)))

    def replace_last(self, axis) -> None:
        """Replace the newest commanded axis (a later stage changed what was sent)."""
        t_eff, _ = self._cmds[-1]
        x, y, z = axis
        self._cmds[-1] = (t_eff, (float(x), float(y), float(z)))

    def mean_from(self, t_s: float, axis_now, t1_s: float) -> tuple[float, float, float]:
        """Mean axis over ``[t_s, t1_s]`` starting from the measured ``axis_now`` at ``t_s``
        (the commands already sent acting through the lag); the commands done before ``t_s``
        are forgotten. Not normalized."""
        if t_s > self.t_s:
            del self._cmds[:self._active(t_s)]
            self.t_s = t_s
        t0 = t = self.t_s
        ax, ay, az = axis_now
        if not t1_s > t0:
            return ax, ay, az
        cmds = self._cmds
        n = len(cmds)
        tau = self.tau_s
        i = self._active(t)
        sx = sy = sz = 0.0
        while t < t1_s:
            t_next = cmds[i + 1][0] if i + 1 < n else math.inf
            end = min(t1_s, t_next)
            h = end - t
            if h > 0.0:
                cx, cy, cz = cmds[i][1]
                if tau <= 0.0:
                    ax, ay, az = cx, cy, cz
                    sx, sy, sz = sx + cx * h, sy + cy * h, sz + cz * h
                else:
                    e = math.exp(-h / tau)
                    f = 1.0 - e
                    sx += cx * h + (ax - cx) * tau * f
                    sy += cy * h + (ay - cy) * tau * f
                    sz += cz * h + (az - cz) * tau * f
                    ax, ay, az = cx + (ax - cx) * e, cy + (ay - cy) * e, cz + (az - cz) * e
            t = end
            if end == t_next:
                i += 1
        d = t1_s - t0
        return sx / d, sy / d, sz / d


def rate_limit(prev: float, target: float, max_rate: float, dt_s: float) -> tuple[float, bool]:
    """Move from ``prev`` toward ``target`` by at most ``max_rate * dt_s``.

    Returns the limited value and whether the limit acted (``max_rate = inf`` never limits).
    """
    if not math.isfinite(max_rate) or dt_s <= 0.0:
        return target, False
    step = max_rate * dt_s
    if target > prev + step:
        return prev + step, True
    if target < prev - step:
        return prev - step, True
    return target, False


def limit_tilt_rate(z_prev: np.ndarray, z_target: np.ndarray, max_rate_rad_s: float,
                    dt_s: float) -> tuple[np.ndarray, bool]:
    """Rotate the thrust direction ``z_prev`` toward ``z_target`` by at most ``max_rate * dt``
    (slerp on the unit sphere). Returns the new unit vector and whether the limit acted."""
    if not math.isfinite(max_rate_rad_s) or dt_s <= 0.0:
        return z_target, False
    c = float(np.clip(np.dot(z_prev, z_target), -1.0, 1.0))
    ang = math.acos(c)
    step = max_rate_rad_s * dt_s
    if ang <= step or ang < 1e-9:
        return z_target, False
    s = math.sin(ang)
    f = step / ang
    z = (math.sin((1.0 - f) * ang) * z_prev + math.sin(f * ang) * z_target) / s
    return z / np.linalg.norm(z), True


class VelocityFilter:
    """The loop's velocity from the autopilot's estimate: as is, low-passed, or made consistent
    with the position's rate (bias removal).

    ``filtered`` is a first-order low-pass with cut-off ``cutoff_hz`` (it adds about
    ``1 / (2 pi fc)`` of lag). ``fused`` removes the part of the velocity estimate its own
    position does not show: the bias ``b = LP_tau(v - dp/dt)`` (first-order low-pass of
    time constant ``fuse_tau_s``) is subtracted from the raw velocity, so below about
    ``1 / (2 pi tau)`` the loop's velocity is the position's rate and above it the estimate's
    (a complementary filter with no lag of its own). On PX4 SIH the velocity estimate and the
    position's rate disagree by 0.1-0.16 m/s over a second of tracking (the real log in
    docs/real-sitl); a sliding surface built on both then holds a position error of about
    ``b / c``, and the position's own drift, unseen by the velocity, is followed a surface
    time constant late. The rate's white noise enters attenuated: a position noise ``sigma_p``
    gives about ``sigma_p / tau`` of slow velocity noise.

    Parameters
    ----------
    mode : {"raw", "filtered", "fused"}
    cutoff_hz : float
        Low-pass cut-off [Hz] (``filtered``).
    fuse_tau_s : float
        Time constant of the bias estimate [s] (``fused``).
    """

    MODES = ("raw", "filtered", "fused")

    def __init__(self, mode: str = "raw", cutoff_hz: float = 8.0, fuse_tau_s: float = 0.3) -> None:
        if mode not in self.MODES:
            raise ValueError(f"velocity mode: expected one of {', '.join(self.MODES)}, got {mode!r}")
        if not (math.isfinite(cutoff_hz) and cutoff_hz > 0 and math.isfinite(fuse_tau_s) and fuse_tau_s > 0):
            raise ValueError(f"velocity filter: cutoff_hz and fuse_tau_s must be positive, got "
                             f"{cutoff_hz!r}, {fuse_tau_s!r}")
        self.mode = mode
        self.cutoff_hz = float(cutoff_hz)
        self.fuse_tau_s = float(fuse_tau_s)
        self.reset()

    def reset(self) -> None:
        """Forget the history (the next sample starts the filter at its own value, no bias)."""
        self._v: np.ndarray | None = None
        # the fused mode's position and bias as lists of 3 floats: its per-tick arithmetic is on
        # three numbers, which numpy's per-call cost would dominate
        self._p: list[float] | None = None
        self._b = [0.0, 0.0, 0.0]
        self._out: np.ndarray | None = None
        self._t = math.nan

    @property
    def bias_m_s(self) -> np.ndarray:
        """Current bias estimate (``fused``; zeros otherwise) [m/s]."""
        return np.array(self._b)

    def update(self, t_s: float, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Velocity the loop uses for the sample at ``t_s`` [m/s].

        Parameters
        ----------
        t_s : float
            Vehicle time of the sample [s]; a sample not newer than the last returns the last
            output.
        pos, vel : array of 3 floats
            The estimate's position [m] and velocity [m/s] (any one frame).
        """
        vel = np.asarray(vel, dtype=float)
        if self.mode == "raw":
            return vel
        p = np.asarray(pos, dtype=float).tolist()
        if self._v is None:
            self._v, self._p, self._t, self._out = vel.copy(), p, t_s, vel
            return vel
        if not t_s > self._t:
            return self._out
        dt = t_s - self._t
        if self.mode == "filtered":
            a = 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * dt)
            self._v = self._v + a * (vel - self._v)
            out = self._v
        else:
            # b += k ((v - dp/dt) - b), out = v - b, per component
            k = 1.0 - math.exp(-dt / self.fuse_tau_s)
            v = vel.tolist()
            self._b = [b + k * ((vi - (pi - qi) / dt) - b)
                       for b, vi, pi, qi in zip(self._b, v, p, self._p, strict=True)]
            out = np.array([vi - b for vi, b in zip(v, self._b, strict=True)])
        self._p, self._t, self._out = p, t_s, out
        return out

    @property
    def lag_s(self) -> float:
        """Group delay the filter adds at low frequency [s] (0 for ``raw`` and ``fused``)."""
        return 1.0 / (2.0 * math.pi * self.cutoff_hz) if self.mode == "filtered" else 0.0


LEAD_SMOOTH_FRACTION = 0.25
"""The estimate's own low-pass in the feed-forward lead, as a fraction of the lead's inner lag
(:class:`DisturbanceLead` ``smooth_s = LEAD_SMOOTH_FRACTION * tau_f`` on the horizontal axes:
0.045-0.064 s on the airframe family, a corner of 2.5-3.5 Hz, above the attitude loops'
bandwidth). Measured in process on the family, the helix, seeds 1-4, against no smoothing:
hold roll std on the SIH-like members 10-14 % lower (sih_quadx 2.11 -> 1.91 deg calm, 2.70 ->
2.44 under case 1; lag80 1.81 -> 1.56 / 2.45 -> 2.14), RMSE after take-off within +0.2 mm
(+0.7 % calm, +1.1 % lag80 under case 1) and 2-5 % lower on x500 and the ArduCopter-like quad
under case 1, touchdown tilt in calm air at most 3.7 deg on sih_quadx (4.8) and 2.9 on lag80
(4.1). Smoothing the vertical axis too took no activity off and cost vertical tracking; leaving
the smoothing's delay unled (lead ``tau``) took 5 % more activity off for 6-20 % more RMSE
under case 1. On sih_quadx_ekf2, whose noise sits at the loop's 1 Hz resonance, the activity
rises 2 % and the RMSE 1.6-1.9 % (seeds 1-6): the longer derivative lead passes a little more
of that band."""


class DisturbanceLead:
    """The observer's estimate led over the inner loop's lag, for the law's feed-forward.

    The law cancels ``dhat`` with a command that the vehicle realises ``tau`` late (the
    attitude loop and the motors for the horizontal axes, the motors for the vertical one), so
    a disturbance that changes leaves ``tau |d'|`` uncancelled (case 1's ``0.5 sin t`` through
    SIH's 0.225 s: 0.11 m/s^2). The law is handed instead the lead

        ``dhat_lead = LP_ts(dhat) + (tau + ts) LP2_tau_f(dhat')``
        (Laplace: ``1 / (1 + ts s) + (tau + ts) s / (1 + tau_f s / 2)^2``),

    which is ``dhat(t + tau)`` to first order below ``1 / tau_f``: the derivative is low-passed
    by two first-order stages of ``tau_f / 2`` each (the same delay ``tau_f`` at low frequency
    as one stage of ``tau_f``; ``tau_f`` is the horizontal inner lag on every axis). Its gain
    peaks at ``1 + tau / tau_f`` near ``2 / tau_f`` and falls back above (horizontally on PX4
    SIH, at 30 Hz, without smoothing: 2.0 at 1.4 Hz, 1.6 at 4 Hz, 1.3 at 14 Hz), where one stage
    holds it at ``1 + tau / tau_f`` up to the loop's rate: on the estimate's white noise that
    cost 0.25-0.3 deg of the 2.2-2.4 deg hold roll activity of the SIH-like airframes (in
    process, calm, seeds 1-2), at the same tracking. ``ts`` (``smooth_s``) low-passes the
    estimate's own path, which without it reaches the command unfiltered up to the loop's rate:
    the estimate carries the velocity's noise times the observer's injection gain (about 9 /s
    on PX4 SIH's estimate), and above the attitude loop's bandwidth (about 1 Hz) that moves the
    command, not the vehicle; the derivative path's lead grows by ``ts`` to make up the stage's
    delay. The observer itself and the state prediction keep the unled estimate.

    Parameters
    ----------
    tau_s : array of 3 floats
        Lead time per world axis (ENU) [s]; 0 disables that axis.
    filter_s : float
        Time constant of the derivative's low-pass [s] (> 0).
    smooth_s : float or array of 3 floats
        Time constant of the estimate's own low-pass per world axis (ENU) [s]; 0 (the default)
        leaves that axis's estimate as it is.
    """

    def __init__(self, tau_s, filter_s: float, smooth_s=0.0) -> None:
        tau = np.asarray(tau_s, dtype=float).reshape(3)
        if not np.all(np.isfinite(tau) & (tau >= 0.0)):
            raise ValueError(f"disturbance lead: tau_s must be >= 0, got {tau_s!r}")
        if not (math.isfinite(filter_s) and filter_s > 0.0):
            raise ValueError(f"disturbance lead: filter_s must be positive, got {filter_s!r}")
        smooth = np.broadcast_to(np.asarray(smooth_s, dtype=float), (3,)).copy()
        if not np.all(np.isfinite(smooth) & (smooth >= 0.0)):
            raise ValueError(f"disturbance lead: smooth_s must be >= 0, got {smooth_s!r}")
        self.tau_s = tau
        self.filter_s = float(filter_s)
        self.smooth_s = smooth
        # per-tick state as lists of 3 floats: three numbers do not pay numpy's per-call cost
        self._tau = tau.tolist()
        self._ts = smooth.tolist()
        self.reset()

    def reset(self) -> None:
        """Forget the history (the next estimate is passed through unled)."""
        self._prev: list[float] | None = None
        self._smooth: list[float] = [0.0, 0.0, 0.0]
        self._rate1 = [0.0, 0.0, 0.0]
        self._rate = [0.0, 0.0, 0.0]
        self._t = math.nan

    def update(self, t_s: float, dhat, extra_s: float = 0.0) -> np.ndarray:
        """Led estimate for the estimate ``dhat`` [m/s^2] made on the state of vehicle time
        ``t_s`` [s].

        ``extra_s`` [s] is added to every axis's lead: the time from that state to the
        command's arrival (state age + transport delay), which the cancellation also waits out.
        """
        d = np.asarray(dhat, dtype=float)
        dl = d.tolist()
        if self._prev is None:
            self._prev, self._t = dl, t_s
            self._smooth = list(dl)
            return d
        dt = t_s - self._t
        if dt > 0.0:
            # two stages of tau_f / 2: rate1 += k ((d - d_prev) / dt - rate1), rate += k (rate1 - rate)
            k = -math.expm1(-2.0 * dt / self.filter_s)
            self._rate1 = [r + k * ((di - pi) / dt - r)
                           for r, di, pi in zip(self._rate1, dl, self._prev, strict=True)]
            self._rate = [r + k * (r1 - r) for r, r1 in zip(self._rate, self._rate1, strict=True)]
            self._smooth = [di if ts <= 0.0 else si - math.expm1(-dt / ts) * (di - si)
                            for si, di, ts in zip(self._smooth, dl, self._ts, strict=True)]
            self._prev, self._t = dl, t_s
        x = max(0.0, extra_s)
        return np.array([(si if ts > 0.0 else di) + (ti + ts + x) * r
                         for si, di, ti, ts, r in zip(self._smooth, dl, self._tau, self._ts, self._rate,
                                                      strict=True)])


def _require_positive(criteria, what: str) -> None:
    """Refuse a criteria dataclass with a field that is not a positive finite number."""
    for f in dataclasses.fields(criteria):
        v = getattr(criteria, f.name)
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0.0):
            raise ValueError(f"{what}: {f.name} must be a positive number, got {v!r}")


@dataclass(frozen=True)
class LiftoffCriteria:
    """When a vehicle has really left the ground (architecture.md, "The ground is a phase").

    A vehicle cannot leave the ground below its hover thrust, so the thrust it applies (the
    thrust sent, through the motors' lag) must first reach ``thrust_frac`` hover thrusts; then
    one physical sign of flight proves it:

    * the accelerometer: the climb rate its vertical specific force proves beyond an allowance
      for its noise and bias, ``S = max(0, S + (f - f_rest - accel_allowance_m_s2) dt)`` (a
      CUSUM test: on the ground ``f`` stays at its resting value whatever the thrust, so ``S``
      only grows when the vehicle accelerates up), reaching ``accel_climb_m_s``;
    * the estimate, beyond what it reads on the ground: a rise of ``gate_rise_m`` since the
      thrust reached the gate while climbing at ``gate_climb_m_s`` (its ground drift comes in
      the first second after arming, before the thrust does), or a climb of ``climb_m_s``, or
      a rise of ``rise_m`` above the height at arming.

    Neither the autopilot's land detector nor a few centimetres of estimate are proof: on PX4
    v1.16 SIH the land detector clears 1.0 s after arming, as soon as the thrust leaves idle,
    and EKF2's height rises 0.05-0.16 m with a climb rate of 0.10-0.25 m/s while the vehicle
    still stands (mavlink.md 8.4). The defaults declare the four real PX4 SIH take-offs
    (docs/real-sitl) 0.08-0.18 s after the true lift-off (2 cm) and none of 600 simulated ones
    on the ground (SIH's armed accelerometer noise, 1.4 m/s^2, at 30 and 50 Hz; the measured
    ground drift of the estimate; hover thrust 15 % under to 20 % over the vehicle file's).

    Attributes
    ----------
    thrust_frac : float
        Applied thrust, in hover thrusts, below which the vehicle is on the ground.
    accel_allowance_m_s2 : float
        Specific force above its resting value that does not count [m/s^2].
    accel_climb_m_s : float
        Climb rate the accelerometer must prove beyond the allowance [m/s].
    gate_rise_m, gate_climb_m_s : float
        Estimated rise since the thrust reached the gate [m] with the climb rate then [m/s].
    climb_m_s : float
        Estimated climb rate that proves lift-off on its own [m/s] (PX4 SIH's ground reading,
        0.25 m/s at most, plus 0.1).
    rise_m : float
        Estimated rise above the height at arming that proves lift-off on its own [m] (the
        ground drift, 0.16 m at most on PX4 SIH, plus 0.14).
    accel_tau_s : float
        Time constant of the resting specific-force average (the accelerometer's bias) [s].
    """

    thrust_frac: float = 0.9
    accel_allowance_m_s2: float = 2.0
    accel_climb_m_s: float = 0.6
    gate_rise_m: float = 0.06
    gate_climb_m_s: float = 0.1
    climb_m_s: float = 0.35
    rise_m: float = 0.30
    accel_tau_s: float = 0.5

    def __post_init__(self) -> None:
        _require_positive(self, "lift-off criteria")


class LiftoffDetector:
    """Lift-off decided by physics: the thrust applied against the weight, then the
    accelerometer or the estimate beyond its ground drift (:class:`LiftoffCriteria`).

    Fed once per state sample, in vehicle time. Latched: once lifted it stays lifted (a bounce
    does not put the mission back on the ground).

    Parameters
    ----------
    thrust_tau_s : float
        The motors' time constant [s] (the applied thrust follows the sent one through it).
    g_m_s2 : float
        Gravity [m/s^2] (the resting specific force until the accelerometer has been seen at
        rest).
    criteria : LiftoffCriteria, optional
        Thresholds (default: the measured PX4 SIH margins).
    """

    def __init__(self, thrust_tau_s: float = 0.0, g_m_s2: float = 9.81,
                 criteria: LiftoffCriteria | None = None) -> None:
        if not (math.isfinite(thrust_tau_s) and thrust_tau_s >= 0.0):
            raise ValueError(f"lift-off detector: thrust_tau_s must be >= 0, got {thrust_tau_s!r}")
        self.criteria = criteria if criteria is not None else LiftoffCriteria()
        self.thrust_tau_s = float(thrust_tau_s)
        self.g_m_s2 = float(g_m_s2)
        self.reset()

    def reset(self) -> None:
        """Back on the ground, before arming."""
        self.lifted = False
        self.reason = ""
        self.t_lift_s = math.nan
        self.z0: float | None = None
        self._z_gate: float | None = None
        self._t: float | None = None
        self._applied = 0.0
        self._sent = 0.0
        self._f_rest = self.g_m_s2
        self._rest_seen = False
        self._climb_acc = 0.0

    @property
    def applied_thrust_frac(self) -> float:
        """Thrust the vehicle applies now, in hover thrusts (the sent one through the lag)."""
        return self._applied

    @property
    def accel_climb_m_s(self) -> float:
        """Climb rate the accelerometer proves beyond its allowance since the gate opened [m/s]."""
        return self._climb_acc

    def update(self, t_s: float, z_m: float, vz_m_s: float, thrust_frac: float,
               accel_up_m_s2: float | None = None) -> bool:
        """Feed one sample; return True from lift-off on.

        Parameters
        ----------
        t_s : float
            Vehicle time of the sample [s].
        z_m, vz_m_s : float
            Estimated height (ENU, any origin) [m] and climb rate [m/s].
        thrust_frac : float
            The thrust sent since the previous sample, in hover thrusts (sent force over
            ``m g``).
        accel_up_m_s2 : float, optional
            Vertical specific force from the accelerometer [m/s^2] (+g at rest; None where the
            vehicle reports no IMU).
        """
        if self.lifted:
            return True
        c = self.criteria
        if self.z0 is None:
            self.z0 = float(z_m)
        dt = 0.0 if self._t is None else max(0.0, t_s - self._t)
        self._t = float(t_s)
        # the thrust held over the interval was the previous command
        if self.thrust_tau_s > 0.0:
            self._applied += -math.expm1(-dt / self.thrust_tau_s) * (self._sent - self._applied)
        else:
            self._applied = self._sent
        self._sent = float(thrust_frac) if math.isfinite(thrust_frac) else 0.0
        has_acc = accel_up_m_s2 is not None and math.isfinite(accel_up_m_s2)
        if self._applied < c.thrust_frac:
            # the ground holds the vehicle: the accelerometer reads its resting value (learn
            # its bias) and nothing has risen
            if has_acc:
                if not self._rest_seen:
                    self._f_rest, self._rest_seen = float(accel_up_m_s2), True
                else:
                    self._f_rest += -math.expm1(-dt / c.accel_tau_s) * (accel_up_m_s2 - self._f_rest)
            self._climb_acc = 0.0
            self._z_gate = None
            return False
        if self._z_gate is None:
            self._z_gate = float(z_m)
        if has_acc:
            self._climb_acc = max(0.0, self._climb_acc
                                  + (accel_up_m_s2 - self._f_rest - c.accel_allowance_m_s2) * dt)
            if self._climb_acc >= c.accel_climb_m_s:
                return self._declare(t_s, f"accelerometer climb {self._climb_acc:.2f} m/s")
        if z_m - self._z_gate >= c.gate_rise_m and vz_m_s >= c.gate_climb_m_s:
            return self._declare(t_s, f"rise {z_m - self._z_gate:.2f} m at {vz_m_s:.2f} m/s")
        if vz_m_s >= c.climb_m_s:
            return self._declare(t_s, f"climb {vz_m_s:.2f} m/s")
        if z_m - self.z0 >= c.rise_m:
            return self._declare(t_s, f"rise {z_m - self.z0:.2f} m above the arming height")
        return False

    def _declare(self, t_s: float, why: str) -> bool:
        self.lifted = True
        self.t_lift_s = float(t_s)
        self.reason = f"{why} at {self._applied:.2f} hover thrust"
        return True


@dataclass(frozen=True)
class TouchdownCriteria:
    """When a landing vehicle stands on the ground (the mirror of :class:`LiftoffCriteria`).

    The ground holds a vehicle that does not descend although it should: its mean climb rate
    stays within ``climb_m_s`` for ``hold_s`` while either it stands ``above_ref_m`` over its
    descending reference (the loop asks it down; in the air it would follow within a fraction of
    a second), or its thrust has fallen below what carried it down: in the air a mean thrust ``thrust_frac`` of the descent's
    accelerates it down at ``(1 - thrust_frac) g``, 0.6 m/s of fall in 0.3 s, so its mean climb
    rate cannot stay within ``climb_m_s`` for ``hold_s``. Thrust and climb rate are averaged
    over ``average_tau_s``: on the ground a loop still fighting the reference below it sends a
    thrust that swings between its limits (seen at 0.12-1.0 on the plant's SIH quad). The
    reference is the descent's own thrust, not the vehicle file's hover thrust, so a hover thrust
    that is off does not make a hovering vehicle look landed. Within ``near_ground_m`` of the
    height it was armed at (by the estimate), either of the two at once, without the hold: a
    loop that cycles at the ground (over a slow link, say) keeps neither true for long while
    each bounce on the feet tilts it further towards tipping over. The height alone is no
    evidence: PX4 SIH's EKF2 height wanders 0.2-0.8 m from the truth over a minute, and a vehicle
    still following its descending reference 0.9 m up, taken as landed there, falls at the
    touchdown thrust. And on the impact: a vehicle that descended steadily at
    ``impact_m_s`` or faster (the sample at the start of ``impact_window_s`` and the mean climb
    rate both: the trough of a swing in the air is no steady descent) and within the window gained
    climb rate beyond what the thrust explains (``g (thrust / descent's thrust - 1) dt``: against
    the thrust that held the descent, so a hover thrust that is off explains nothing by itself)
    by ``impact_m_s`` and by half its descent rate at least, was stopped by the ground, once it
    has kept that gain for another ``impact_window_s`` (a vehicle in the air, levelled on the
    thrust it descended with, goes back to its descent). The estimate's climb rate need not
    read zero after the stop: an inertial estimate reads on at -0.3 to +0.2 m/s on the ground
    (PX4 SIH's EKF2 -0.1 to -0.3 for seconds). The ground stops a 0.5 m/s descent within one
    telemetry sample, where the thrust gives it 0.03 m/s; until the 0.3 s hold had passed, a
    loop still flying there commanded up to 35 deg on PX4 SIH's ground (which lets the attitude
    lean), and up to the descent's thrust.

    Attributes
    ----------
    above_ref_m : float
        Height above the reference that the vehicle cannot shed [m] (5 cm: a few times the
        vertical tracking error in a descent).
    thrust_frac : float
        Mean thrust below this fraction of the descent's mean thrust.
    climb_m_s : float
        Mean estimated climb rate within +-this [m/s].
    hold_s : float
        For this long [s].
    average_tau_s : float
        Time constant of the thrust and climb-rate averages [s].
    descent_tau_s : float
        Time constant of the descent's mean thrust [s].
    near_ground_m : float
        Estimated height above the arming point at or below which the thrust or the height
        above the reference needs no hold [m] (10 cm: the bounce of a loop cycling on its feet
        seen at 4-7 cm).
    impact_m_s : float
        Climb rate the ground's stop adds beyond the thrust's, and the descent rate before it
        [m/s] (0.15: half the default landing speed, under the speed a 0.5 m/s landing still had
        at contact on PX4 SIH's ground (0.23-0.31 by the EKF2-like estimate: the loop slowed it
        below the plane), 3.7 times the noise of a difference of two PX4 SIH velocity samples).
    impact_window_s : float
        Within this long [s] (0.1: three 30 Hz samples).
    suspect_m_s : float
        Climb rate one sample may gain beyond the thrust's for the stop to be suspected already
        [m/s] (0.075, half of ``impact_m_s``): the ground stops a descent within a sample, but
        the first sample after the contact may catch a part of it only (0.09-0.11 of a 0.36-0.50
        m/s descent on the plant's legs), and the loop, answering that sample, commanded 5-10 deg
        (the observer reads the ground's push as a disturbance on every axis). A suspicion that
        the next sample does not keep is dropped there: in the air it levels the vehicle on its
        descent's thrust for one sample.
    """

    above_ref_m: float = 0.05
    thrust_frac: float = 0.8
    climb_m_s: float = 0.1
    hold_s: float = 0.3
    average_tau_s: float = 0.25
    descent_tau_s: float = 1.0
    near_ground_m: float = 0.10
    impact_m_s: float = 0.15
    impact_window_s: float = 0.1
    suspect_m_s: float = 0.075

    def __post_init__(self) -> None:
        _require_positive(self, "touchdown criteria")


class TouchdownDetector:
    """Touchdown decided by physics (:class:`TouchdownCriteria`), fed once per state sample of
    the landing; latched.

    Parameters
    ----------
    criteria : TouchdownCriteria, optional
        Thresholds.
    g_m_s2 : float
        Gravity, for the climb rate the thrust explains [m/s^2].
    """

    def __init__(self, criteria: TouchdownCriteria | None = None, g_m_s2: float = 9.81) -> None:
        self.criteria = criteria if criteria is not None else TouchdownCriteria()
        self.g_m_s2 = float(g_m_s2)
        # (t, climb rate, climb rate the thrust explains since the previous sample) over the
        # impact window
        self._recent: list[tuple[float, float, float]] = []
        self._impact_at = math.nan
        self._impact_from = math.nan
        self.landed = False
        self.t_touchdown_s = math.nan
        self._t: float | None = None
        self._sent = math.nan
        self._thrust = math.nan
        self._climb = 0.0
        self._descent = math.nan
        self._since = math.nan

    def update(self, t_s: float, vz_m_s: float, thrust_frac: float, above_ref_m: float = 0.0,
               height_m: float = math.inf) -> bool:
        """Feed one sample of the landing; True from touchdown on.

        Parameters
        ----------
        t_s : float
            Vehicle time [s].
        vz_m_s : float
            Estimated climb rate [m/s].
        thrust_frac : float
            The thrust sent since the previous sample (any unit, e.g. hover thrusts).
        above_ref_m : float
            Estimated height above the landing reference [m].
        height_m : float
            Estimated height above the arming point [m] (inf: not known).
        """
        if self.landed:
            return True
        c = self.criteria
        if self._t is None:
            self._t, self._sent = float(t_s), float(thrust_frac)
            self._thrust = self._descent = float(thrust_frac)
            self._climb = float(vz_m_s)
            return False
        dt = max(0.0, t_s - self._t)
        self._t = float(t_s)
        # an impact is suspected on the first sample of a stop (the loop must not answer it),
        # confirmed once the stop is whole and has lasted the window, dropped if the descent
        # resumes or the stop stays partial for two windows
        hit = self._impact(float(t_s), float(vz_m_s), dt)
        if hit is not None:
            if math.isnan(self._impact_at):
                self._impact_at, self._impact_from = float(t_s), hit
        elif (not self._stopped(float(vz_m_s), self._impact_from, whole=False)
              or t_s - self._impact_at > 2.0 * c.impact_window_s):
            self._impact_at = math.nan
        if (t_s - self._impact_at >= c.impact_window_s
                and self._stopped(float(vz_m_s), self._impact_from, whole=True)):
            self.landed = True
            self.t_touchdown_s = float(t_s)
            return True
        k = -math.expm1(-dt / c.average_tau_s)
        self._thrust += k * (self._sent - self._thrust)
        self._climb += k * (float(vz_m_s) - self._climb)
        self._sent = float(thrust_frac) if math.isfinite(thrust_frac) else self._sent
        held = self._thrust < c.thrust_frac * self._descent or above_ref_m > c.above_ref_m
        resting = held and abs(self._climb) <= c.climb_m_s
        if resting and height_m <= c.near_ground_m:
            self.landed = True
            self.t_touchdown_s = float(t_s)
            return True
        if not resting:
            # the descent's thrust is learned while the vehicle is carried by it
            self._descent += -math.expm1(-dt / c.descent_tau_s) * (self._thrust - self._descent)
            self._since = math.nan
            return False
        if math.isnan(self._since):
            self._since = float(t_s)
        if t_s - self._since >= c.hold_s:
            self.landed = True
            self.t_touchdown_s = float(t_s)
        return self.landed

    @property
    def contact_suspected(self) -> bool:
        """An impact seen and not yet confirmed (:class:`TouchdownCriteria`): the caller keeps
        the vehicle level on the thrust it descended with until it is, so a loop does not fight
        the ground's stop meanwhile."""
        return not self.landed and not math.isnan(self._impact_at)

    def _impact(self, t_s: float, vz_m_s: float, dt: float) -> float | None:
        """The ground stopped the descent within the impact window (:class:`TouchdownCriteria`):
        from the newest sample at or before ``t_s - impact_window_s`` to now. Returns the climb
        rate before the stop, or None."""
        c = self.criteria
        if not self._recent:
            self._recent.append((t_s - dt, self._climb, 0.0))
        sent = self._sent if math.isfinite(self._sent) else self._descent
        # the climb rate the thrust explains, against the descent's own thrust (what held the
        # descent steady), so a hover thrust that is off explains nothing by itself
        rel = sent / self._descent if self._descent > 0.0 else 1.0
        self._recent.append((t_s, vz_m_s, self.g_m_s2 * (rel - 1.0) * dt))
        while len(self._recent) > 2 and self._recent[1][0] <= t_s - c.impact_window_s:
            self._recent.pop(0)
        _, vz0, _ = self._recent[0]
        explained = sum(e for _, _, e in self._recent[1:])
        # the last sample's own step: the first sample after a contact may catch a part of the
        # stop only, but all of that part within one sample
        _, vz_prev, _ = self._recent[-2]
        step = vz_m_s - vz_prev - self._recent[-1][2]
        # a steady descent (its mean too, not the trough of a swing in the air) stopped
        if (vz0 <= -c.impact_m_s and self._climb <= -c.impact_m_s
                and (self._stopped(vz_m_s - explained, vz0, whole=False) or step >= c.suspect_m_s)):
            return vz0
        return None

    def _stopped(self, vz_m_s: float, before_m_s: float, whole: bool) -> bool:
        """A climb rate that has kept the ground's stop: above the descent's ``before_m_s`` by
        ``impact_m_s``, and with ``whole`` by half of it at least too (the ground takes all of
        it, the estimate follows within a sample or two; an estimate's correction in the air
        takes a part). Not a climb rate near zero: an inertial estimate's velocity
        reads on after the stop, either way (PX4 SIH's EKF2 read -0.1 to -0.3 m/s for seconds
        with the vehicle on the ground and its position still; the plant's EKF2-like estimate
        -0.13 to -0.18 after one 0.47 m/s stop, +0.12 to +0.19 after another), where a vehicle
        in the air, levelled on the thrust it descended with, goes back to its descent."""
        gain = vz_m_s - before_m_s
        return gain >= self.criteria.impact_m_s and (not whole or gain >= -0.5 * before_m_s)
