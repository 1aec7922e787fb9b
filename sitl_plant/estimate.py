"""The reporting model: what the autopilot reports instead of the plant's true state.

A real autopilot sends its estimator's output, not the simulator's truth: EKF2 on PX4 SIH
reports a position that wanders 0.2-0.8 m from the truth over a minute, a velocity with about
0.02 m/s of high-frequency noise that at times disagrees with the position's rate, and all of it
some 20 ms late (mavlink.md section 8.3, the issue's analysis of the real-SITL logs). This module
builds that estimate from the plant's truth history (:class:`~sitl_plant.airframe.ReportingModel`
states the terms); the server sends it in LOCAL_POSITION_NED, ODOMETRY, GLOBAL_POSITION_INT,
ALTITUDE, VFR_HUD and ATTITUDE(_QUATERNION), the truth log writes it beside the truth, and an
in-process run can fly on it. Plant time only, no clocks; own rotations (no offboard_fxt math).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from sitl_plant.airframe import REPORT_DELAY_MAX_S, ReportingModel
from sitl_plant.physics import PlantState

INERTIAL_DAMPING = 1.0 / math.sqrt(2.0)
"""Damping ratio of the correction that bounds the inertial error (:class:`InertialError`)."""


def _qmul(a, b) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


class InertialError:
    """The velocity and position error of an estimator that integrates a noisy accelerometer.

    Per NED axis ``e_p' = e_v``, ``e_v' = a_n - 2 zeta w e_v - w^2 e_p`` (``w = 2 pi fusion_hz``,
    ``zeta`` :data:`INERTIAL_DAMPING`), driven by white acceleration noise of density
    ``std^2 / rate_hz`` per body FRD axis turned into NED by the vehicle's attitude. Advanced
    with the exact discretisation over any elapsed time (transition ``expm(A dt)`` and the
    noise covariance by Van Loan's method, cached per interval), so its statistics do not depend
    on how often it is advanced.

    Parameters
    ----------
    std_frd_m_s2 : array of 3 floats
        Acceleration noise per refresh, body FRD [m/s^2].
    rate_hz : float
        Refresh rate the noise refers to [Hz].
    fusion_hz : float
        Natural frequency of the correction [Hz].
    rng : numpy.random.Generator
        Its own noise stream.
    """

    def __init__(self, std_frd_m_s2, rate_hz: float, fusion_hz: float, rng) -> None:
        self.density_sqrt = np.asarray(std_frd_m_s2, dtype=float) / math.sqrt(rate_hz)
        w = 2.0 * math.pi * fusion_hz
        self._a = np.array([[0.0, 1.0], [-w * w, -2.0 * INERTIAL_DAMPING * w]])
        self._rng = rng
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self.state = np.zeros((2, 3))  # rows e_p [m], e_v [m/s]; columns NED

    def _discrete(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        key = round(dt, 9)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        from scipy.linalg import expm

        m = np.zeros((4, 4))
        m[:2, :2] = -self._a
        m[1, 3] = 1.0  # B B^T with B = (0, 1)
        m[2:, 2:] = self._a.T
        e = expm(m * dt)
        phi = e[2:, 2:].T
        q = phi @ e[:2, 2:]
        l11 = math.sqrt(max(q[0, 0], 0.0))
        l21 = q[1, 0] / l11 if l11 > 0.0 else 0.0
        l22 = math.sqrt(max(q[1, 1] - l21 * l21, 0.0))
        out = (phi, np.array([[l11, 0.0], [l21, l22]]))
        if len(self._cache) < 64:
            self._cache[key] = out
        return out

    def advance(self, dt: float, r_ned_frd: np.ndarray, driven: bool) -> None:
        """Advance by ``dt`` [s] with the attitude ``r_ned_frd`` (body FRD -> NED rotation
        matrix) of the interval; ``driven`` False: no new error enters (the correction acts)."""
        if dt <= 0.0:
            return
        phi, chol = self._discrete(dt)
        x = phi @ self.state
        if driven:
            n = self._rng.standard_normal((2, 3)) * self.density_sqrt
            x += chol @ (n @ r_ned_frd.T)
        self.state = x


def _rotmat(q) -> np.ndarray:
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


class Estimator:
    """The estimate of a :class:`~sitl_plant.vehicle.SimVehicle` under a reporting model.

    The estimate is refreshed on a fixed grid of ``rate_hz`` in plant time and held in between,
    so every message and the truth log see the same value at the same time. A refresh at
    ``t_k = k / rate_hz`` reports the truth at ``t_k - delay_s`` (whole physics steps) plus the
    noise terms; the Gauss-Markov terms advance exactly over the time since the last refresh
    (``x <- a x + std sqrt(1 - a^2) n``, ``a = exp(-dt / tau)``), so they do not depend on how
    often anyone asks.

    Parameters
    ----------
    model : ReportingModel
        The terms.
    vehicle : SimVehicle
        Vehicle whose truth is reported (its physics step and current state).
    seed : int
        Seed of the noise (independent of the disturbance's and the IMU's draws).
    """

    def __init__(self, model: ReportingModel, vehicle, seed: int = 1) -> None:
        self.model = model
        self.vehicle = vehicle
        self._dt = vehicle.dt_s
        self._n_hist = int(math.ceil(REPORT_DELAY_MAX_S / self._dt)) + 2
        self._hist = np.empty((self._n_hist, 13))
        self._hist[:] = vehicle._x[:13]
        self._k_now = 0
        self._lag = int(round(model.delay_s / self._dt))
        self._rng = np.random.default_rng([int(seed), 0xE57])
        self._wander = np.zeros(3)
        self._bias = np.zeros(3)
        self._wander_std = np.array(model.pos_wander_std_m)
        self._bias_std = np.array(model.vel_bias_std_m_s)
        # The wander is a Gauss-Markov process smoothed by a first-order low-pass: EKF2 drifts
        # smoothly (its position's residual after a 1 s fit is 2-3 mm on PX4 SIH), a plain
        # first-order process would put centimetres of roughness into the position.
        tau = model.pos_wander_tau_s
        self._raw_std = self._wander_std * math.sqrt((tau + model.pos_wander_smooth_s) / tau)
        self._wander_raw = np.zeros(3)
        if self._wander_std.any():
            self._wander = self._wander_std * self._rng.standard_normal(3)  # stationary start
            self._wander_raw = self._wander.copy()
        if self._bias_std.any():
            self._bias = self._bias_std * self._rng.standard_normal(3)
        self._vel_std = np.array(model.vel_noise_std_m_s)
        self._pos_std = np.array(model.pos_noise_std_m)
        self._att_std = np.array(model.att_noise_std_rad)
        # Ground drift (ReportingModel): velocity error g_v and position error g_p, zero until
        # the vehicle stands armed on the ground.
        self._gv = np.zeros(3)
        self._gp = np.zeros(3)
        self._gv_std = np.array(model.ground_vel_drift_std_m_s)
        self._ground_rng = np.random.default_rng([int(seed), 0x6D1])
        # The tilt-coupled part of the velocity error (ReportingModel.ground_tilt_vel_m_s).
        self._gt = np.zeros(3)
        self._has_ground = bool(self._gv_std.any()) or model.ground_tilt_vel_m_s > 0.0
        self._release_tau_s = np.array(model.ground_drift_release_tau_s, dtype=float)
        self._has_wander = bool(self._wander_std.any())
        self._has_bias = bool(self._bias_std.any())
        self._has_att = bool(self._att_std.any())
        self._inertial = None
        if any(model.inertial_noise_std_m_s2):
            # its own stream: the other terms draw as they did without it
            self._inertial = InertialError(model.inertial_noise_std_m_s2, model.rate_hz,
                                           model.inertial_fusion_hz,
                                           np.random.default_rng([int(seed), 0xE58]))
        self._out: PlantState | None = None
        self._out_k = -1
        self._tick = -1
        self._t_tick = 0.0
        self._cached: PlantState | None = None

    def _ground_drift(self, el: float) -> None:
        """Advance the ground drift over ``el`` seconds: driven while the vehicle stands armed
        on the ground, decaying (no new drift) otherwise; its own random stream, so the other
        terms' draws do not depend on it."""
        m = self.model
        v = self.vehicle
        if not v.armed:
            self._gv[:] = 0.0
            self._gp[:] = 0.0
            self._gt[:] = 0.0
            return
        if v._ground:
            a = math.exp(-el / m.ground_vel_drift_tau_s)
            gv = a * self._gv + self._gv_std * math.sqrt(1 - a * a) * self._ground_rng.standard_normal(3)
            b = math.exp(-el / m.ground_pos_tau_s)
            c = math.exp(-el / m.ground_tilt_vel_tau_s)
            w, x, y, z = (float(u) for u in v._x[6:10])
            # horizontal part of the body's thrust axis (-z FRD) in NED: where the vehicle leans
            lean = (-2.0 * (x * z + w * y), -2.0 * (y * z - w * x), 0.0)
            k = m.ground_tilt_vel_m_s
            gt = np.array([c * self._gt[j] + (1.0 - c) * (-k * lean[j]) for j in range(3)])
        else:
            # math.exp per axis, as the batched fleet computes it (bit-for-bit equal flights)
            a = b = np.array([math.exp(-el / tau) for tau in self._release_tau_s])
            gv = a * self._gv
            gt = a * self._gt
        # the position follows the velocity error's integral (trapezoid over the step), pulled back
        self._gp = b * self._gp + 0.5 * ((self._gv + self._gt) + (gv + gt)) * el
        self._gv = gv
        self._gt = gt

    def reset(self) -> None:
        """Forget the history (the vehicle's state was set from outside): it reads as the
        current state back to the longest delay."""
        self._hist[:] = self.vehicle._x[:13]
        self._k_now = self.vehicle._k
        self._cached = None
        self._out = None

    def record(self, k: int, x: np.ndarray) -> None:
        """Store the truth after physics step ``k`` (called by the vehicle after every step)."""
        self._hist[k % self._n_hist] = x[:13]
        self._k_now = k

    def sample(self) -> PlantState:
        """The estimate the autopilot reports at the vehicle's current time (NED/FRD).

        Position, velocity and attitude are the estimate; the body rate is the rate loop's
        measured gyro (not delayed: PX4 reports its filtered gyro); rotor thrusts, ground
        contact and acceleration are the truth's. Repeated calls between two physics steps
        return the same object (the server asks once per message).
        """
        v = self.vehicle
        if self._out is not None and self._out_k == v._k:
            return self._out
        t = v.t_s
        tick = int(math.floor(t * self.model.rate_hz + 1e-6))
        if tick != self._tick or self._cached is None:
            self._refresh(tick)
        c = self._cached
        s = v.state
        self._out = PlantState(t, c.pos_ned_m, c.vel_ned_m_s, c.q_wxyz, v.measured_rate_frd_rad_s,
                               s.rotor_thrust_n, s.on_ground, s.accel_ned_m_s2)
        self._out_k = v._k
        return self._out

    def _refresh(self, tick: int) -> None:
        m = self.model
        t_tick = tick / m.rate_hz
        el = t_tick - self._t_tick if self._tick >= 0 else 0.0
        self._tick, self._t_tick = tick, t_tick
        n = self._rng.standard_normal(15)  # one draw per refresh: wander, bias, pos, vel, att
        if el > 0.0 and self._has_ground:
            self._ground_drift(el)
        # An inertial estimate (EKF2's, sih_quadx_ekf2) standing armed on the ground holds its
        # wander and velocity bias (the inertial error gets no new noise there either): the
        # ground drift, fitted to the real take-offs, stands for EKF2 there, and its in-flight
        # terms running on would move the estimate several times further than EKF2 did.
        # Disarmed they run (EKF2 moved 2-13 cm in the second before arming, motors stopped).
        # The white-noise estimate (sih_quadx and the family) runs them everywhere, as it always
        # has. The draws above are made either way, so the other terms' streams do not depend on it.
        v = self.vehicle
        if el > 0.0 and not (self._inertial is not None and v._ground and v.armed):
            if self._has_wander:
                a = math.exp(-el / m.pos_wander_tau_s)
                self._wander_raw = a * self._wander_raw + self._raw_std * math.sqrt(1 - a * a) * n[0:3]
                self._wander += (1.0 - math.exp(-el / m.pos_wander_smooth_s)) * (self._wander_raw - self._wander)
            if self._has_bias:
                a = math.exp(-el / m.vel_bias_tau_s)
                self._bias = a * self._bias + self._bias_std * math.sqrt(1 - a * a) * n[3:6]
        # The truth at t_tick - delay, from the history (the refresh grid is at or before now).
        k_tick = int(round(t_tick / self._dt))
        k = min(self._k_now, k_tick) - self._lag
        k = max(k, self._k_now - self._n_hist + 1, 0)
        h = self._hist[k % self._n_hist]
        pos = h[0:3] + self._wander + self._pos_std * n[6:9]
        vel = h[3:6] + self._bias + self._vel_std * n[9:12]
        if self._inertial is not None:
            # in flight: on the ground the ground drift (fitted to the real take-offs) stands for
            # what the spinning motors' accelerometer noise does to the estimate
            self._inertial.advance(el, _rotmat(h[6:10]), not self.vehicle._ground)
            pos = pos + self._inertial.state[0]
            vel = vel + self._inertial.state[1]
        if self._has_ground:
            pos = pos + self._gp
            vel = vel + (self._gv + self._gt)
        q = (h[6], h[7], h[8], h[9])
        if self._has_att:
            e0, e1, e2 = (self._att_std * n[12:15]).tolist()
            en = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
            if en > 0:
                sn = math.sin(0.5 * en) / en
                q = _qmul(q, (math.cos(0.5 * en), e0 * sn, e1 * sn, e2 * sn))
        qn = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        if q[0] < 0:
            qn = -qn
        qa = np.array(q) / qn
        self._cached = PlantState(t_tick, pos, vel, qa)


FIT_WINDOW_S = 1.0
"""Window of the local fit that defines the estimate's noise figures (:func:`fit_residual_std`)."""
FIT_ORDER = 2
"""Order of that fit."""
FIT_RATE_HZ = 30.0
"""Sample rate of that fit (the telemetry's LOCAL_POSITION_NED rate)."""


def _autocov(a: np.ndarray, g: np.ndarray, density: float, c: np.ndarray, dt: float, n: int) -> np.ndarray:
    """Autocovariance at lags ``0, dt, ..., (n-1) dt`` of ``c x`` for ``x' = a x + g w``, ``w``
    white of two-sided density ``density`` (stationary)."""
    from scipy.linalg import expm, solve_continuous_lyapunov

    sig = solve_continuous_lyapunov(a, -density * np.outer(g, g))
    phi = expm(a * dt)
    out = np.empty(n)
    m = sig
    for k in range(n):
        out[k] = float(c @ m @ c)
        m = phi @ m
    return out


@functools.lru_cache(maxsize=32)
def fit_residual_std(model: ReportingModel, rate_hz: float = FIT_RATE_HZ,
                     window_s: float = FIT_WINDOW_S, order: int = FIT_ORDER) -> tuple[np.ndarray, np.ndarray]:
    """The estimate's noise as a log shows it: the standard deviation of the reported velocity's
    and position's error after a local polynomial fit (:func:`sitl_plant.analysis.hf_noise_std`:
    ``order`` over ``window_s``, samples at ``rate_hz``), computed from the model's terms.

    Exact for the stationary terms sampled at ``rate_hz`` (the fit's residual is a linear filter,
    its variance ``c' R c`` with ``R`` the terms' autocovariance); the refresh's hold and the
    delay are ignored, and the inertial term is taken for a level vehicle (body axes = NED axes).

    Parameters
    ----------
    model : ReportingModel
    rate_hz, window_s, order : float, float, int
        The fit (default: 30 Hz samples, 1 s, order 2, as measured on the real logs).

    Returns
    -------
    vel_m_s, pos_m : ndarray (3,)
        Per NED axis.
    """
    from scipy.signal import savgol_coeffs

    half = int(math.floor(0.5 * window_s * rate_hz + 1e-9))
    n = 2 * half + 1
    resid = -savgol_coeffs(n, order)
    resid[half] += 1.0
    lags = np.arange(n) / rate_hz
    dt = 1.0 / rate_hz
    diff = np.abs(np.subtract.outer(np.arange(n), np.arange(n)))

    def var(r: np.ndarray) -> float:
        return float(resid @ r[diff] @ resid)

    white = np.zeros(n)
    white[0] = 1.0
    vel = np.zeros(3)
    pos = np.zeros(3)
    w = 2.0 * math.pi * model.inertial_fusion_hz
    a_in = np.array([[0.0, 1.0], [-w * w, -2.0 * INERTIAL_DAMPING * w]])
    g_in = np.array([0.0, 1.0])
    r_in_p = _autocov(a_in, g_in, 1.0, np.array([1.0, 0.0]), dt, n)
    r_in_v = _autocov(a_in, g_in, 1.0, np.array([0.0, 1.0]), dt, n)
    tw, ts = model.pos_wander_tau_s, model.pos_wander_smooth_s
    a_w = np.array([[-1.0 / tw, 0.0], [1.0 / ts, -1.0 / ts]])
    r_w = _autocov(a_w, np.array([1.0, 0.0]), 2.0 / tw, np.array([0.0, 1.0]), dt, n)
    r_w *= 1.0 / r_w[0]  # unit stationary variance: the model states the smoothed std
    r_b = np.exp(-lags / model.vel_bias_tau_s)
    for i in range(3):
        s_in = model.inertial_noise_std_m_s2[i] ** 2 / model.rate_hz
        vel[i] = var(model.vel_noise_std_m_s[i] ** 2 * white + model.vel_bias_std_m_s[i] ** 2 * r_b
                     + s_in * r_in_v)
        pos[i] = var(model.pos_noise_std_m[i] ** 2 * white + model.pos_wander_std_m[i] ** 2 * r_w
                     + s_in * r_in_p)
    vel, pos = np.sqrt(vel), np.sqrt(pos)
    vel.setflags(write=False)
    pos.setflags(write=False)
    return vel, pos
