"""Scalar kernels of control-law.md: the helper functions (section 1), the switched surface
function Psi (eqs (51)-(54)), the reaching law (section 8), the per-channel control laws (46),
(57), SMC, FT and their tanh ablations (section 11), the observer right-hand side (section 7),
the thrust / desired-angle map (eq (3)) and the command filter (section 3).

Every formula exists once, here, compiled with numba. The controller objects
(:mod:`offboard_fxt.control.controllers`), the observer object and both simulators
(:mod:`offboard_fxt.sim.closed_loop`, :mod:`offboard_fxt.sim.paper`) call these kernels, so the
objects and the fast simulation cannot disagree.

Fractional powers are always ``sign(x) * |x|**a`` (never ``x**a``) and every negative power is
evaluated on a floored magnitude, so no kernel returns NaN for a finite input.
"""

from __future__ import annotations

import math

import numpy as np

from offboard_fxt._jit import njit

TAU1 = math.tanh(1.0)
"""``tanh(1) = 0.7616`` (control-law.md section 1, used by Theorem 5)."""

ZETA = 0.2784645427610738
"""Root of ``zeta = exp(-(zeta + 1))``: ``max_y y (1 - tanh y)`` (Lemma 2)."""

SINGULAR_FLOOR = 1e-9
"""Smallest ``|e|`` used in the singular factor ``(1-b)|e|^-b`` of (46): keeps it finite
(at most ``(1-b) * 1e-9**-b``, 1.6e4 for b = 0.5) without changing it for any error a float
simulation reaches except an exact zero."""

# Controller kinds understood by channel_law (also used as ids in the numba simulators).
KIND_FXT = 0
KIND_FXT_SINGULAR = 1
KIND_SMC = 2
KIND_SMC_TANH = 3
KIND_FT = 4
KIND_FT_TANH = 5

KIND_BY_NAME = {
    "fxt": KIND_FXT,
    "fxt-singular": KIND_FXT_SINGULAR,
    "smc": KIND_SMC,
    "smc-tanh": KIND_SMC_TANH,
    "ft": KIND_FT,
    "ft-tanh": KIND_FT_TANH,
}


@njit(cache=True)
def sig(x, a):
    """``sig(x)^a = |x|^a sign(x)`` (section 1), 0 at ``x = 0`` for any ``a``.

    Parameters
    ----------
    x : float
        Argument (any unit).
    a : float
        Exponent.

    Returns
    -------
    float
    """
    if x == 0.0:
        return 0.0
    if x > 0.0:
        return x**a
    return -((-x) ** a)


@njit(cache=True)
def eta(x, b):
    """Variable exponent ``eta_b(x) = 1 + b sign(|x| - 1)`` (section 1)."""
    ax = abs(x)
    if ax > 1.0:
        return 1.0 + b
    if ax < 1.0:
        return 1.0 - b
    return 1.0


@njit(cache=True)
def vpow(x, b):
    """``vpow_b(x) = sig(x)^{eta_b(x)}`` (section 1): ``sig^{1+b}`` for ``|x| >= 1``, else ``sig^{1-b}``.

    Parameters
    ----------
    x : float
        Argument.
    b : float
        Exponent offset, ``0 < b < 1``.

    Returns
    -------
    float
        Continuous (``1^a = 1``) and odd.
    """
    if abs(x) >= 1.0:
        return sig(x, 1.0 + b)
    return sig(x, 1.0 - b)


@njit(cache=True)
def vpow_slope(x, b):
    """Singular factor ``eta_b(e) |e|^{eta_b(e) - 1}`` of surface (42) / controller (46).

    ``(1+b)|e|^b`` for ``|e| >= 1`` and ``(1-b)|e|^-b`` below, with ``|e|`` floored at
    :data:`SINGULAR_FLOOR` so the value stays finite at ``e = 0`` (it is unbounded there by
    design: this is the singularity that motivates (51)).
    """
    ax = abs(x)
    if ax >= 1.0:
        return (1.0 + b) * ax**b
    return (1.0 - b) * max(ax, SINGULAR_FLOOR) ** (-b)


@njit(cache=True)
def psi_l1(b, delta):
    """``l1 = (1+b) delta^-b`` of eq (54)."""
    return (1.0 + b) * delta ** (-b)


