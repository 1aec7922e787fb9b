"""Fit the estimate's ground drift to the real PX4 v1.16 SIH take-offs, then check the plant's.

The four take-offs in ``docs/real-sitl/px4-v1.16-sih_takeoff_*.csv`` (PX4's own log, 50 Hz, with
SIH's truth) show EKF2's estimate moving while the vehicle stands on the ground after arming.
This script:

1. cuts each log's ground phase: from arming to the first sample whose true position moved by
   more than 2 mm;
2. fits, per axis, a first-order Gauss-Markov velocity error started at zero at arming (the
   model of ``ReportingModel.ground_vel_drift_*``) by maximum likelihood (a Kalman filter over
   the logged velocity relative to its value at arming, with a small white measurement noise).
   Segments of 1.3-2.9 s identify only the drift's rate ``2 sigma^2 / tau``; the time constant
   is fixed (``--tau``) and sigma fitted;
3. fits the pull-back of the position towards the truth (``dp/dt = v - p / tau_p``, least
   squares over the pooled ground phases, z axis);
4. fits the release after lift-off: per axis group (horizontal, vertical) the time constant of
   ``e(t) = e(t_lift) exp(-(t - t_lift) / tau)`` for the estimate's error against the truth over
   the 3 s after the true lift-off (least squares, pooled over the logs; the model of
   ``ground_drift_release_tau_s``);
5. fits the tilt coupling (``ground_tilt_vel_m_s``, sih_quadx_ekf2): over the ground phase's
   samples with more than 2 deg of commanded tilt, the horizontal velocity's change since idle,
   along the direction the vehicle lurched when the ground let it go (its true displacement
   0.3 s later: the lean's direction, which the log does not hold), against the sine of the
   commanded tilt (least squares through zero, per log and pooled);
6. prints what the logs show (largest height change, largest climb rate read on the ground) and
   the same
   statistics of the plant's ``sih_quadx`` estimate standing armed on the ground, over seeds;
7. and how far the estimate's position moves away from its velocity's integral over the ground
   phase (a position correction the velocity does not show), RMS over the logs' axes, against
   the plant's ``sih_quadx`` and ``sih_quadx_ekf2`` over the same durations.

Usage::

    python scripts/fit_ground_drift.py               # fit, then the plant over 40 seeds
    python scripts/fit_ground_drift.py --seeds 200
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
LOGS = sorted((ROOT / "docs" / "real-sitl").glob("px4-v1.16-sih_takeoff_*.csv"))
DT_S = 0.02
MOVED_M = 0.002
"""True displacement that ends the ground phase [m]."""
WHITE_M_S = 0.003
"""White noise of the logged velocity around its drift [m/s] (the fit's best on every axis)."""


def load(path: Path) -> dict[str, np.ndarray]:
    """Columns of one take-off log."""
    a = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")
    return {n: np.asarray(a[n]) for n in a.dtype.names}


def ground_phase(d: dict[str, np.ndarray]) -> np.ndarray:
    """Mask of the samples from arming to the first true motion."""
    t = d["t_since_arm_s"]
    moved = (np.abs(d["true_z_m"]) > MOVED_M) | (np.hypot(d["true_x_m"], d["true_y_m"]) > MOVED_M)
    t_move = t[np.argmax(moved & (t > 0))]
    return (t >= 0) & (t < t_move)


def ou_nll(seqs: list[np.ndarray], sigma: float, tau: float, white: float = WHITE_M_S) -> float:
    """Negative log-likelihood of velocity sequences (each relative to its first sample) under a
    Gauss-Markov process started at zero plus white noise."""
    a = math.exp(-DT_S / tau)
    q = sigma * sigma * (1 - a * a)
    r = 2 * white * white  # the first sample's noise is in every difference
    nll = 0.0
    for v in seqs:
        y = v - v[0]
        g, p = 0.0, 0.0
        for k in range(1, len(y)):
            g, p = a * g, a * a * p + q
            s = p + r
            e = y[k] - g
            nll += 0.5 * (math.log(2 * math.pi * s) + e * e / s)
            kg = p / s
            g += kg * e
            p *= 1 - kg
    return nll


def fit_sigma(seqs: list[np.ndarray], tau: float) -> float:
    """Maximum-likelihood sigma for a fixed tau (golden-section search on [0.005, 1] m/s)."""
    lo, hi = math.log(0.005), math.log(1.0)
    gr = (math.sqrt(5) - 1) / 2
    c, d = hi - gr * (hi - lo), lo + gr * (hi - lo)
    for _ in range(60):
        if ou_nll(seqs, math.exp(c), tau) < ou_nll(seqs, math.exp(d), tau):
            hi = d
        else:
            lo = c
        c, d = hi - gr * (hi - lo), lo + gr * (hi - lo)
    return math.exp(0.5 * (lo + hi))


def pullback_tau(logs: list[dict]) -> float:
    """Least-squares tau_p of ``dp/dt = v - p / tau_p`` on the z axis of the ground phases."""
    num = den = 0.0
    for d in logs:
        m = ground_phase(d)
        p = d["est_z_m"][m] - d["est_z_m"][m][0]
        v = d["est_vz_m_s"][m]
        dp = np.diff(p) / DT_S
        vm = 0.5 * (v[1:] + v[:-1])
        pm = 0.5 * (p[1:] + p[:-1])
        num += float(np.sum((vm - dp) * pm))
        den += float(np.sum(pm * pm))
    return den / num if num > 0 else math.inf


RELEASE_WINDOW_S = 3.0
"""Window after the true lift-off over which the release is fitted [s]."""


def release_tau(logs: list[dict], axes: tuple[str, ...]) -> tuple[float, float]:
    """Least-squares release time constant [s] of the estimate's error on ``axes`` (``x``,
    ``y``, ``z`` of the logs) after the true lift-off, and the residual's RMS [m]."""
    from scipy.optimize import minimize_scalar

    segs = []
    for d in logs:
        t = d["t_since_arm_s"]
        i0 = int(np.argmax(d["true_lifted"] > 0.5))
        m = (t >= t[i0]) & (t <= t[i0] + RELEASE_WINDOW_S)
        for ax in axes:
            e = d[f"est_{ax}_m"] - d[f"true_{ax}_m"]
            segs.append((t[m] - t[i0], e[m], float(e[i0])))

    def sse(log_tau: float) -> float:
        tau = math.exp(log_tau)
        return sum(float(np.sum((e - e0 * np.exp(-dt / tau)) ** 2)) for dt, e, e0 in segs)

    r = minimize_scalar(sse, bounds=(math.log(0.05), math.log(100.0)), method="bounded")
    n = sum(e.size for _, e, _ in segs)
    return math.exp(r.x), math.sqrt(r.fun / n)


TILT_MIN_DEG = 2.0
"""Commanded tilt above which a ground sample enters the coupling fit [deg]."""


def tilt_coupling(d: dict) -> tuple[float, float] | None:
    """(x'y, x'x) of the coupling fit of one log (``x`` the sine of the commanded tilt, ``y``
    minus the velocity change since idle along the lurch), or None when it never tilted on the
    ground."""
    m = ground_phase(d)
    t = d["t_since_arm_s"]
    tilted = m & (d["tilt_sp_deg"] > TILT_MIN_DEG)
    if tilted.sum() < 10:
        return None
    j = int(np.searchsorted(t, t[m][-1] + 0.3))
    u = np.array([d["true_x_m"][j], d["true_y_m"][j]])
    u = u / np.linalg.norm(u)
    vh = np.stack([d["est_vx_m_s"], d["est_vy_m_s"]], axis=1)
    base = vh[m & (d["thrust_sp"] < 0.01)][-15:].mean(axis=0)
    x = np.sin(np.radians(d["tilt_sp_deg"][tilted]))
    y = -(vh[tilted] - base) @ u
    return float(x @ y), float(x @ x)


def log_stats(d: dict) -> tuple[float, float, float]:
    """(ground phase [s], largest height change from arming, either way [m], largest |climb
    rate| [m/s])."""
    m = ground_phase(d)
    t = d["t_since_arm_s"][m]
    z = d["est_z_m"][m] - d["est_z_m"][m][0]
    return float(t[-1]), float(np.max(np.abs(z))), float(np.max(np.abs(d["est_vz_m_s"][m])))


def beyond_velocity(pos: np.ndarray, vel: np.ndarray, dt_s: float) -> np.ndarray:
    """Position moved beyond the velocity's integral (trapezoid) from the first sample to the
    last, per axis [m]: ``pos`` and ``vel`` (N, 3) at ``dt_s``."""
    iv = np.sum(0.5 * (vel[1:] + vel[:-1]) * dt_s, axis=0)
    return pos[-1] - pos[0] - iv


def log_beyond_velocity(d: dict) -> np.ndarray:
    """:func:`beyond_velocity` of one log's ground phase (ENU)."""
    m = ground_phase(d)
    pos = np.stack([d[f"est_{a}_m"][m] for a in "xyz"], axis=1)
    vel = np.stack([d[f"est_v{a}_m_s"][m] for a in "xyz"], axis=1)
    return beyond_velocity(pos, vel, DT_S)


def plant_stats(seed: int, duration_s: float, airframe: str = "sih_quadx") -> tuple[float, float, np.ndarray]:
    """The plant's ``airframe`` standing armed on the ground at 0.3 x hover for ``duration_s``:
    (largest reported height change from arming, either way [m], largest |reported climb rate|
    [m/s], :func:`beyond_velocity` (3,) [m]) at 30 Hz, the LOCAL_POSITION_NED rate."""
    from sitl_plant.vehicle import SimVehicle

    v = SimVehicle(airframe, disturbance="none", seed=seed)
    v.arm()
    v.set_attitude_target([1.0, 0.0, 0.0, 0.0], 0.3 * v.airframe.hover_thrust)
    z0 = -float(v.reported.pos_ned_m[2])
    rise, climb = 0.0, 0.0
    pos, vel = [v.reported.pos_ned_m.copy()], [v.reported.vel_ned_m_s.copy()]
    for _ in range(int(round(duration_s * 30))):
        v.step(1 / 30)
        r = v.reported
        rise = max(rise, abs(-float(r.pos_ned_m[2]) - z0))
        climb = max(climb, abs(float(r.vel_ned_m_s[2])))
        pos.append(r.pos_ned_m.copy())
        vel.append(r.vel_ned_m_s.copy())
    return rise, climb, beyond_velocity(np.array(pos), np.array(vel), 1 / 30)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tau", type=float, default=4.0, help="fixed drift time constant [s]")
    p.add_argument("--seeds", type=int, default=40, help="plant seeds for the check")
    a = p.parse_args()
    logs = [load(f) for f in LOGS]
    if len(logs) != 4:
        raise SystemExit(f"expected the four take-off logs in docs/real-sitl, found {len(logs)}")
    print(f"ground phases (arming -> first true motion > {MOVED_M * 1e3:.0f} mm):")
    stats = []
    for f, d in zip(LOGS, logs, strict=True):
        st = log_stats(d)
        stats.append(st)
        print(f"  {f.name}: {st[0]:.2f} s, largest height change {st[1]:.3f} m, largest |vz| {st[2]:.3f} m/s")
    print(f"fit, velocity drift with tau fixed at {a.tau:g} s (NED x = north, y = east):")
    for ax, col in (("x", "est_vy_m_s"), ("y", "est_vx_m_s"), ("z", "est_vz_m_s")):
        seqs = [d[col][ground_phase(d)] for d in logs]
        s = fit_sigma(seqs, a.tau)
        print(f"  {ax}: sigma {s:.3f} m/s (drift rate 2 sigma^2 / tau = {2 * s * s / a.tau:.4f} m^2/s^3)")
    print(f"  position pull-back tau_p (z): {pullback_tau(logs):.2f} s")
    for name, axes in (("horizontal", ("x", "y")), ("vertical", ("z",))):
        tau, rms = release_tau(logs, axes)
        print(f"  release after lift-off, {name}: tau {tau:.2f} s (residual RMS {rms * 1e3:.0f} mm, "
              f"{RELEASE_WINDOW_S:g} s after the true lift-off)")
    fits = [(f.name, tilt_coupling(d)) for f, d in zip(LOGS, logs, strict=True)]
    fits = [(n, c) for n, c in fits if c is not None]
    per = ", ".join(f"{n.split('_', 2)[-1].removesuffix('.csv')} {xy / xx:.3f}" for n, (xy, xx) in fits)
    pooled = sum(c[0] for _, c in fits) / sum(c[1] for _, c in fits)
    print(f"  tilt coupling on the ground, against the lean: {pooled:.3f} m/s per unit sine of tilt "
          f"(per log: {per})")
    dur = [st[0] for st in stats]
    rises, climbs = [], []
    for seed in range(1, a.seeds + 1):
        r, c, _ = plant_stats(seed, dur[seed % len(dur)])
        rises.append(r)
        climbs.append(c)
    q = lambda x: " / ".join(f"{v:.3f}" for v in np.percentile(x, [10, 50, 90]))  # noqa: E731
    print(f"plant sih_quadx on the ground, {a.seeds} seeds, phases of the logs' durations "
          "(10th / 50th / 90th percentile):")
    print(f"  largest height change {q(rises)} m (logs: {' '.join(f'{s[1]:.3f}' for s in stats)})")
    print(f"  largest |vz| {q(climbs)} m/s (logs: {' '.join(f'{s[2]:.3f}' for s in stats)})")
    real = np.concatenate([log_beyond_velocity(d) for d in logs])
    rms = lambda x: float(np.sqrt(np.mean(np.square(x))))  # noqa: E731
    plant = {af: rms(np.concatenate([plant_stats(seed, dur[seed % len(dur)], af)[2]
                                     for seed in range(1, a.seeds + 1)]))
             for af in ("sih_quadx", "sih_quadx_ekf2")}
    print(f"position moved beyond the velocity's integral over the ground phase (RMS per axis): "
          f"logs {rms(real):.3f} m (each {' '.join(f'{abs(e):.3f}' for e in real)}); plant "
          + ", ".join(f"{af} {v:.3f} m" for af, v in plant.items()))


if __name__ == "__main__":
    main()
