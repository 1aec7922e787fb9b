"""Trajectory pieces: the smooth building blocks a mission's segments are turned into.

Every piece is a pure function of its local time ``tau`` in ``[0, duration_s]`` that returns the
position and its first three time derivatives in the world ENU frame. Pieces start and end in a
state that the next piece starts from (at rest, zero acceleration), so position, velocity and
acceleration are continuous across joins (jerk is continuous inside pieces and across curve and
spline ends; a minimum-jerk line starts and ends with jerk ``60 D / T^3``):

* :class:`MinJerkLine` - rest-to-rest straight line with the minimum-jerk quintic profile
  (takeoff, goto, entry transitions);
* :class:`DescentPiece` - a vertical descent at a constant speed with smooth ramps at both ends
  (land);
* :class:`HoldPiece` - stationary;
* :class:`PhaseCurve` - a closed-form curve ``p(theta)`` (helix, circle, figure-eight) flown with
  a phase whose rate ramps smoothly from 0 to ``omega`` and back to 0, so the curve is entered
  and left at rest without a velocity or acceleration jump;
* :class:`SplinePiece` - a clamped quintic interpolating spline through points (waypoints, CSV),
  which is the minimum-jerk interpolant for the given knot times; it starts and ends at rest.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

# Minimum-jerk smoothstep s(u) = 10u^3 - 15u^4 + 6u^5 and its constants.
MINJERK_PEAK_SPEED = 1.875
"""Peak of ``ds/du`` of the minimum-jerk smoothstep: peak speed = 1.875 D / T."""
MINJERK_PEAK_ACCEL = 10.0 / math.sqrt(3.0)
"""Peak of ``|d2s/du2|``: peak acceleration = 5.7735 D / T^2."""


def smoothstep(u: float) -> tuple[float, float, float, float]:
    """Minimum-jerk smoothstep and its first three derivatives with respect to ``u``.

    Parameters
    ----------
    u : float
        Normalised time, clipped to ``[0, 1]``.

    Returns
    -------
    s, ds, d2s, d3s : float
        ``s(u) = 10u^3 - 15u^4 + 6u^5`` and derivatives; ``s`` goes from 0 to 1 with zero first
        and second derivatives at both ends.
    """
    u = min(max(u, 0.0), 1.0)
    u2 = u * u
    s = u2 * u * (10.0 - 15.0 * u + 6.0 * u2)
    ds = 30.0 * u2 * (1.0 - u) ** 2
    d2s = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u2)
    d3s = 60.0 * (1.0 - 6.0 * u + 6.0 * u2)
    return s, ds, d2s, d3s


def smoothstep_integral(u: float) -> float:
    """Integral of :func:`smoothstep` from 0 to ``u`` (``2.5u^4 - 3u^5 + u^6``; 0.5 at ``u = 1``)."""
    u = min(max(u, 0.0), 1.0)
    u4 = u**4
    return u4 * (2.5 - 3.0 * u + u * u)


Kinematics = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""``(pos_enu_m, vel_enu_m_s, acc_enu_m_s2, jerk_enu_m_s3)``, each of shape (3,)."""


class Piece:
    """Base class: a smooth piece of trajectory over local time ``[0, duration_s]``.

    Attributes
    ----------
    duration_s : float
        Length of the piece [s] (> 0).
    """

    duration_s: float

    def eval(self, tau_s: float) -> Kinematics:
        """Position [m] and derivatives [m/s, m/s^2, m/s^3] at local time ``tau_s`` [s]."""
        raise NotImplementedError

    def heading(self, tau_s: float) -> tuple[float, float, float] | None:
        """Direction of travel ``(yaw_rad, rate_rad_s, acc_rad_s2)``, or None where undefined.

        The angle may be any continuous determination (the trajectory unwraps it).
        """
        return None

    @property
    def start_pos_enu_m(self) -> np.ndarray:
        """Position at ``tau = 0`` [m]."""
        return self.eval(0.0)[0]

    @property
    def end_pos_enu_m(self) -> np.ndarray:
        """Position at ``tau = duration_s`` [m]."""
        return self.eval(self.duration_s)[0]


_Z3 = np.zeros(3)


@dataclass
class HoldPiece(Piece):
    """Stay at ``pos_enu_m`` [m] for ``duration_s`` [s] (zero velocity, acceleration, jerk)."""

    pos_enu_m: np.ndarray
    duration_s: float

    def eval(self, tau_s: float) -> Kinematics:
        return np.array(self.pos_enu_m, dtype=float), _Z3.copy(), _Z3.copy(), _Z3.copy()


