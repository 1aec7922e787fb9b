"""Rigid-body quadrotor physics, pure: ``Physics(airframe).step(state, cmd, dt_s) -> state``.

World NED, body FRD, attitude ``q_wxyz`` rotating body vectors into the world (as PX4 reports it).
Model per step (semi-implicit Euler, fixed step, 1 kHz by default):

* motors: first-order lag of each rotor's thrust towards ``T_max * thrust_fraction(u_i)``, with
  different rise and fall time constants, ``u_i`` clipped to [0, 1] (per-motor thrust limits);
* forces: thrust along -z body, gravity, linear drag against the air-relative velocity (wind),
  an external acceleration (disturbance);
* moments: rotor geometry and reaction torque (``Airframe.effectiveness``), gyroscopic term
  ``-w x I w``, rotational drag, an external angular acceleration (disturbance);
* attitude: exact quaternion exponential of the body rate over the step (no Euler singularity);
* ground: the plane ``z_ned = 0``. The body cannot sink below it; while the thrust does not lift
  it, it rests there level (yaw kept), with zero velocity and rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from offboard_fxt.frames import quat_mul, quat_to_euler_zyx
from sitl_plant.airframe import Airframe

_ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PlantState:
    """True state of the vehicle (NED/FRD).

    Attributes
    ----------
    t_s : float
        Plant time [s].
    pos_ned_m : ndarray (3,)
        Position, local NED, origin on the ground at home [m].
    vel_ned_m_s : ndarray (3,)
        Velocity, NED [m/s].
    q_wxyz : ndarray (4,)
        Attitude, body FRD -> world NED, scalar first.
    omega_frd_rad_s : ndarray (3,)
        Body rate, FRD [rad/s].
    rotor_thrust_n : ndarray (n,)
        Thrust of each rotor [N].
    on_ground : bool
        True while the body rests on the ground.
    accel_ned_m_s2 : ndarray (3,)
        Acceleration over the last step [m/s^2] (kinematic, without gravity removed).
    """

    t_s: float = 0.0
    pos_ned_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    vel_ned_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    q_wxyz: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    omega_frd_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotor_thrust_n: np.ndarray = field(default_factory=lambda: np.zeros(4))
    on_ground: bool = True
    accel_ned_m_s2: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def euler_rad(self) -> tuple[float, float, float]:
        """ZYX Euler ``(roll, pitch, yaw)`` [rad] of the attitude (NED/FRD)."""
        return quat_to_euler_zyx(self.q_wxyz)


@dataclass(frozen=True)
class MotorCommand:
    """Normalised motor commands.

    Attributes
    ----------
    u : ndarray (n,)
        Command of each rotor in [0, 1] (values outside are clipped by the physics).
    """

    u: np.ndarray


@dataclass(frozen=True)
class ExternalInput:
    """Environment acting on the body during a step.

    Attributes
    ----------
    accel_ned_m_s2 : tuple of 3 floats
        External acceleration (force / mass), NED [m/s^2].
    ang_accel_frd_rad_s2 : tuple of 3 floats
        External angular acceleration, body FRD [rad/s^2].
    wind_ned_m_s : tuple of 3 floats
        Air velocity, NED [m/s] (acts through ``drag_lin_n_s_m``).
    """

    accel_ned_m_s2: tuple[float, float, float] = _ZERO3
    ang_accel_frd_rad_s2: tuple[float, float, float] = _ZERO3
    wind_ned_m_s: tuple[float, float, float] = _ZERO3


CALM = ExternalInput()
_ZERO_ACC = np.zeros(3)
_ZERO_ACC.setflags(write=False)


def _level_q(q: np.ndarray) -> np.ndarray:
    """Attitude with the same heading, roll and pitch zero."""
    w, x, y, z = q
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


class Physics:
    """Quadrotor rigid body of an :class:`Airframe` (see the module docstring for the model).

    Parameters
    ----------
    airframe : Airframe
        Body, rotors and motor model.
    """

    def __init__(self, airframe: Airframe) -> None:
        self.airframe = airframe
        self._b = airframe.effectiveness()
        self._torque_cols = [tuple(float(x) for x in col) for col in self._b[1:].T]
        self._inertia = tuple(airframe.inertia_kg_m2)
        self._drag_lin = tuple(airframe.drag_lin_n_s_m)
        self._drag_ang = tuple(airframe.drag_ang_n_m_s)
        self._dt_cache = None
        self._t_max = airframe.rotor_max_thrust_n
        self._f = airframe.thrust_model_factor
        self._m = airframe.mass_kg
        self._g = airframe.g_m_s2

    def initial_state(self, yaw_rad: float = 0.0, pos_ned_m=(0.0, 0.0, 0.0)) -> PlantState:
        """Vehicle at rest on the ground (or at ``pos_ned_m``), motors stopped."""
        q = np.array([math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)])
        pos = np.array(pos_ned_m, dtype=float)
        return PlantState(
            pos_ned_m=pos, q_wxyz=q, rotor_thrust_n=np.zeros(self.airframe.n_rotors),
            on_ground=bool(pos[2] >= 0.0),
        )

    def step(
        self, state: PlantState, cmd: MotorCommand, dt_s: float, ext: ExternalInput = CALM
    ) -> PlantState:
        """Advance the state by ``dt_s``.

        Parameters
        ----------
        state : PlantState
            State at the start of the step.
        cmd : MotorCommand
            Motor commands held over the step.
        dt_s : float
            Step [s] (1e-3 nominal; the motor lag is integrated exactly for any step).
        ext : ExternalInput
            Disturbance and wind over the step.

        Returns
        -------
        PlantState
        """
        # Scalar arithmetic on floats: at 1 kHz x speed 5 numpy's per-call overhead on 3-vectors
        # would dominate the step cost.
        af = self.airframe
        if state.on_ground and ext is CALM and not cmd.u.any() and not state.rotor_thrust_n.any():
            # Resting with motors stopped: nothing moves, only the clock advances.
            return PlantState(state.t_s + dt_s, state.pos_ned_m, state.vel_ned_m_s, state.q_wxyz,
                              state.omega_frd_rad_s, state.rotor_thrust_n, True, _ZERO_ACC)
        if dt_s != self._dt_cache:
            self._dt_cache = dt_s
            self._a_up = 1.0 - math.exp(-dt_s / af.motor_tau_up_s)
            self._a_dn = 1.0 - math.exp(-dt_s / af.motor_tau_down_s)
        a_up, a_dn = self._a_up, self._a_dn
        f, tmax = self._f, self._t_max
        thr = []
        u_in = cmd.u.tolist() if isinstance(cmd.u, np.ndarray) else list(cmd.u)
        for ui, ti in zip(u_in, state.rotor_thrust_n.tolist(), strict=True):
            ui = 0.0 if ui < 0.0 else (1.0 if ui > 1.0 else ui)
            tc = tmax * ((1.0 - f) * ui + f * ui * ui)
            thr.append(ti + (tc - ti) * (a_up if tc > ti else a_dn))
        total = sum(thr)
        mx = my = mz = 0.0
        for (bx, by, bz), ti in zip(self._torque_cols, thr, strict=True):
            mx += bx * ti
            my += by * ti
            mz += bz * ti

        q = state.q_wxyz
        qw, qx, qy, qz = q.tolist()
        # Third column of R (body z axis in NED): thrust acts along -z body.
        r02 = 2 * (qx * qz + qw * qy)
        r12 = 2 * (qy * qz - qw * qx)
        r22 = 1 - 2 * (qx * qx + qy * qy)
        vx, vy, vz = state.vel_ned_m_s.tolist()
        wx, wy, wz = state.omega_frd_rad_s.tolist()
        wnx, wny, wnz = ext.wind_ned_m_s
        ex, ey, ez = ext.accel_ned_m_s2
        m, g = self._m, self._g
        dlx, dly, dlz = self._drag_lin
        ax = -r02 * total / m - dlx * (vx - wnx) / m + ex
        ay = -r12 * total / m - dly * (vy - wny) / m + ey
        az = -r22 * total / m + g - dlz * (vz - wnz) / m + ez
        ixx, iyy, izz = self._inertia
        dax, day, daz = self._drag_ang
        eax, eay, eaz = ext.ang_accel_frd_rad_s2
        # Euler's equations: I dw = M - w x (I w) - drag.
        dwx = (mx - (wy * izz * wz - wz * iyy * wy) - dax * wx) / ixx + eax
        dwy = (my - (wz * ixx * wx - wx * izz * wz) - day * wy) / iyy + eay
        dwz = (mz - (wx * iyy * wy - wy * ixx * wx) - daz * wz) / izz + eaz

        wx, wy, wz = wx + dwx * dt_s, wy + dwy * dt_s, wz + dwz * dt_s
        nvx, nvy, nvz = vx + ax * dt_s, vy + ay * dt_s, vz + az * dt_s
        p0, p1, p2 = state.pos_ned_m.tolist()
        px, py, pz = p0 + nvx * dt_s, p1 + nvy * dt_s, p2 + nvz * dt_s
        # Exact rotation over the step for a rate held constant (body frame: right multiply).
        wn = math.sqrt(wx * wx + wy * wy + wz * wz)
        if wn > 1e-12:
            half = 0.5 * wn * dt_s
            sn = math.sin(half) / wn
            nw, nx, ny, nz = quat_mul((qw, qx, qy, qz), (math.cos(half), wx * sn, wy * sn, wz * sn)).tolist()
            # Renormalise in floats (hot path); w >= 0 as quat_normalize would give.
            k = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
            if nw < 0.0:
                k = -k
            q_new = np.array([nw * k, nx * k, ny * k, nz * k])
        else:
            q_new = state.q_wxyz

        on_ground = False
        if pz >= 0.0:
            pz = 0.0
            # The ground pushes back: the body rests while the thrust's vertical share cannot
            # lift it against gravity (and the vertical disturbance).
            on_ground = -r22 * total < m * (g + ez)
            if on_ground:
                nvx = nvy = nvz = 0.0
                wx = wy = wz = 0.0
                q_new = _level_q(q_new)
            elif nvz > 0.0:
                nvz = 0.0
        return PlantState(
            t_s=state.t_s + dt_s,
            pos_ned_m=np.array([px, py, pz]),
            vel_ned_m_s=np.array([nvx, nvy, nvz]),
            q_wxyz=q_new,
            omega_frd_rad_s=np.array([wx, wy, wz]),
            rotor_thrust_n=np.array(thr),
            on_ground=on_ground,
            accel_ned_m_s2=np.array([(nvx - vx) / dt_s, (nvy - vy) / dt_s, (nvz - vz) / dt_s]),
        )
