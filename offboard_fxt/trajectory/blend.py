"""Start-up blending: the reference starts at the state the vehicle is found in.

A position loop started away from its reference (a vehicle that lifts off a few centimetres up
and climbing while the reference still stands at its start, or a loop engaged in the air metres
from a moving reference) sees its whole initial error at once: the law asks for its largest
acceleration, the guards of eq (3) saturate, and the observer, integrating an applied
acceleration the vehicle cannot follow, winds up to its bounds. Instead the reference the law
tracks starts at the measured position and velocity and joins the mission's reference
smoothly: ``p_ref(t) = p_mission(t) + e(t)``, with ``e`` the quintic that starts at the
initial position and velocity offsets (zero acceleration) and ends at rest at zero after ``T``,
``T`` the shortest time (within bounds) whose peak offset acceleration stays within a budget.
The horizontal offset (one ``T`` for north and east: it joins along a straight line) and the
vertical one have their own ``T``: a metre to close sideways must not stretch the vertical
join of a lift-off's excess climb rate over seconds (the height would overshoot by about
``0.19 dv T``). The tracking error the runtime reports stays the one against the mission's
reference.

The horizontal feedback also starts gentle: its local slopes (the double pole of the law near
the origin) start at ``feedback_start`` of the gains' and ramp back to them over
``feedback_ramp_s``. The error the feedback sees at the start is small (the reference starts at
the state), so what a stiff feedback answers there is mostly the estimate's noise and the
observer's first estimate, and a new loop meets them at once: on an estimate with EKF2's error
the first 3 s tilted up to 18.6 deg from a 1 m start with the full slopes.

Pure: no clock, no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["BlendOffset", "StartupBlend", "feedback_ease"]

# Quintic bases on tau in [0, 1]: P(0) = 1 and H'(0) = 1, every other value and the first two
# derivatives zero at both ends (the position and the velocity basis).
_P = np.array([1.0, 0.0, 0.0, -10.0, 15.0, -6.0])
_H = np.array([0.0, 1.0, 0.0, -6.0, 8.0, -3.0])


def feedback_ease(start: float, end: float, u: float) -> float:
    """From ``start`` at ``u <= 0`` to ``end`` at ``u >= 1`` by the cubic smoothstep
    ``3u^2 - 2u^3`` (no slope at either end): how the feedback's slope scale moves, at the
    start-up (:meth:`StartupBlend.feedback_scale`) and into a landing
    (:class:`~offboard_fxt.control.step.LandingApproach`).

    Parameters
    ----------
    start, end : float
        Values at the two ends (any unit: scales here).
    u : float
        Progress, clipped to [0, 1].

    Returns
    -------
    float
    """
    u = min(1.0, max(0.0, u))
    return start + (end - start) * u * u * (3.0 - 2.0 * u)


def _poly_derivs(c: np.ndarray, tau: float) -> tuple[float, float, float, float]:
    """Value and first three derivatives of the polynomial with coefficients ``c`` at ``tau``."""
    t2, t3 = tau * tau, tau * tau * tau
    v = c[0] + c[1] * tau + c[2] * t2 + c[3] * t3 + c[4] * t2 * t2 + c[5] * t2 * t3
    d1 = c[1] + 2 * c[2] * tau + 3 * c[3] * t2 + 4 * c[4] * t3 + 5 * c[5] * t2 * t2
    d2 = 2 * c[2] + 6 * c[3] * tau + 12 * c[4] * t2 + 20 * c[5] * t3
    d3 = 6 * c[3] + 24 * c[4] * tau + 60 * c[5] * t2
    return v, d1, d2, d3


@dataclass(frozen=True)
class StartupBlend:
    """How the reference joins the mission's from the state the loop starts at.

    Attributes
    ----------
    accel_max_m_s2 : float
        Peak horizontal acceleration of the offset [m/s^2]. 0.6 asks ``atan(0.6 / g)`` = 3.5
        deg of tilt for the join and closes a 1 m offset in 3.2 s, inside the 0.1 m band
        2.0-2.4 s after engaging on the airframe family (1.0 asked 5.8 deg, in 1.5-1.8 s): the
        feedback's answer to the estimate's noise comes on top of it (on an EKF2-like estimate
        the first 3 s' largest tilt from a 1 m start is 13-19 deg with 1.0, 13-17 with 0.6).
    vertical_accel_max_m_s2 : float
        Peak vertical acceleration of the offset [m/s^2] (1.0: a lift-off's 0.25-0.4 m/s of
        excess climb joins in 1.3-1.6 s; slower, the height overshoots the take-off's
        reference further, about ``0.19 dv T``).
    min_s, max_s : float
        Bounds of the blend time [s].
    feedback_start : float
        Scale of the horizontal feedback's local slopes when the loop starts, in (0, 1] (1: no
        ramp). 0.65 with ``feedback_ramp_s`` 4.5 s (in process, the shipped helix, calm air):
        from a 1 m start on the three bodies with EKF2's estimate error the first 3 s' largest
        tilt 17.5-18.6 -> 13.9-14.5 deg at most (seeds 1-6), 1-2 deg less on the rest of the
        family; tracking after take-off, holds and settling unchanged. What limits it is the
        take-off's peak error under case 1's step at lift-off (80 ms motors with EKF2's
        estimate: 0.084 m at full slopes, 0.099 at 0.65 / 4.5 s, 0.104 at 0.5 / 3 s; target
        0.10); docs/results.md, "The first seconds".
    feedback_ramp_s : float
        Time over which that scale returns to 1 (a smoothstep) [s].
    """

    accel_max_m_s2: float = 0.6
    vertical_accel_max_m_s2: float = 1.0
    min_s: float = 1.0
    max_s: float = 8.0
    feedback_start: float = 0.65
    feedback_ramp_s: float = 4.5

    def __post_init__(self) -> None:
        for name in ("accel_max_m_s2", "vertical_accel_max_m_s2", "min_s", "max_s", "feedback_start",
                     "feedback_ramp_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0.0):
                raise ValueError(f"start-up blend: {name} must be a positive number, got {v!r}")
        if self.max_s < self.min_s:
            raise ValueError(f"start-up blend: max_s ({self.max_s:g}) below min_s ({self.min_s:g})")
        if self.feedback_start > 1.0:
            raise ValueError(f"start-up blend: feedback_start must be at most 1, got {self.feedback_start!r}")

    def feedback_scale(self, t_s: float) -> float:
        """Scale of the horizontal feedback's slopes ``t_s`` [s] after the loop started:
        ``feedback_start`` at 0, a smoothstep to 1 at ``feedback_ramp_s`` (1 from there)."""
        return feedback_ease(self.feedback_start, 1.0, t_s / self.feedback_ramp_s)

    def offset(self, t0_s: float, dpos_m, dvel_m_s) -> BlendOffset:
        """The offset that starts at ``dpos_m`` [m] and ``dvel_m_s`` [m/s] (state minus
        mission reference, (3,)) at ``t0_s`` [s]: horizontally and vertically the shortest
        time whose peak acceleration is within ``accel_max_m_s2`` and
        ``vertical_accel_max_m_s2``."""
        dp = np.asarray(dpos_m, dtype=float).reshape(3)
        dv = np.asarray(dvel_m_s, dtype=float).reshape(3)
        t_h = self._shortest(dp[:2], dv[:2], self.accel_max_m_s2)
        t_v = self._shortest(dp[2:], dv[2:], self.vertical_accel_max_m_s2)
        return BlendOffset(float(t0_s), dp, dv, (t_h, t_h, t_v))

    def _shortest(self, dp: np.ndarray, dv: np.ndarray, budget_m_s2: float) -> float:
        """Shortest blend time [s] within the bounds whose peak acceleration norm of the
        offset ``(dp, dv)`` stays within ``budget_m_s2`` (checked on 41 points of the quintic)."""
        pdd = _PDD_GRID
        hdd = _HDD_GRID
        T = self.min_s
        while T < self.max_s:
            acc = np.outer(pdd, dp) / (T * T) + np.outer(hdd, dv) / T
            if float(np.max(np.linalg.norm(acc, axis=1))) <= budget_m_s2:
                break
            T *= 1.05
        return min(T, self.max_s)


_TAU_GRID = np.linspace(0.0, 1.0, 41)
_PDD_GRID = np.array([_poly_derivs(_P, u)[2] for u in _TAU_GRID])
_HDD_GRID = np.array([_poly_derivs(_H, u)[2] for u in _TAU_GRID])


class BlendOffset:
    """One start-up offset ``e(t)`` (see the module): per axis a quintic from ``(dp, dv, 0)``
    at ``t0_s`` to rest at zero at ``t0_s + T``.

    Parameters
    ----------
    t0_s : float
        Start time [s].
    dpos_m, dvel_m_s : ndarray (3,)
        Initial position [m] and velocity [m/s] offsets.
    duration_s : float or sequence of 3 floats
        Blend time [s] (> 0), one for all axes or one per axis (ENU).
    """

    def __init__(self, t0_s: float, dpos_m, dvel_m_s, duration_s) -> None:
        T = np.broadcast_to(np.asarray(duration_s, dtype=float), (3,)).copy()
        if not (np.all(np.isfinite(T)) and np.all(T > 0.0)):
            raise ValueError(f"blend duration must be positive, got {duration_s!r}")
        self.t0_s = float(t0_s)
        self.dpos_m = np.asarray(dpos_m, dtype=float).reshape(3).copy()
        self.dvel_m_s = np.asarray(dvel_m_s, dtype=float).reshape(3).copy()
        self.durations_s = T
        self.duration_s = float(T.max())

    def active(self, t_s: float) -> bool:
        """True while the offset is not yet zero on every axis."""
        return t_s < self.t0_s + self.duration_s

    def eval(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Offset position [m], velocity [m/s], acceleration [m/s^2] and jerk [m/s^3] at
        ``t_s`` (zeros after the end; the start values before it)."""
        out = np.empty((4, 3))
        dp, dv = self.dpos_m, self.dvel_m_s
        T_prev = math.nan
        for k in range(3):
            T = self.durations_s[k]
            if T != T_prev:  # north and east share one time: evaluate the bases once for both
                u = min(1.0, max(0.0, (t_s - self.t0_s) / T))
                p = _poly_derivs(_P, u)
                h = _poly_derivs(_H, u)
                T_prev = T
            out[0, k] = dp[k] * p[0] + dv[k] * (T * h[0])
            out[1, k] = dp[k] * (p[1] / T) + dv[k] * h[1]
            out[2, k] = dp[k] * (p[2] / T**2) + dv[k] * (h[2] / T)
            out[3, k] = dp[k] * (p[3] / T**3) + dv[k] * (h[3] / T**2)
        return out[0], out[1], out[2], out[3]
