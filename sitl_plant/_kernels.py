"""Compiled hot path of the plant: rigid-body step, body-rate PID and mixer (numba).

These are the only implementations: :class:`sitl_plant.physics.Physics`,
:class:`sitl_plant.autopilot.RateControl` and :class:`sitl_plant.autopilot.Mixer` call them one
at a time, and :func:`rate_period` chains them for one rate-loop period so that the server's
1 kHz physics at ``--speed 5`` costs microseconds per step instead of tens. Quaternion products
use :func:`sitl_plant.rotations.quat_mul`, compiled as is.

State vector ``x`` (17): position NED (3), velocity NED (3), q FRD->NED (4), body rate FRD (3),
rotor thrusts (4) [SI units]; the ground contact keeps, per contact point, its friction anchor
and mode in a separate array (``gear``, :func:`physics_step`).

Every kernel is compiled with :func:`sitl_plant._numba_cache.kernel`: numba's on-disk cache, in
a directory keyed on a hash of this file and :mod:`sitl_plant.rotations`.
"""

from __future__ import annotations

import math

import numpy as np

from sitl_plant._numba_cache import kernel
from sitl_plant.rotations import quat_mul

_qmul = kernel(quat_mul)

N_X = 17
_D2R = math.pi / 180.0
N_FEET = 4
"""Feet of the landing gear: the first contact points (:func:`contact_points`)."""
N_CONTACTS = 8
"""Contact points: the four feet, then the four rotor hubs (which touch only once tipped over)."""
N_PC = 25
"""Length of :func:`physics_constants`."""
V_STICK_M_S = 0.002
"""A sliding foot sticks again below this speed over the ground [m/s]."""
CONTACT = 1
"""Flag of :func:`physics_step`: a contact point touches the ground."""
TIPPED = 2
"""Flag of :func:`physics_step`: a crash condition this step: tilted past the tip angle on the
feet, or a rotor hub on the ground, with the rotors giving thrust."""


def physics_constants(airframe, dt_s: float) -> np.ndarray:
    """Constants of :func:`physics_step` packed in one array (fewer arguments, faster calls).

    The first 15: thrust, motor lag, inertia and drag; then the ground contact (per contact
    point): normal stiffness ``m g / (4 deflection)``, its critical damping ``sqrt(k m)``, the
    same tangential stiffness and damping, static and kinetic friction, the ground plane's z
    (the feet touch it with the centre of mass at z = 0 and the legs compressed by
    ``deflection``), a cap of 10 m g per point, the cosine of the tip angle, and 1.0 for PX4
    SIH's ground (``LandingGear.model == "sih"``: no feet, :func:`physics_step`) else 0.0.
    """
    af = airframe
    gear = af.gear
    k = af.mass_kg * af.g_m_s2 / (N_FEET * gear.deflection_m)
    c = math.sqrt(k * af.mass_kg)
    return np.array([
        af.rotor_max_thrust_n, af.thrust_model_factor, af.mass_kg, af.g_m_s2,
        1.0 - math.exp(-dt_s / af.motor_tau_up_s), 1.0 - math.exp(-dt_s / af.motor_tau_down_s),
        *af.inertia_kg_m2, *af.drag_lin_n_s_m, *af.drag_ang_n_m_s,
        k, c, k, c, gear.friction_static, gear.friction_kinetic, gear.foot_z_m - gear.deflection_m,
        10.0 * af.mass_kg * af.g_m_s2, math.cos(gear.tip_angle_rad),
        1.0 if gear.model == "sih" else 0.0,
    ])


def contact_points(airframe) -> np.ndarray:
    """Body FRD positions (:data:`N_CONTACTS`, 3) of the feet (front right, front left, rear
    left, rear right) and of the rotor hubs (taken in the plane of the centre of mass) [m]."""
    g = airframe.gear
    feet = [(g.foot_x_m, g.foot_y_m, g.foot_z_m), (g.foot_x_m, -g.foot_y_m, g.foot_z_m),
            (-g.foot_x_m, -g.foot_y_m, g.foot_z_m), (-g.foot_x_m, g.foot_y_m, g.foot_z_m)]
    hubs = [(r.x_m, r.y_m, 0.0) for r in airframe.rotors]
    return np.array(feet + hubs, dtype=float)