@dataclass
class MinJerkLine(Piece):
    """Rest-to-rest straight line ``p = p0 + (p1 - p0) s(tau/T)`` (minimum jerk).

    Peak speed is ``1.875 |p1 - p0| / T`` and peak acceleration ``5.7735 |p1 - p0| / T^2``
    (:data:`MINJERK_PEAK_SPEED`, :data:`MINJERK_PEAK_ACCEL`).
    """

    p0_enu_m: np.ndarray
    p1_enu_m: np.ndarray
    duration_s: float

    def __post_init__(self) -> None:
        self.p0_enu_m = np.asarray(self.p0_enu_m, dtype=float)
        self.p1_enu_m = np.asarray(self.p1_enu_m, dtype=float)
        self._d = self.p1_enu_m - self.p0_enu_m

    def eval(self, tau_s: float) -> Kinematics:
        T = self.duration_s
        s, ds, d2s, d3s = smoothstep(tau_s / T)
        d = self._d
        return self.p0_enu_m + d * s, d * (ds / T), d * (d2s / T**2), d * (d3s / T**3)

    def heading(self, tau_s: float) -> tuple[float, float, float] | None:
        dxy = self._d[:2]
        if math.hypot(dxy[0], dxy[1]) < 0.05:  # a vertical move has no direction of travel
            return None
        return math.atan2(dxy[1], dxy[0]), 0.0, 0.0

    @staticmethod
    def duration_for_speed(distance_m: float, speed_m_s: float) -> float:
        """Duration [s] whose peak speed is ``speed_m_s`` over ``distance_m`` [m]."""
        return MINJERK_PEAK_SPEED * distance_m / speed_m_s


LAND_ACCEL_M_S2 = 0.5
"""Peak vertical acceleration of a landing descent's speed ramps [m/s^2] (a twentieth of g: the
thrust moves by 5 % of hover)."""


@dataclass
class DescentPiece(Piece):
    """Vertical descent at a constant speed, entered and left at rest (the land segment).

    From ``p0_enu_m`` down to ``z_end_m``: the speed ramps from 0 to ``speed_m_s`` along the
    minimum-jerk smoothstep (peak acceleration :data:`LAND_ACCEL_M_S2`), stays there, and ramps
    back to 0 at ``z_end_m``. A landing is decided by the ground stopping the vehicle, so the
    descent crosses the estimated ground at its cruise speed and goes on below it, where the
    ground of a vehicle whose estimated height is off still waits; it stops there only if
    nothing did (an autopilot's own landing likewise descends at a constant speed until its land
    detector fires). A drop shorter than the two ramps lowers the cruise speed to fit.

    Parameters
    ----------
    p0_enu_m : array (3,)
        Start [m].
    z_end_m : float
        Lowest height, below the start [m].
    speed_m_s : float
        Cruise speed [m/s] (> 0).
    """

    p0_enu_m: np.ndarray
    z_end_m: float
    speed_m_s: float

    def __post_init__(self) -> None:
        self.p0_enu_m = np.asarray(self.p0_enu_m, dtype=float)
        drop = float(self.p0_enu_m[2] - self.z_end_m)
        if not drop > 0.0 or not self.speed_m_s > 0.0:
            raise ValueError(f"a descent needs a positive drop and speed, found {drop:g} m at {self.speed_m_s:g} m/s")
        # a ramp over T covers v T / 2 at a peak acceleration 1.875 v / T
        v = min(float(self.speed_m_s), math.sqrt(drop * LAND_ACCEL_M_S2 / MINJERK_PEAK_SPEED))
        self._v = v
        self._ramp_s = MINJERK_PEAK_SPEED * v / LAND_ACCEL_M_S2
        self._cruise_s = max(0.0, (drop - v * self._ramp_s) / v)
        self.duration_s = 2.0 * self._ramp_s + self._cruise_s

    def eval(self, tau_s: float) -> Kinematics:
        v, Ta, Tc = self._v, self._ramp_s, self._cruise_s
        tau = min(max(tau_s, 0.0), self.duration_s)
        if tau < Ta:
            u = tau / Ta
            s, ds, d2s, _ = smoothstep(u)
            dz, vz, az, jz = -v * Ta * smoothstep_integral(u), -v * s, -v * ds / Ta, -v * d2s / Ta**2
        elif tau <= Ta + Tc:
            dz, vz, az, jz = -v * (0.5 * Ta + (tau - Ta)), -v, 0.0, 0.0
        else:
            u = (tau - Ta - Tc) / Ta
            s, ds, d2s, _ = smoothstep(u)
            dz = -v * (0.5 * Ta + Tc + u * Ta - Ta * smoothstep_integral(u))
            vz, az, jz = -v * (1.0 - s), v * ds / Ta, v * d2s / Ta**2
        p = self.p0_enu_m.copy()
        p[2] += dz
        return p, np.array([0.0, 0.0, vz]), np.array([0.0, 0.0, az]), np.array([0.0, 0.0, jz])