@njit(cache=True)
def psi_l2(b, delta):
    """``l2 = -b delta^-(1+b)`` of eq (54)."""
    return -b * delta ** (-(1.0 + b))


@njit(cache=True)
def psi_fn(e, b, delta):
    """Switched surface function ``Psi(e)`` of eq (51).

    Parameters
    ----------
    e : float
        Error (units of the channel).
    b : float
        Exponent offset, ``0 < b < 1``.
    delta : float
        Switching threshold, ``0 < delta < 1``.

    Returns
    -------
    float
        ``sig(e)^(1+b)`` for ``|e| >= 1``, ``sig(e)^(1-b)`` for ``delta < |e| < 1`` and
        ``l1 e + l2 e|e|`` for ``|e| <= delta``; odd, C1 at ``delta``, C0 at 1.
    """
    ae = abs(e)
    if ae >= 1.0:
        return sig(e, 1.0 + b)
    if ae > delta:
        return sig(e, 1.0 - b)
    return psi_l1(b, delta) * e + psi_l2(b, delta) * e * ae


@njit(cache=True)
def psi_slope(e, b, delta):
    """``Psi'(e)`` of eq (52): bounded by ``(1+b) delta^-b`` for ``|e| < 1`` (nonsingular)."""
    ae = abs(e)
    if ae >= 1.0:
        return (1.0 + b) * ae**b
    if ae > delta:
        return (1.0 - b) * ae ** (-b)
    return psi_l1(b, delta) + 2.0 * psi_l2(b, delta) * ae


@njit(cache=True)
def reaching(s, k1, k2, br, k3, eps):
    """Smoothed fixed-time reaching term of Theorem 5 / eqs (46), (57).

    Returns ``k1 |s|^{eta_br(s)} tanh(s/eps) + k2 s + k3 tanh(s/eps)``.
    """
    th = math.tanh(s / eps)
    return k1 * abs(s) ** eta(s, br) * th + k2 * s + k3 * th


