"""Fixed-time check of control-law.md section 14: settling time against the initial error on a
scalar double integrator ``e'' = u`` driven by one channel of each law (no disturbance, ``dhat = 0``).
"""

from __future__ import annotations

import math

import numpy as np

from offboard_fxt._jit import njit
from offboard_fxt.control.config import make_gains
from offboard_fxt.control.functions import KIND_BY_NAME, channel_law, gains_array
from offboard_fxt.sim._kernels import rk4_finish, rk4_stage

IC_SWEEP_E0 = (0.1, 1.0, 10.0, 100.0, 1000.0)
"""Initial errors of the section-16 sweep (units of the channel)."""


@njit(cache=True)
def _slope(kind, g, x, dx):
    """``(e', e'')`` of the double integrator at ``x = (e, e')`` with ``dd_ref = dhat = 0``."""
    dx[0] = x[1]
    dx[1], _ = channel_law(kind, g, x[0], x[1], 0.0, 0.0)


@njit(cache=True)
def _settle(kind, g, e0, de0, dt, t_max, band):
    x = np.array([e0, de0])
    k1, k2, k3, k4, xt = np.empty(2), np.empty(2), np.empty(2), np.empty(2), np.empty(2)
    n = int(t_max / dt)
    last_out = -1
    for k in range(n):
        if abs(x[0]) > band:
            last_out = k
        _slope(kind, g, x, k1)
        rk4_stage(xt, x, 0.5 * dt, k1, 2)
        _slope(kind, g, xt, k2)
        rk4_stage(xt, x, 0.5 * dt, k2, 2)
        _slope(kind, g, xt, k3)
        rk4_stage(xt, x, dt, k3, 2)
        _slope(kind, g, xt, k4)
        if not rk4_finish(x, dt, k1, k2, k3, k4, 2):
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