class Curve:
    """A closed-form curve ``p(theta)`` with derivatives with respect to the phase ``theta``."""

    def derivs(self, theta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``p, dp/dtheta, d2p/dtheta2, d3p/dtheta3`` at ``theta`` [rad] (world ENU, m per rad^k)."""
        raise NotImplementedError


@dataclass
class HelixCurve(Curve):
    """Cylindrical spiral ``c + (r cos th, r sin th, (vz/omega)(th - th0))`` (paper, section 13).

    ``climb_per_rad_m`` is ``vz / omega`` [m/rad]; with 0 the curve is a circle at ``centre`` z.
    """

    centre_enu_m: np.ndarray
    radius_m: float
    theta0_rad: float
    climb_per_rad_m: float

    def derivs(self, theta: float):
        r, c, s = self.radius_m, math.cos(theta), math.sin(theta)
        k = self.climb_per_rad_m
        p = np.array(self.centre_enu_m, dtype=float) + np.array(
            [r * c, r * s, k * (theta - self.theta0_rad)]
        )
        return (
            p,
            np.array([-r * s, r * c, k]),
            np.array([-r * c, -r * s, 0.0]),
            np.array([r * s, -r * c, 0.0]),
        )


@dataclass
class Figure8Curve(Curve):
    """Lemniscate of Gerono ``c + R(rot) (ax sin th, ay sin 2th)`` in a horizontal plane.

    ``ax``, ``ay`` are the half-widths along the rotated x and y axes [m]; the curve passes
    through the centre at ``th = 0`` and ``th = pi``. Its tangent never vanishes.
    """

    centre_enu_m: np.ndarray
    half_width_x_m: float
    half_width_y_m: float
    rotation_rad: float

    def __post_init__(self) -> None:
        self._cr, self._sr = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        self._c = tuple(float(x) for x in self.centre_enu_m)

    def derivs(self, theta: float):
        # plain floats: this runs at every control tick, small numpy ops would dominate
        ax, ay, cr, sr = self.half_width_x_m, self.half_width_y_m, self._cr, self._sr
        s1, c1 = math.sin(theta), math.cos(theta)
        s2, c2 = math.sin(2 * theta), math.cos(2 * theta)
        loc = (
            (ax * s1, ay * s2),
            (ax * c1, 2 * ay * c2),
            (-ax * s1, -4 * ay * s2),
            (-ax * c1, -8 * ay * c2),
        )
        out = []
        for k, (x, y) in enumerate(loc):
            base = self._c if k == 0 else (0.0, 0.0, 0.0)
            out.append(np.array([base[0] + cr * x - sr * y, base[1] + sr * x + cr * y, base[2]]))
        return tuple(out)


@dataclass
class PhaseCurve(Piece):
    """Fly a :class:`Curve` with a phase rate that ramps 0 -> ``omega`` -> 0 (minimum-jerk ramps).

    ``theta'(tau) = omega s(tau/T_r)`` during the first ``ramp_s``, ``omega`` in the middle and
    ``omega (1 - s(.))`` during the last ``ramp_s``, with ``s`` the minimum-jerk smoothstep. At
    both ends ``theta' = theta'' = theta''' = 0``, so the piece starts and ends at rest with zero
    acceleration and jerk: joins to rest-to-rest neighbours are continuous in p, v, a and jerk.
    Chain rule: ``v = p_th th'``, ``a = p_thth th'^2 + p_th th''``,
    ``j = p_ththth th'^3 + 3 p_thth th' th'' + p_th th'''``.
    """

    curve: Curve
    theta0_rad: float
    omega_rad_s: float
    duration_s: float
    ramp_s: float

    def __post_init__(self) -> None:
        if not 0 < 2 * self.ramp_s <= self.duration_s + 1e-12:
            raise ValueError("ramp_s must be positive and at most half of duration_s")
        self._steady_s = self.duration_s - 2 * self.ramp_s

    def phase(self, tau_s: float) -> tuple[float, float, float, float]:
        """Phase ``theta`` [rad] and its first three time derivatives at local time ``tau_s``."""
        w, Tr = self.omega_rad_s, self.ramp_s
        tau = min(max(tau_s, 0.0), self.duration_s)
        half = 0.5 * w * Tr  # phase swept by one ramp (integral of s over [0,1] is 1/2)
        if tau < Tr:
            u = tau / Tr
            s, ds, d2s, _ = smoothstep(u)
            return (
                self.theta0_rad + w * Tr * smoothstep_integral(u),
                w * s,
                w * ds / Tr,
                w * d2s / Tr**2,
            )
        if tau <= Tr + self._steady_s:
            return self.theta0_rad + half + w * (tau - Tr), w, 0.0, 0.0
        u = (tau - Tr - self._steady_s) / Tr
        s, ds, d2s, _ = smoothstep(u)
        th = self.theta0_rad + half + w * self._steady_s + w * Tr * (u - smoothstep_integral(u))
        return th, w * (1.0 - s), -w * ds / Tr, -w * d2s / Tr**2

    @property
    def theta_end_rad(self) -> float:
        """Phase at the end of the piece [rad]."""
        return self.theta0_rad + self.omega_rad_s * (self.ramp_s + self._steady_s)

    def eval(self, tau_s: float) -> Kinematics:
        th, th1, th2, th3 = self.phase(tau_s)
        p, d1, d2, d3 = self.curve.derivs(th)
        v = d1 * th1
        a = d2 * th1**2 + d1 * th2
        j = d3 * th1**3 + 3.0 * d2 * th1 * th2 + d1 * th3
        return p, v, a, j

    def heading(self, tau_s: float) -> tuple[float, float, float] | None:
        # The tangent with respect to the phase is defined even at rest (theta' = 0), so the
        # heading is continuous through the ramps; it points along the direction of motion.
        th, th1, th2, _ = self.phase(tau_s)
        _, d1, d2, d3 = self.curve.derivs(th)
        sgn = 1.0 if self.omega_rad_s >= 0 else -1.0
        tx, ty = sgn * d1[0], sgn * d1[1]
        txp, typ = sgn * d2[0], sgn * d2[1]
        txpp, typp = sgn * d3[0], sgn * d3[1]
        n = tx * tx + ty * ty
        if n < 1e-12:
            return None
        c = tx * typ - ty * txp
        c_th = tx * typp - ty * txpp
        n_th = 2.0 * (tx * txp + ty * typ)
        psi_th = c / n
        psi_thth = (c_th * n - c * n_th) / (n * n)
        return math.atan2(ty, tx), psi_th * th1, psi_thth * th1**2 + psi_th * th2


class _FastPoly:
    """Piecewise polynomial of a scipy spline, evaluated with its derivatives in one lookup.

    scipy's BSpline call costs tens of microseconds per derivative; a reference is sampled at
    every control tick, so the coefficients of p and its derivatives are precomputed per interval.
    """

    def __init__(self, spline, n_derivs: int) -> None:
        # scipy.interpolate is imported on first use: it costs a second of start-up otherwise
        from scipy.interpolate import BSpline, PPoly

        if np.ndim(spline.c) == 1:
            pp = PPoly.from_spline(spline)
            c = np.asarray(pp.c, dtype=float)  # (k+1, m) highest power first
        else:  # PPoly.from_spline takes scalar splines only: one per column
            pps = [
                PPoly.from_spline(BSpline(spline.t, spline.c[:, j], spline.k))
                for j in range(spline.c.shape[1])
            ]
            pp = pps[0]
            c = np.stack([q.c for q in pps], axis=-1)  # (k+1, m, n)
        self.x = np.asarray(pp.x, dtype=float)
        self.coefs = [c]
        for _ in range(n_derivs):
            k = c.shape[0] - 1
            if k == 0:
                c = np.zeros_like(c[:1])
            else:
                mult = np.arange(k, 0, -1, dtype=float).reshape((-1,) + (1,) * (c.ndim - 1))
                c = c[:-1] * mult
            self.coefs.append(c)
        self._lo, self._hi = float(self.x[0]), float(self.x[-1])
        self._m = len(self.x) - 1

    def __call__(self, t: float) -> list:
        """Values of the polynomial and its derivatives at ``t`` (clamped to the knots)."""
        t = min(max(t, self._lo), self._hi)
        i = min(max(bisect.bisect_right(self.x, t) - 1, 0), self._m - 1)
        dt = t - self.x[i]
        out = []
        for c in self.coefs:
            ci = c[:, i]
            acc = ci[0]
            for row in ci[1:]:
                acc = acc * dt + row
            out.append(acc)
        return out


class SplinePiece(Piece):
    """Clamped quintic interpolating spline through ``points`` at ``times`` (minimum jerk).

    Velocity and acceleration are zero at both ends, so it joins rest-to-rest neighbours with
    continuous p, v, a. Among all C2 interpolants with these end conditions the quintic spline
    with knots at the data times minimises the integral of squared jerk.

    Parameters
    ----------
    times_s : array (N,)
        Strictly increasing knot times starting at 0 [s].
    points_enu_m : array (N, 3)
        Points to pass through [m].
    yaw_rad : array (N,), optional
        Unwrapped yaw samples [rad] interpolated the same way (CSV yaw column).
    """

    def __init__(self, times_s, points_enu_m, yaw_rad=None) -> None:
        from scipy.interpolate import make_interp_spline

        t = np.asarray(times_s, dtype=float)
        P = np.asarray(points_enu_m, dtype=float)
        zero = np.zeros(3)
        bc = ([(1, zero), (2, zero)], [(1, zero), (2, zero)])
        self._spl = _FastPoly(make_interp_spline(t, P, k=5, bc_type=bc), 3)
        self.times_s = t
        self.knots_enu_m = P
        self.duration_s = float(t[-1] - t[0])
        self._t0 = float(t[0])
        self._yaw = None
        if yaw_rad is not None:
            y = np.asarray(yaw_rad, dtype=float)
            bc1 = ([(1, 0.0), (2, 0.0)], [(1, 0.0), (2, 0.0)])
            self._yaw = _FastPoly(make_interp_spline(t, y, k=5, bc_type=bc1), 2)
        self._heading_grid = None

    def eval(self, tau_s: float) -> Kinematics:
        t = self._t0 + min(max(tau_s, 0.0), self.duration_s)
        p, v, a, j = self._spl(t)
        return np.array(p), np.array(v), np.array(a), np.array(j)

    def own_yaw(self, tau_s: float) -> tuple[float, float, float] | None:
        """Yaw from the sampled yaw column ``(yaw, rate, acc)``, or None when there is none."""
        if self._yaw is None:
            return None
        t = self._t0 + min(max(tau_s, 0.0), self.duration_s)
        y, r, a = self._yaw(t)
        return float(y), float(r), float(a)

    def heading(self, tau_s: float) -> tuple[float, float, float] | None:
        # The velocity vanishes at both ends, so its direction is sampled where the horizontal
        # speed is at least 20 % of its peak, held outside that, unwrapped and smoothed by a C2
        # smoothing spline: yaw, yaw rate and yaw acceleration stay continuous.
        if self._heading_grid is None:
            self._heading_grid = self._make_heading_spline()
        if self._heading_grid is False:
            return None
        y, r, a = self._heading_grid(min(max(tau_s, 0.0), self.duration_s))
        return float(y), float(r), float(a)

    def _make_heading_spline(self):
        from scipy.interpolate import make_smoothing_spline

        n = max(int(self.duration_s / 0.05), 20)
        ts = np.linspace(0.0, self.duration_s, n + 1)
        v = np.array([self.eval(t)[1] for t in ts])
        sp = np.hypot(v[:, 0], v[:, 1])
        if sp.max() < 0.05:
            return False
        ok = sp >= 0.2 * sp.max()
        ang = np.arctan2(v[:, 1], v[:, 0])
        idx = np.where(ok)[0]
        # carry the nearest valid heading into the slow parts
        nearest = idx[np.abs(np.arange(len(ts))[:, None] - idx[None, :]).argmin(axis=1)]
        ang = np.unwrap(ang[nearest])
        return _FastPoly(make_smoothing_spline(ts, ang, lam=1e-3 * self.duration_s), 2)