def resting_gear(contacts: np.ndarray, pos_ned_m=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Contact state (:func:`physics_step`'s ``gear``) of a level vehicle standing at rest with
    its centre of mass at ``pos_ned_m`` (z = 0): the four feet gripping where they stand, the
    hubs off the ground. A start from it is exactly at rest (no settling of the legs)."""
    gear = np.zeros((contacts.shape[0], 3))
    if pos_ned_m[2] >= 0.0:
        for i in range(N_FEET):
            gear[i] = (pos_ned_m[0] + contacts[i, 0], pos_ned_m[1] + contacts[i, 1], 1.0)
    return gear


@kernel
def physics_step(x, on_ground, u, dt, torque_cols, pc, ext, x_out, acc_out, contacts, gear):
    """One semi-implicit Euler step (model of :mod:`sitl_plant.physics`); returns flags
    (:data:`CONTACT`, :data:`TIPPED`).

    ``pc``: :func:`physics_constants` for this ``dt``. ``ext`` (9): external acceleration NED,
    angular acceleration FRD, wind NED. ``x_out`` (17) and ``acc_out`` (3) receive the new state
    and the step's acceleration. ``contacts`` (n, 3): :func:`contact_points`; ``gear`` (n, 3),
    updated in place: per point the friction anchor (north, east) [m] and its mode (0 off the
    ground, 1 stuck at the anchor, 2 sliding).

    With PX4 SIH's ground (``pc[24] == 1``) there are no contact points: at or below the plane
    z = 0 with the forces pushing down, the ground cancels them all and stops the vehicle
    (sih.cpp: ground force = -sum of forces, and -m v / dt on touching), so the position holds
    and the attitude follows the torques freely; nothing tips over.
    """
    t_max, f, m, g, a_up, a_dn = pc[0], pc[1], pc[2], pc[3], pc[4], pc[5]
    n_rot = u.shape[0]
    ex0, ex1, ex2 = ext[0], ext[1], ext[2]
    if on_ground and ex0 == 0.0 and ex1 == 0.0 and ex2 == 0.0 and ext[3] == 0.0 \
            and ext[4] == 0.0 and ext[5] == 0.0 and ext[6] == 0.0 and ext[7] == 0.0 and ext[8] == 0.0:
        idle = True
        for i in range(n_rot):
            if u[i] != 0.0 or x[13 + i] != 0.0:
                idle = False
        for i in range(N_FEET):
            if gear[i, 2] != 1.0:
                idle = False  # not standing on all four feet (or not computed yet)
        if idle:
            moving = 0.0
            for i in range(3, 6):
                moving += x[i] * x[i]
            for i in range(10, 13):
                moving += x[i] * x[i]
            if moving < 1e-12:
                # Settled on its four feet with the motors stopped: nothing moves.
                for i in range(N_X):
                    x_out[i] = x[i]
                acc_out[0] = acc_out[1] = acc_out[2] = 0.0
                return CONTACT
    total = 0.0
    mx = 0.0
    my = 0.0
    mz = 0.0
    for i in range(n_rot):
        ui = u[i]
        if ui < 0.0:
            ui = 0.0
        elif ui > 1.0:
            ui = 1.0
        tc = t_max * ((1.0 - f) * ui + f * ui * ui)
        ti = x[13 + i]
        ti = ti + (tc - ti) * (a_up if tc > ti else a_dn)
        x_out[13 + i] = ti
        total += ti
        mx += torque_cols[i, 0] * ti
        my += torque_cols[i, 1] * ti
        mz += torque_cols[i, 2] * ti
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    # Rotation matrix body -> NED; its third column is the body z axis (thrust along -z body).
    r00 = 1 - 2 * (qy * qy + qz * qz)
    r01 = 2 * (qx * qy - qw * qz)
    r02 = 2 * (qx * qz + qw * qy)
    r10 = 2 * (qx * qy + qw * qz)
    r11 = 1 - 2 * (qx * qx + qz * qz)
    r12 = 2 * (qy * qz - qw * qx)
    r20 = 2 * (qx * qz - qw * qy)
    r21 = 2 * (qy * qz + qw * qx)
    r22 = 1 - 2 * (qx * qx + qy * qy)
    vx, vy, vz = x[3], x[4], x[5]
    wx, wy, wz = x[10], x[11], x[12]
    fx = -r02 * total - pc[9] * (vx - ext[6])
    fy = -r12 * total - pc[10] * (vy - ext[7])
    fz = -r22 * total - pc[11] * (vz - ext[8])
    flags = 0
    if pc[24] == 1.0:
        ax = fx / m + ex0
        ay = fy / m + ex1
        az = fz / m + g + ex2
        held = x[2] >= 0.0 and az > 0.0
        if held:
            flags = CONTACT
        return _integrate(x, qw, qx, qy, qz, ax, ay, az, mx, my, mz, held, dt, pc, ext, x_out, acc_out, flags)
    # Ground contact: each point a spring-damper along the normal, with stick-slip friction.
    kn, cn, kt, ct, mu_s, mu_k, plane_z, fn_cap = pc[15], pc[16], pc[17], pc[18], pc[19], pc[20], pc[21], pc[22]
    feet_down = False
    hub_down = False
    cmx = 0.0
    cmy = 0.0
    cmz = 0.0
    # body rate in NED, for the velocity of each point
    ox = r00 * wx + r01 * wy + r02 * wz
    oy = r10 * wx + r11 * wy + r12 * wz
    oz = r20 * wx + r21 * wy + r22 * wz
    for i in range(contacts.shape[0]):
        bx, by, bz = contacts[i, 0], contacts[i, 1], contacts[i, 2]
        rwx = r00 * bx + r01 * by + r02 * bz
        rwy = r10 * bx + r11 * by + r12 * bz
        rwz = r20 * bx + r21 * by + r22 * bz
        pen = x[2] + rwz - plane_z
        if pen <= 0.0:
            gear[i, 2] = 0.0
            continue
        flags |= CONTACT
        if i < N_FEET:
            feet_down = True
        else:
            hub_down = True
        pvx = vx + oy * rwz - oz * rwy
        pvy = vy + oz * rwx - ox * rwz
        pvz = vz + ox * rwy - oy * rwx
        fn = kn * pen + cn * pvz
        fn = 0.0 if fn < 0.0 else (fn_cap if fn > fn_cap else fn)
        ptx = x[0] + rwx
        pty = x[1] + rwy
        mode = gear[i, 2]
        if mode == 0.0:
            gear[i, 0], gear[i, 1] = ptx, pty
            mode = 1.0
        # Elasto-plastic friction: a spring to the anchor while the point grips (up to the
        # static limit); sliding, the kinetic force against the motion, the anchor dragged
        # behind at that force, so a point that stops grips again at the kinetic force.
        ftx = -kt * (ptx - gear[i, 0]) - ct * pvx
        fty = -kt * (pty - gear[i, 1]) - ct * pvy
        vt = math.sqrt(pvx * pvx + pvy * pvy)
        if mode == 2.0 and vt < V_STICK_M_S:
            mode = 1.0
        if mode == 1.0 and ftx * ftx + fty * fty > (mu_s * fn) ** 2:
            mode = 2.0
        if mode == 2.0:
            if vt >= V_STICK_M_S:
                dx, dy = -pvx / vt, -pvy / vt
            else:
                fm = math.sqrt(ftx * ftx + fty * fty)
                dx, dy = (ftx / fm, fty / fm) if fm > 0.0 else (0.0, 0.0)
            ftx, fty = mu_k * fn * dx, mu_k * fn * dy
            gear[i, 0] = ptx + ftx / kt
            gear[i, 1] = pty + fty / kt
        gear[i, 2] = mode
        fzc = -fn  # the ground pushes up (NED z down)
        fx += ftx
        fy += fty
        fz += fzc
        # torque about the centre of mass in body axes: r_body x (R^T F)
        fbx = r00 * ftx + r10 * fty + r20 * fzc
        fby = r01 * ftx + r11 * fty + r21 * fzc
        fbz = r02 * ftx + r12 * fty + r22 * fzc
        cmx += by * fbz - bz * fby
        cmy += bz * fbx - bx * fbz
        cmz += bx * fby - by * fbx
    if total > 0.01 * m * g and ((feet_down and r22 < pc[23]) or hub_down):
        flags |= TIPPED
    ax = fx / m + ex0
    ay = fy / m + ex1
    az = fz / m + g + ex2
    return _integrate(x, qw, qx, qy, qz, ax, ay, az, mx + cmx, my + cmy, mz + cmz, False, dt, pc, ext,
                      x_out, acc_out, flags)


@kernel
def _integrate(x, qw, qx, qy, qz, ax, ay, az, mx, my, mz, held, dt, pc, ext, x_out, acc_out, flags):
    """The step's integration (:func:`physics_step`): translational acceleration NED ``a*`` and
    torque FRD ``m*`` (contact torques included); ``held``: the velocity is set to zero and
    the position kept (SIH's ground). Writes ``x_out`` (but the rotor thrusts) and ``acc_out``;
    returns ``flags``."""
    vx, vy, vz = x[3], x[4], x[5]
    wx, wy, wz = x[10], x[11], x[12]
    ixx, iyy, izz = pc[6], pc[7], pc[8]
    # Euler's equations: I dw = M - w x (I w) - drag. The disturbance's angular acceleration
    # acts on a vehicle in the air: SIH's ground holds no moment (the rotors' own torques turn
    # a vehicle standing on it), so a disturbance torque there would spin a parked vehicle that
    # any real contact holds (0.5 rad/s^2 on SIH's quad is 0.0125 N m against a tipping moment
    # of 1.4 N m).
    ea = 0.0 if held else 1.0
    dwx = (mx - (wy * izz * wz - wz * iyy * wy) - pc[12] * wx) / ixx + ea * ext[3]
    dwy = (my - (wz * ixx * wx - wx * izz * wz) - pc[13] * wy) / iyy + ea * ext[4]
    dwz = (mz - (wx * iyy * wy - wy * ixx * wx) - pc[14] * wz) / izz + ea * ext[5]
    wx += dwx * dt
    wy += dwy * dt
    wz += dwz * dt
    if held:
        nvx, nvy, nvz = 0.0, 0.0, 0.0
    else:
        nvx, nvy, nvz = vx + ax * dt, vy + ay * dt, vz + az * dt
    px, py, pz = x[0] + nvx * dt, x[1] + nvy * dt, x[2] + nvz * dt
    # Exact rotation over the step for a rate held constant (body frame: right multiply).
    wn = math.sqrt(wx * wx + wy * wy + wz * wz)
    if wn > 1e-12:
        half = 0.5 * wn * dt
        sn = math.sin(half) / wn
        qn = _qmul(np.array([qw, qx, qy, qz]), np.array([math.cos(half), wx * sn, wy * sn, wz * sn]))
        k = 1.0 / math.sqrt(qn[0] * qn[0] + qn[1] * qn[1] + qn[2] * qn[2] + qn[3] * qn[3])
        if qn[0] < 0.0:
            k = -k  # canonical sign, w >= 0
        qw, qx, qy, qz = qn[0] * k, qn[1] * k, qn[2] * k, qn[3] * k
    x_out[0], x_out[1], x_out[2] = px, py, pz
    x_out[3], x_out[4], x_out[5] = nvx, nvy, nvz
    x_out[6], x_out[7], x_out[8], x_out[9] = qw, qx, qy, qz
    x_out[10], x_out[11], x_out[12] = wx, wy, wz
    acc_out[0] = (nvx - vx) / dt
    acc_out[1] = (nvy - vy) / dt
    acc_out[2] = (nvz - vz) / dt
    return flags


@kernel
def rate_update(rate, rate_sp, dt, landed, sat, gains, rs, torque_out):
    """Body-rate PID of :class:`sitl_plant.autopilot.RateControl` (PX4 ``RateControl``).

    ``gains`` (3, 5): P, I, D, K, integrator limit per axis. ``rs`` (10) is the controller state,
    updated in place: integral (3), previous rate (3), filtered angular acceleration (3), and a
    flag set once a previous rate exists. ``torque_out`` (3) receives the torque in [-1, 1].
    """
    if rs[9] == 0.0:
        rs[3], rs[4], rs[5] = rate[0], rate[1], rate[2]
        rs[9] = 1.0
    # D on the measured angular acceleration, low-passed at 30 Hz (IMU_DGYRO_CUTOFF).
    alpha = dt / (dt + 1.0 / (2 * math.pi * 30.0))
    integ = rs[0:3]
    prev_rate = rs[3:6]
    acc_f = rs[6:9]
    for i in range(3):
        kp, ki, kd, kk, lim = gains[i, 0], gains[i, 1], gains[i, 2], gains[i, 3], gains[i, 4]
        raw = (rate[i] - prev_rate[i]) / dt
        acc_f[i] += alpha * (raw - acc_f[i])
        err = rate_sp[i] - rate[i]
        tq = kk * (kp * err + integ[i] - kd * acc_f[i])
        torque_out[i] = -1.0 if tq < -1.0 else (1.0 if tq > 1.0 else tq)
        if landed:
            integ[i] = 0.0
        else:
            # PX4 fades the integral gain for large errors so it does not wind up in fast
            # manoeuvres; saturation in the error's direction stops it (anti-windup).
            e_n = err / (400.0 * _D2R)
            di = max(0.0, 1.0 - e_n * e_n) * ki * err * dt
            if sat[i] * di > 0:
                di = 0.0
            v = integ[i] + di
            integ[i] = -lim if v < -lim else (lim if v > lim else v)
        prev_rate[i] = rate[i]


@kernel
def mixer_allocate(thrust, torque, mix, thr_mdl_fac, u_out, sat_out):
    """Allocation of :class:`sitl_plant.autopilot.Mixer` (no air mode): yaw gives way first, then
    the collective is lowered, then roll/pitch are scaled down; ``u_out`` gets rotor commands."""
    n = mix.shape[0]
    t = min(max(thrust, 0.0), 1.0)
    tr, tp, ty = torque[0], torque[1], torque[2]
    rp = np.empty(n)
    hi = -1e300
    lo = 1e300
    for i in range(n):
        rp[i] = mix[i, 0] * tr + mix[i, 1] * tp
        hi = max(hi, rp[i])
        lo = min(lo, rp[i])
    sat_out[0] = sat_out[1] = sat_out[2] = 0.0
    if t + hi > 1.0:
        t = max(1.0 - hi, 0.0)
    if t + lo < 0.0 or t + hi > 1.0:
        k = 1.0
        if hi > 0 and t + hi > 1.0:
            k = min(k, (1.0 - t) / hi)
        if lo < 0 and t + lo < 0.0:
            k = min(k, t / -lo)
        for i in range(n):
            rp[i] *= k
        sat_out[0] = 0.0 if tr == 0 else math.copysign(1.0, tr)
        sat_out[1] = 0.0 if tp == 0 else math.copysign(1.0, tp)
    ky = 1.0
    for i in range(n):
        ci = t + rp[i]
        yi = mix[i, 2] * ty
        if yi > 0 and ci + yi > 1.0:
            ky = min(ky, max(0.0, (1.0 - ci) / yi))
        elif yi < 0 and ci + yi < 0.0:
            ky = min(ky, max(0.0, ci / -yi))
    if ky < 1.0:
        sat_out[2] = 0.0 if ty == 0 else math.copysign(1.0, ty)
    f = min(max(thr_mdl_fac, 0.0), 1.0)
    for i in range(n):
        v = t + rp[i] + mix[i, 2] * ty * ky
        v = 0.0 if v < 0.0 else (1.0 if v > 1.0 else v)
        if f > 1e-6:
            # Invert thrust = (1 - f) u + f u^2 so each rotor gives the wanted thrust share.
            v = (-(1 - f) + math.sqrt((1 - f) ** 2 + 4 * f * v)) / (2 * f)
        u_out[i] = v


@kernel
def gyro_measure(rate, z, std, thrust_on, coef, zs, out):
    """Gyro as the rate loop sees it: true ``rate`` plus white noise ``z * std[0]`` while the
    rotors give thrust (``thrust_on``), ``z * std[1]`` otherwise (``z`` (3,) standard normal,
    ``std`` (2, 3)), through a biquad low-pass per axis (``coef`` = b0, b1, b2, a1, a2; ``zs``
    (3, 4) = x[n-1], x[n-2], y[n-1], y[n-2], updated in place). ``coef`` = (1, 0, 0, 0, 0) and
    zero ``std`` pass the true rate exactly."""
    b0, b1, b2, a1, a2 = coef[0], coef[1], coef[2], coef[3], coef[4]
    j = 0 if thrust_on else 1
    for i in range(3):
        xi = rate[i] + z[i] * std[j, i]
        yi = b0 * xi + b1 * zs[i, 0] + b2 * zs[i, 1] - a1 * zs[i, 2] - a2 * zs[i, 3]
        zs[i, 1] = zs[i, 0]
        zs[i, 0] = xi
        zs[i, 3] = zs[i, 2]
        zs[i, 2] = yi
        out[i] = yi


def period_records(n_rotors: int) -> tuple[np.ndarray, np.ndarray]:
    """Zeroed named records of :func:`run_period` for a vehicle with ``n_rotors`` rotors.

    Returns
    -------
    state : structured ndarray (1,)
        What one period changes (fields in the order of the kernels): ``x`` (17) state vector,
        ``acc`` (3) last step's acceleration NED [m/s^2], ``u`` (n) rotor commands [0, 1],
        ``rate_sp`` (3) body-rate setpoint FRD [rad/s], ``torque_in`` (3) normalised torque
        given instead of the rate loop's, ``rs`` (10) rate-loop state (:func:`rate_update`),
        ``sat`` (3) mixer saturation flags, ``gyro_z`` (3) this period's standard-normal
        draws, ``gyro_zs`` (3, 4) gyro filter state, ``gyro_out`` (3) measured rate [rad/s],
        ``gear`` (:data:`N_CONTACTS`, 3) ground contact state (:func:`physics_step`).
    config : structured ndarray (1,)
        What stays between parameter changes: ``pc`` (:data:`N_PC`) :func:`physics_constants`,
        ``contacts`` (:data:`N_CONTACTS`, 3) :func:`contact_points`,
        ``torque_cols`` (n, 3) body torque per newton of each rotor, ``mix`` (n, 3) mixer,
        ``gains`` (3, 5) rate-loop gains, ``gyro_std`` (2, 3), ``gyro_coef`` (5) gyro noise and
        filter (:func:`gyro_measure`), ``thr_mdl_fac`` (THR_MDL_FAC), ``dt`` physics step [s],
        ``rate_dt`` rate-loop period [s].
    """
    f8 = np.float64
    state = np.zeros(1, dtype=[
        ("x", f8, (N_X,)), ("acc", f8, (3,)), ("u", f8, (n_rotors,)), ("rate_sp", f8, (3,)),
        ("torque_in", f8, (3,)), ("rs", f8, (10,)), ("sat", f8, (3,)), ("gyro_z", f8, (3,)),
        ("gyro_zs", f8, (3, 4)), ("gyro_out", f8, (3,)), ("gear", f8, (N_CONTACTS, 3)),
    ])
    config = np.zeros(1, dtype=[
        ("pc", f8, (N_PC,)), ("contacts", f8, (N_CONTACTS, 3)),
        ("torque_cols", f8, (n_rotors, 3)), ("mix", f8, (n_rotors, 3)),
        ("gains", f8, (3, 5)), ("gyro_std", f8, (2, 3)), ("gyro_coef", f8, (5,)),
        ("thr_mdl_fac", f8), ("dt", f8), ("rate_dt", f8),
    ])
    config[0]["gyro_coef"][0] = 1.0
    return state, config


@kernel
def run_period(state, config, on_ground, thrust, use_torque, control, landed, n_steps, ext_rows,
               hist, hist_k):
    """Optionally the rate PID (or a given torque) and the mixer, then ``n_steps`` physics steps.

    ``state`` and ``config`` are the named records of :func:`period_records`; ``state`` is
    updated in place. ``control`` runs the rate loop (period ``config.rate_dt``) on the measured
    gyro (:func:`gyro_measure`, result in ``state.gyro_out``) and the mixer first, on
    ``state.torque_in`` instead of the rate loop's torque with ``use_torque``; otherwise the
    rotor commands ``state.u`` are held. ``ext_rows`` (n_steps, 9) holds the external input of
    each step. With ``hist_k >= 0`` the state after each step ``k`` (counting from
    ``hist_k + 1``) is written to ``hist[k % len(hist)]`` (13 columns: the truth history of the
    reporting model). Returns the flags of :func:`physics_step`: :data:`CONTACT` after the last
    step, :data:`TIPPED` if any step saw it.
    """
    s = state[0]
    c = config[0]
    x = s.x
    torque = np.empty(3)
    if control:
        thrust_on = x[13] + x[14] + x[15] + x[16] > 0.0
        gyro_measure(x[10:13], s.gyro_z, c.gyro_std, thrust_on, c.gyro_coef, s.gyro_zs, s.gyro_out)
        if use_torque:
            for i in range(3):
                torque[i] = s.torque_in[i]
        else:
            rate_update(s.gyro_out, s.rate_sp, c.rate_dt, landed, s.sat, c.gains, s.rs, torque)
        mixer_allocate(thrust, torque, c.mix, c.thr_mdl_fac, s.u, s.sat)
    x_new = np.empty(N_X)
    n_hist = hist.shape[0]
    flags = CONTACT if on_ground else 0
    tipped = 0
    for k in range(n_steps):
        flags = physics_step(x, (flags & CONTACT) != 0, s.u, c.dt, c.torque_cols, c.pc, ext_rows[k],
                             x_new, s.acc, c.contacts, s.gear)
        tipped |= flags & TIPPED
        for i in range(N_X):
            x[i] = x_new[i]
        if hist_k >= 0:
            row = (hist_k + 1 + k) % n_hist
            for i in range(13):
                hist[row, i] = x[i]
    return (flags & CONTACT) | tipped


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel by running each once on dummy data."""
    x = np.zeros(N_X)
    x[6] = 1.0
    u = np.full(4, 0.5)
    tc = np.zeros((4, 3))
    pc = np.ones(N_PC)
    ext = np.zeros((1, 9))
    mix = np.full((4, 3), 0.5)
    state, config = period_records(4)
    state[0]["x"][:] = x
    config[0]["pc"][:] = pc
    config[0]["mix"][:] = mix
    config[0]["dt"], config[0]["rate_dt"] = 1e-3, 2e-3
    run_period(state, config, True, 0.5, False, True, False, 1, ext, np.zeros((2, 13)), 0)
    physics_step(x, False, u, 1e-3, tc, pc, ext[0], np.zeros(N_X), np.zeros(3),
                 np.zeros((N_CONTACTS, 3)), np.zeros((N_CONTACTS, 3)))
    rate_update(np.zeros(3), np.zeros(3), 2e-3, False, np.zeros(3), np.zeros((3, 5)), np.zeros(10), np.zeros(3))
    mixer_allocate(0.5, np.zeros(3), mix, 0.0, np.zeros(4), np.zeros(3))
    # called only once armed: compiled at arming it would stall the plant for a second
    attitude_rate_setpoint(np.array([1.0, 0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0, 0.0]), 0.0,
                           np.ones(7), np.zeros(3))


@kernel
def attitude_rate_setpoint(q, qd, yawspeed_ff_rad_s, ap, out):
    """Body-rate setpoint FRD [rad/s] of :class:`sitl_plant.autopilot.AttitudeControl` (PX4
    ``AttitudeControl``: the thrust direction corrected first, yaw blended in with its weight)
    for attitude ``q`` and setpoint ``qd`` (both FRD -> NED) into ``out`` (3).

    ``ap`` (7): ``MC_ROLL_P``, ``MC_PITCH_P``, ``MC_YAW_P``, ``MC_YAW_WEIGHT`` and the three rate
    limits ``MC_*RATE_MAX`` [rad/s].
    """
    yaw_w = min(max(ap[3], 0.0), 1.0)
    w, x, y, z = q[0], q[1], q[2], q[3]
    ax, ay, az = 2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)
    bx = 2 * (qd[1] * qd[3] + qd[0] * qd[2])
    by = 2 * (qd[2] * qd[3] - qd[0] * qd[1])
    bz = 1 - 2 * (qd[1] * qd[1] + qd[2] * qd[2])
    # shortest rotation taking the body z axis to the setpoint's (PX4 Quatf(a, b))
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    dt = ax * bx + ay * by + az * bz
    if dt < -1.0 + 1e-5:
        # opposite vectors: half a turn about an axis perpendicular to a
        if abs(ax) < abs(ay):
            px, py, pz = 1.0, 0.0, 0.0
        else:
            px, py, pz = 0.0, 1.0, 0.0
        r0, r1, r2, r3 = 0.0, ay * pz - az * py, az * px - ax * pz, ax * py - ay * px
    else:
        r0, r1, r2, r3 = dt + 1.0, cx, cy, cz
    n = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2 + r3 * r3)
    r0, r1, r2, r3 = r0 / n, r1 / n, r2 / n, r3 / n
    if abs(r1) > 1 - 1e-5 or abs(r2) > 1 - 1e-5:
        # roll or pitch of 180 deg: the reduced attitude is undefined, use the full one
        qd_red = np.array([qd[0], qd[1], qd[2], qd[3]])
    else:
        qd_red = _qmul(np.array([r0, r1, r2, r3]), np.array([w, x, y, z]))
    q_mix = _qmul(np.array([qd_red[0], -qd_red[1], -qd_red[2], -qd_red[3]]),
                  np.array([qd[0], qd[1], qd[2], qd[3]]))
    if q_mix[0] < 0:
        q_mix = -q_mix
    w0 = min(max(q_mix[0], -1.0), 1.0)
    w3 = min(max(q_mix[3], -1.0), 1.0)
    qd_full = _qmul(qd_red, np.array([math.cos(yaw_w * math.acos(w0)), 0.0, 0.0,
                                      math.sin(yaw_w * math.asin(w3))]))
    qe = _qmul(np.array([w, -x, -y, -z]), qd_full)
    if qe[0] < 0:
        qe = -qe
    r_0 = 2.0 * qe[1] * ap[0]
    r_1 = 2.0 * qe[2] * ap[1]
    r_2 = 2.0 * qe[3] * ap[2]
    if yawspeed_ff_rad_s != 0.0 and math.isfinite(yawspeed_ff_rad_s):
        # the world z axis in body coordinates (third row of R) carries the yaw feed-forward
        r_0 = r_0 + 2 * (x * z - w * y) * yawspeed_ff_rad_s
        r_1 = r_1 + 2 * (y * z + w * x) * yawspeed_ff_rad_s
        r_2 = r_2 + (1 - 2 * (x * x + y * y)) * yawspeed_ff_rad_s
    out[0] = min(max(r_0, -ap[4]), ap[4])
    out[1] = min(max(r_1, -ap[5]), ap[5])
    out[2] = min(max(r_2, -ap[6]), ap[6])