@njit(cache=True)
def _sgn(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(cache=True)
def channel_law(kind, g, e, de, dd_ref, dhat):
    """One channel of a sliding-mode law, before the input map ``u = G^-1 (acc - F)``.

    Parameters
    ----------
    kind : int
        One of the ``KIND_*`` constants.
    g : ndarray
        Gains. FxT kinds: ``(c1, c2, b, delta, k1, k2, br, k3, eps)``; SMC kinds:
        ``(c, k, q, eps)``; FT kinds: ``(bf, P/Q, k, q, eps)`` (control-law.md section 13).
    e, de : float
        Tracking error ``e = chi - chi_d`` and its derivative.
    dd_ref : float
        Reference second derivative ``chi_d''``.
    dhat : float
        Observer estimate of the disturbance in this channel.

    Returns
    -------
    acc : float
        ``chi_d'' - dhat - (surface term) - (reaching term)``; the control is
        ``u = (acc - F) / G``.
    s : float
        Sliding variable.
    """
    if kind == KIND_FXT or kind == KIND_FXT_SINGULAR:
        c1, c2, b, delta = g[0], g[1], g[2], g[3]
        if kind == KIND_FXT:
            # (51) and (57)
            s = de + c1 * psi_fn(e, b, delta) + c2 * e
            slope = c1 * psi_slope(e, b, delta) + c2
        else:
            # (42) and (46)
            s = de + c1 * vpow(e, b) + c2 * e
            slope = c1 * vpow_slope(e, b) + c2
        acc = dd_ref - dhat - slope * de - reaching(s, g[4], g[5], g[6], g[7], g[8])
        return acc, s
    if kind == KIND_SMC or kind == KIND_SMC_TANH:
        c, k, q, eps = g[0], g[1], g[2], g[3]
        s = de + c * e
        sw = math.tanh(s / eps) if kind == KIND_SMC_TANH else _sgn(s)
        return dd_ref - dhat - c * de - k * sw - q * s, s
    # FT (Feng et al. 2002 NTSM), 1 < P/Q < 2
    bf, pq, k, q, eps = g[0], g[1], g[2], g[3], g[4]
    s = e + sig(de, pq) / bf
    sw = math.tanh(s / eps) if kind == KIND_FT_TANH else _sgn(s)
    return dd_ref - dhat - bf / pq * sig(de, 2.0 - pq) - k * sw - q * s, s


@njit(cache=True)
def observer_rhs(sigma, khat, op):
    """Observer estimate (22) and adaptive-gain derivative (23) of one channel.

    Parameters
    ----------
    sigma : float
        Auxiliary variable ``sigma = v - xi`` (20).
    khat : float
        Adaptive gain.
    op : ndarray (6,)
        ``(Tp, p, eps_o, gamma, mu, k0)``.

    Returns
    -------
    dhat : float
        ``[lam1 |sigma|^(1-p) + lam2 |sigma|^(1+p) + khat] tanh(sigma/eps_o)``.
    khat_dot : float
        ``gamma (sigma tanh(sigma/eps_o) - mu khat)``.
    """
    tp, p, eps_o, gamma, mu = op[0], op[1], op[2], op[3], op[4]
    base = math.pi / (p * tp)
    lam1 = base * 2.0 ** (p / 2.0 - 1.0)
    lam2 = base * 2.0 ** (-p / 2.0 - 1.0)
    a = abs(sigma)
    th = math.tanh(sigma / eps_o)
    dhat = (lam1 * a ** (1.0 - p) + lam2 * a ** (1.0 + p) + khat) * th
    return dhat, gamma * (sigma * th - mu * khat)


@njit(cache=True)
def observer_robust_rhs(sigma, khat, op, rp, freeze):
    """Observer estimate and adaptive-gain derivative with the flight safeguards.

    Same as :func:`observer_rhs` when ``rp = (0, inf, inf)`` and ``freeze`` is False; otherwise

    * dead zone: the adaptation is driven by ``sd = sign(sigma) max(|sigma| - sigma_dead, 0)``,
      so a ``|sigma|`` within the measurement noise does not grow ``khat`` (leakage still acts);
    * conditional integration: with ``freeze`` (the command was saturated) ``khat' = 0``;
    * projection: ``khat`` may not grow above ``k_max`` (``khat' <= 0`` there);
    * the estimate is clipped to ``|dhat| <= dhat_max``.

    Parameters
    ----------
    sigma, khat : float
        Auxiliary variable and adaptive gain.
    op : ndarray (6,)
        ``(Tp, p, eps_o, gamma, mu, k0)``.
    rp : ndarray (3,)
        ``(sigma_dead, k_max, dhat_max)`` (``inf`` disables the last two).
    freeze : bool
        Hold ``khat`` (the command is saturated).

    Returns
    -------
    dhat, khat_dot : float
    """
    dhat, kd = observer_rhs(sigma, khat, op)
    dead = rp[0]
    if dead > 0.0:
        a = abs(sigma) - dead
        sd = 0.0
        if a > 0.0:
            sd = a if sigma > 0.0 else -a
        kd = op[3] * (sd * math.tanh(sigma / op[2]) - op[4] * khat)
    if freeze:
        kd = 0.0
    if khat >= rp[1] and kd > 0.0:
        kd = 0.0
    dmax = rp[2]
    if dhat > dmax:
        dhat = dmax
    elif dhat < -dmax:
        dhat = -dmax
    return dhat, kd


@njit(cache=True)
def observer_advance(xi, khat, v_prev, v_now, accel, dt_s, max_sub_dt_s, op, dhat_out, rp, freeze):
    """Advance the observer states over one sample interval, in place.

    The measured velocity is interpolated linearly between the two samples (consistent with
    an acceleration held over the interval) and the states are integrated with explicit Euler
    sub-steps of at most ``max_sub_dt_s``, so the observer stays stable at any control rate
    (its local gain ``d dhat / d sigma ~ khat / eps_o`` is about 100-150 1/s).

    Parameters
    ----------
    xi, khat : ndarray (n,)
        Observer states (21), (23); updated in place.
    v_prev, v_now : ndarray (n,)
        Velocity samples at the start and end of the interval.
    accel : ndarray (n,)
        Known acceleration ``F + G u`` applied over the interval.
    dt_s : float
        Interval [s]; 0 only recomputes the estimate.
    max_sub_dt_s : float
        Largest Euler sub-step [s].
    op : ndarray (6,)
        Observer parameters.
    dhat_out : ndarray (n,)
        Receives the estimate at the end of the interval.
    rp : ndarray (3,)
        Safeguards ``(sigma_dead, k_max, dhat_max)`` of :func:`observer_robust_rhs`
        (``(0, inf, inf)``: none, the paper's observer).
    freeze : bool
        Hold ``khat`` over this interval (conditional integration while saturated).

    Returns
    -------
    bool
        False (and nothing changed) when a velocity or acceleration sample is not finite, so
        a bad sample cannot poison the states.
    """
    n = xi.shape[0]
    for i in range(n):
        if not (math.isfinite(v_now[i]) and math.isfinite(accel[i])):
            return False
    nsub = 0
    if dt_s > 0.0:
        nsub = int(math.ceil(dt_s / max_sub_dt_s - 1e-9))
        if nsub < 1:
            nsub = 1
    for i in range(n):
        x = xi[i]
        k = khat[i]
        if nsub > 0:
            h = dt_s / nsub
            for j in range(nsub):
                v = v_prev[i] + (v_now[i] - v_prev[i]) * (j / nsub)
                dh, kd = observer_robust_rhs(v - x, k, op, rp, freeze)
                x += h * (accel[i] + dh)
                k += h * kd
                if k < 0.0:
                    # khat >= 0 holds for the ODE (sigma tanh >= 0); keep it under Euler too.
                    k = 0.0
                elif k > rp[1]:
                    k = rp[1]
        xi[i] = x
        khat[i] = k
        dhat_out[i], _ = observer_robust_rhs(v_now[i] - x, k, op, rp, freeze)
    return True


@njit(cache=True)
def _clip_angle(angle_rad, max_rad):
    """``(angle, clipped)``: ``angle_rad`` clipped to ``[-max_rad, max_rad]`` [rad]."""
    if angle_rad > max_rad:
        return max_rad, True
    if angle_rad < -max_rad:
        return -max_rad, True
    return angle_rad, False


@njit(cache=True)
def thrust_map(ux, uy, uz, psi_d, m, g, lim):
    """Eq (3): virtual control -> total thrust and desired roll/pitch, with the guards.

    Guards, in order: ``U_z >= uz_min_factor g`` (thrust stays positive); the tilt, by ONE of
    two notions: with ``max_total_tilt_rad`` set (the flight setting), the total tilt of the
    thrust vector ``<= max_total_tilt_rad`` (horizontal ``U`` scaled down, vertical kept, as PX4
    limits tilt) and nothing else; without it (the paper's setting, section 3)
    ``|phi_d|, |theta_d| <= max_tilt_rad`` per angle, after which ``u1`` is recomputed so that
    its vertical component is still ``m (U_z + g)``; then ``thrust_min_n <= u1 <= thrust_max_n``.
    Nothing downstream changes the attitude again (the runtime's supervisor only checks it).

    With the tilt decoupled (``lim[5]``, a flight option) a thrust below hover does not steepen
    the tilt: eq (3) divides the horizontal demand by ``U_z + g``, so a loop easing off its
    thrust (a descent braked less, the ground's stop at a touchdown, the estimate's vertical
    noise) tilts further for the same horizontal demand. The attitude is then found with
    ``max(U_z + g, g)`` (PX4's ``MPC_ACC_DECOUPLE`` takes ``g`` always; above hover eq (3) is
    kept, which tilts less), the thrust keeps its vertical component ``m (U_z + g)`` and the
    horizontal acceleration it realises, ``(U_z + g) / g`` of the demand while the thrust is
    below hover, is what ``ux_used``/``uy_used`` report.

    Parameters
    ----------
    ux, uy, uz : float
        Virtual accelerations ``U`` [m/s^2] (ENU, ``U_z`` excludes gravity).
    psi_d : float
        Desired yaw [rad].
    m, g : float
        Mass [kg] and gravity [m/s^2].
    lim : ndarray (5,) or (6,)
        ``(max_tilt_rad, uz_min_factor, thrust_min_n, thrust_max_n, max_total_tilt_rad)``
        (``inf`` disables the last two), and optionally ``tilt_decouple`` (> 0: the attitude is
        found with the vertical specific force ``max(U_z + g, g)``, the thrust keeps its
        vertical component ``m (U_z + g)``, :class:`~offboard_fxt.control.config.LoopOptions`
        ``tilt_decouple``).

    Returns
    -------
    u1 : float
        Total thrust [N].
    phi_d, theta_d : float
        Desired roll and pitch [rad].
    ux_used, uy_used, uz_used : float
        ``U`` after the guards that act on it [m/s^2].
    saturated : bool
        True when any guard changed the output.
    """
    max_tilt, uz_min_factor, tmin, tmax = lim[0], lim[1], lim[2], lim[3]
    max_total = lim[4]
    sat = False
    uz_min = uz_min_factor * g
    if uz < uz_min:
        uz = uz_min
        sat = True
    w = uz + g
    # the vertical specific force the attitude is found with: with the decoupling (lim[5] set)
    # no less than g, so a thrust below hover does not steepen the tilt
    w_att = w
    if lim.shape[0] > 5 and lim[5] > 0.0 and w < g:
        w_att = g
    if max_total < 0.5 * math.pi:
        h = math.sqrt(ux * ux + uy * uy)
        h_max = w_att * math.tan(max_total)
        if h > h_max:
            ux *= h_max / h
            uy *= h_max / h
            sat = True
    norm = math.sqrt(ux * ux + uy * uy + w_att * w_att)
    # the thrust whose vertical component is m w along that attitude (m norm when coupled)
    u1 = m * norm * (w / w_att)
    sp, cp = math.sin(psi_d), math.cos(psi_d)
    arg = (ux * sp - uy * cp) / norm
    arg = min(1.0, max(-1.0, arg))
    phi_d = math.asin(arg)
    theta_d = math.atan2(ux * cp + uy * sp, w_att)
    if w_att != w:
        # what that thrust realises horizontally: the demand times w / g
        ux *= w / w_att
        uy *= w / w_att
    clipped = False
    # The total-tilt limit above, when set, is the only tilt notion (the flight setting); the
    # per-angle clip is the paper's (section 3), kept for its study: it allows 48 deg of total
    # tilt at 35 deg per angle.
    if max_total >= 0.5 * math.pi:
        phi_d, clipped_phi = _clip_angle(phi_d, max_tilt)
        theta_d, clipped_theta = _clip_angle(theta_d, max_tilt)
        clipped = clipped_phi or clipped_theta
    if clipped:
        # Keep the vertical thrust component at m (U_z + g): with the magnitude of the unclipped
        # U, a large horizontal demand would turn into a climb (a 10 m error asked for 1216 N,
        # 62 g, and the vehicle rose ~1000 m). The guard's purpose is a flyable command, so the
        # altitude loop keeps priority, as PX4 does when it limits tilt.
        sat = True
        u1 = m * w / (math.cos(phi_d) * math.cos(theta_d))
    if u1 < tmin:
        u1 = tmin
        sat = True
    elif u1 > tmax:
        u1 = tmax
        sat = True
    return u1, phi_d, theta_d, ux, uy, uz, sat


@njit(cache=True)
def command_filter_rhs(x_r, dx_r, x_d, wf, zf):
    """Second-order command filter of section 3: ``x_r'' = wf^2 (x_d - x_r) - 2 zf wf x_r'``."""
    return wf * wf * (x_d - x_r) - 2.0 * zf * wf * dx_r


def gains_array(kind: int, gains) -> np.ndarray:
    """Pack a gain dataclass into the array layout :func:`channel_law` expects.

    Parameters
    ----------
    kind : int
        ``KIND_*`` constant.
    gains : FxtGains, SmcGains or FtGains
        Gains of :mod:`offboard_fxt.control.config`.

    Returns
    -------
    ndarray (9,)
        Zero-padded gain vector.
    """
    out = np.zeros(9)
    if kind in (KIND_FXT, KIND_FXT_SINGULAR):
        vals = [gains.c1, gains.c2, gains.b, gains.delta, gains.k1, gains.k2, gains.br,
                gains.k3, gains.eps]
    elif kind in (KIND_SMC, KIND_SMC_TANH):
        vals = [gains.c, gains.k, gains.q, gains.eps]
    else:
        vals = [gains.bf, gains.p_over_q, gains.k, gains.q, gains.eps]
    out[: len(vals)] = vals
    return out


@njit(cache=True)
def position_law(kind, g, lim, m, grav, e, de, acc_ref, yaw_d, dhat, u_out, s_out):
    """Position loop of one step: per-axis law (``G = 1``, ``F = 0``) then eq (3) with guards.

    Parameters
    ----------
    kind : int
        ``KIND_*`` constant.
    g : ndarray (9,)
        Position gains.
    lim : ndarray (5,)
        Guards (layout of :func:`thrust_map`).
    m, grav : float
        Mass [kg], gravity [m/s^2].
    e, de, acc_ref, dhat : ndarray (3,)
        Position error [m], velocity error [m/s], reference acceleration and disturbance
        estimate [m/s^2].
    yaw_d : float
        Desired yaw [rad].
    u_out, s_out : ndarray (3,)
        Receive the virtual control ``U`` (after the guards that act on it) and the sliding
        variables.

    Returns
    -------
    u1, phi_d, theta_d : float
        Thrust [N], desired roll and pitch [rad].
    saturated : bool
    """
    return position_law_hv(kind, g, g, lim, m, grav, e, de, acc_ref, yaw_d, dhat, u_out, s_out)


@njit(cache=True)
def position_law_hv(kind, g_h, g_v, lim, m, grav, e, de, acc_ref, yaw_d, dhat, u_out, s_out):
    """:func:`position_law` with one gain vector for the horizontal axes (ENU x and y) and
    another for the vertical one.

    Parameters
    ----------
    kind : int
        ``KIND_*`` constant.
    g_h, g_v : ndarray (9,)
        Position gains of the horizontal and of the vertical channels.
    lim, m, grav, e, de, acc_ref, yaw_d, dhat, u_out, s_out
        As :func:`position_law`.

    Returns
    -------
    u1, phi_d, theta_d : float
        Thrust [N], desired roll and pitch [rad].
    saturated : bool
    """
    u_out[0], s_out[0] = channel_law(kind, g_h, e[0], de[0], acc_ref[0], dhat[0])
    u_out[1], s_out[1] = channel_law(kind, g_h, e[1], de[1], acc_ref[1], dhat[1])
    u_out[2], s_out[2] = channel_law(kind, g_v, e[2], de[2], acc_ref[2], dhat[2])
    u1, phi_d, theta_d, ux, uy, uz, sat = thrust_map(u_out[0], u_out[1], u_out[2], yaw_d, m,
                                                     grav, lim)
    u_out[0], u_out[1], u_out[2] = ux, uy, uz
    return u1, phi_d, theta_d, sat


def scale_slopes(kind: int, g: np.ndarray, frac: float, out: np.ndarray | None = None) -> np.ndarray:
    """The gain vector whose law has its local slopes at ``e = s = 0`` scaled by ``frac``.

    Near the origin a sliding-mode channel is the PD loop ``e'' + (L + K) e' + L K e = 0``
    (:mod:`offboard_fxt.control.tuning`); scaling both slopes by ``frac`` moves its double pole
    from ``omega`` to ``frac omega`` and keeps the law's shape: FxT kinds (51)/(57) and (42)/(46)
    scale ``c1``, ``c2``, ``k1``, ``k2`` by ``frac`` and divide ``eps`` by it (``k3`` stays, the
    robustness margin); SMC kinds scale ``c`` and ``q`` and divide ``eps`` by it (``k`` stays;
    the sign law's reaching slope is unbounded at the origin and only its linear part moves).
    FT kinds have no linear slope at the origin and are returned unchanged.

    Parameters
    ----------
    kind : int
        ``KIND_*`` constant.
    g : ndarray (9,)
        Gains (layout of :func:`gains_array`).
    frac : float
        Scale of the slopes, in (0, 1] in use (> 0).
    out : ndarray (9,), optional
        Written and returned instead of a new vector (a controller ramping the scale every tick
        reuses one).

    Returns
    -------
    ndarray (9,)
        The scaled gains (``g`` itself when ``frac`` is 1 or the kind has no slope to scale).
    """
    if not (frac > 0.0 and math.isfinite(frac)):
        raise ValueError(f"slope scale must be a positive number, got {frac!r}")
    if frac == 1.0 or kind in (KIND_FT, KIND_FT_TANH):
        return g
    if out is None:
        out = g.copy()
    else:
        out[:] = g
    if kind in (KIND_FXT, KIND_FXT_SINGULAR):
        out[0] *= frac
        out[1] *= frac
        out[4] *= frac
        out[5] *= frac
        out[8] /= frac
    else:
        out[0] *= frac
        out[2] *= frac
        out[3] /= frac
    return out
