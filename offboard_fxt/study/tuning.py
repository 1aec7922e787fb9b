"""How the study tunes each controller from the vehicle (one stated rule per family).

The comparison is fair only if every controller is tuned by a rule that sees the same vehicle
numbers (motor lag, attitude time constant, estimate delay and noise) and none is hand-tuned.

Sliding-mode family (fxt, fxt-singular, smc, smc-tanh, ft, ft-tanh)
    One outer-loop bandwidth ``omega = ALPHA / tau_eff`` with ``tau_eff = attitude_tau +
    thrust_lag + delay`` (:func:`offboard_fxt.control.tuning.flight_gains`, ``ALPHA = 0.55``:
    a double pole below the inner loop it commands through). Every law gets the same local
    poles where it has a linearisation at ``e = 0`` and the same robustness term (0.3 m/s^2,
    the paper's):

    * fxt: ``flight_gains`` as is (surface slope ``L = c1 (1+b) delta^-b + c2 = omega``,
      reaching slope ``K = k2 + k3/eps = omega``); fxt-singular: the same gains (its surface
      (42) has no finite slope at 0, which is its point);
    * smc-tanh: ``c = omega``, ``q = omega / 2``, ``k = 0.3``, ``eps = 0.3 / (omega / 2)``
      (``K = q + k/eps = omega``); smc: the same with ``sgn``;
    * ft, ft-tanh (no linearisation: finite-time): the surface's speed at the FxT's switching
      error ``delta = 0.3 m`` matches: on ``s = 0``, ``|e'| = (bf |e|)^(1/(P/Q))``, so
      ``bf = (omega delta)^(P/Q) / delta``; reaching ``q = omega``, ``k = 0.3``, ``eps`` the
      paper's (0.05 m, ``s`` is in metres);
    * every sliding-mode law flies the same loop: the observer of ``flight_gains`` (width above
      the velocity noise, dead zone, bounds, conditional integration), the applied thrust through
      the motor lag, the fused velocity (``LoopOptions(thrust_lag_s, velocity="fused")``); no
      state prediction and no feed-forward lead (not every law here has them).

pid
    PX4's rule: PX4 ships one set of ``MPC_*`` gains for every multicopter and adapts only the
    hover thrust (``MPC_THR_HOVER``, here the vehicle's), so the baseline flies PX4's defaults,
    its tilt capped at the study's 35 deg.

geometric, geometric-obs
    Lee et al.'s controller with the same critically damped double pole as the sliding-mode
    laws: ``k_x/m = omega^2``, ``k_v/m = 2 omega``; ``geometric-obs`` also subtracts the
    sliding-mode laws' observer estimate (the same observer settings).
"""

from __future__ import annotations

from dataclasses import dataclass

from offboard_fxt.control.baselines.geometric import GeometricGains
from offboard_fxt.control.config import FtGains, LoopOptions, ObserverParams, SmcGains, make_gains
from offboard_fxt.control.tuning import DELTA_M, flight_gains
from offboard_fxt.study.grid import StudyVehicle

ROBUSTNESS_M_S2 = 0.3
"""Switching / robustness gain of every sliding-mode law [m/s^2] (fxt's ``k3``)."""

MAX_TILT_DEG = 35.0
"""Total tilt limit of every controller [deg]."""

STUDY_CONTROLLERS: dict[str, str] = {
    "fxt": "fxt", "fxt-singular": "fxt-singular", "smc": "smc", "smc-tanh": "smc-tanh",
    "ft": "ft", "ft-tanh": "ft-tanh", "pid": "pid", "geometric": "geometric",
    "geometric-obs": "geometric",
}
"""Study controller name -> registry name (``geometric-obs``: the geometric law with the observer)."""

SLIDING = ("fxt", "fxt-singular", "smc", "smc-tanh", "ft", "ft-tanh")
"""The sliding-mode family."""


@dataclass(frozen=True)
class StudyTuning:
    """Everything a controller of the study is built with.

    Attributes
    ----------
    controller : str
        Study name.
    registry : str
        Registry name (``offboard_fxt.control.config.CONTROLLERS``).
    gains : dataclass
        Position gains.
    observer : ObserverParams or None
        Observer settings (None: the registry's default, unused by pid).
    loop : LoopOptions or None
        Loop options (sliding-mode family only).
    omega_rad_s : float
        Outer-loop bandwidth the rule placed [1/s].
    """

    controller: str
    registry: str
    gains: object
    observer: ObserverParams | None
    loop: LoopOptions | None
    omega_rad_s: float


def study_tuning(controller: str, vehicle: StudyVehicle) -> StudyTuning:
    """Gains, observer and loop of ``controller`` for ``vehicle`` (the module's rule).

    Parameters
    ----------
    controller : str
        A name of :data:`STUDY_CONTROLLERS`.
    vehicle : StudyVehicle
        The vehicle (thrust lag [s], attitude time constant [s], delay [s], velocity noise [m/s]).

    Returns
    -------
    StudyTuning
    """
    if controller not in STUDY_CONTROLLERS:
        raise ValueError(f"unknown study controller {controller!r} "
                         f"(known: {', '.join(STUDY_CONTROLLERS)})")
    fg = flight_gains(vehicle.lag_s, vehicle.attitude_tau_s, delay_s=vehicle.delay_s,
                      velocity_noise_m_s=vehicle.noise_m_s)
    w = fg.omega_rad_s
    registry = STUDY_CONTROLLERS[controller]
    loop = LoopOptions(thrust_lag_s=vehicle.lag_s, velocity="fused")
    if controller in ("fxt", "fxt-singular"):
        gains = fg.gains
    elif controller in ("smc", "smc-tanh"):
        gains = SmcGains(c=w, k=ROBUSTNESS_M_S2, q=0.5 * w, eps=ROBUSTNESS_M_S2 / (0.5 * w))
    elif controller in ("ft", "ft-tanh"):
        pq = FtGains().p_over_q
        gains = FtGains(bf=(w * DELTA_M) ** pq / DELTA_M, p_over_q=pq, k=ROBUSTNESS_M_S2, q=w,
                        eps=FtGains().eps)
    elif controller == "pid":
        hover = 1.0 / vehicle.tw  # the family's linear thrust model: u_hover = 1 / (T/W)
        return StudyTuning(controller, registry, make_gains("pid", {"thr_hover": hover}), None, None, w)
    else:
        gains = GeometricGains(kx_s2=w * w, kv_s=2.0 * w, use_observer=controller == "geometric-obs")
        return StudyTuning(controller, registry, gains, fg.observer, None, w)
    return StudyTuning(controller, registry, gains, fg.observer, loop, w)
