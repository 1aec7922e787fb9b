"""Fixed-time check of control-law.md section 14: settling time against the initial error on a
scalar double integrator ``e'' = u`` driven by one channel of each law (no disturbance, ``dhat = 0``).
"""

from __future__ import annotations

import math

from offboard_fxt._jit import njit
from offboard_fxt.control.config import make_gains
from offboard_fxt.control.functions import KIND_BY_NAME, channel_law, gains_array

IC_SWEEP_E0 = (0.1, 1.0, 10.0, 100.0, 1000.0)
"""Initial errors of the section-16 sweep (units of the channel)."""


@njit(cache=True)
def _settle(kind, g, e0, de0, dt, t_max, band):
    e, de = e0, de0
    n = int(t_max / dt)
    last_out = -1
    for k in range(n):
        if abs(e) > band:
            last_out = k
        a1, _ = channel_law(kind, g, e, de, 0.0, 0.0)
        e2, de2 = e + 0.5 * dt * de, de + 0.5 * dt * a1
        a2, _ = channel_law(kind, g, e2, de2, 0.0, 0.0)
        e3, de3 = e + 0.5 * dt * de2, de + 0.5 * dt * a2
        a3, _ = channel_law(kind, g, e3, de3, 0.0, 0.0)
        e4, de4 = e + dt * de3, de + dt * a3
        a4, _ = channel_law(kind, g, e4, de4, 0.0, 0.0)
        e += dt / 6.0 * (de + 2.0 * de2 + 2.0 * de3 + de4)
        de += dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        if not (math.isfinite(e) and math.isfinite(de)):
            return math.inf
    if last_out == n - 1:
        return math.inf
    return (last_out + 1) * dt


def settling_time_double_integrator(name: str, e0: float, *, de0: float = 0.0, gains=None,
                                    band: float = 0.02, dt_s: float = 1e-4,
                                    t_max_s: float = 15.0) -> float:
    """Time after which ``|e|`` stays within ``band`` for ``e'' = u(e, e')``, RK4 at ``dt_s``.

    Parameters
    ----------
    name : str
        Law (``fxt``, ``fxt-singular``, ``smc``, ``smc-tanh``, ``ft``, ``ft-tanh``).
    e0, de0 : float
        Initial error and error rate.
    gains : mapping or dataclass, optional
        Position-row gains (default: section 13).
    band : float
        Settling band (0.02 as in section 14).
    dt_s : float
        RK4 step [s]; 0.1 ms keeps ``dt * |d u / d e'|`` small even from ``e0 = 1000``, where
        the reaching term's slope reaches about 1e3 1/s.
    t_max_s : float
        Horizon [s].

    Returns
    -------
    float
        Settling time [s]; ``inf`` if not settled within ``t_max_s``.
    """
    kind = KIND_BY_NAME[name]
    g = gains_array(kind, make_gains(name, gains))
    return float(_settle(kind, g, float(e0), float(de0), float(dt_s), float(t_max_s), float(band)))


def ic_sweep(names=("fxt", "smc", "ft"), e0s=IC_SWEEP_E0, **kw) -> dict[str, list[float]]:
    """Settling time for each law and initial error (the section-16 table).

    Returns
    -------
    dict of str to list of float
        ``name -> [T(e0) for e0 in e0s]`` [s].
    """
    return {n: [settling_time_double_integrator(n, e0, **kw) for e0 in e0s] for n in names}


__all__ = ["IC_SWEEP_E0", "ic_sweep", "settling_time_double_integrator"]
