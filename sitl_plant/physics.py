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
* ground: a level plane under the landing gear (``Airframe.gear``), placed so that the centre
  of mass rests at ``z_ned = 0``. Each foot (and, once the body lies tipped over, each rotor
  hub) touching it is a spring-damper along the normal with stick-slip Coulomb friction
  (static until the point slides, kinetic while it slides), so the body stands on its feet,
  pivots about an edge when the rate loop's torque beats gravity's restoring moment, slides
  under a large horizontal thrust share and tips over past ``LandingGear.tip_angle_rad``.
  Nothing forces it level: the attitude on the ground follows the torques.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sitl_plant._kernels import (
    CONTACT,
    N_CONTACTS,
    N_X,
    contact_points,
    physics_constants,
    physics_step,
    resting_gear,
)
from sitl_plant.airframe import Airframe
from sitl_plant.rotations import quat_to_euler_zyx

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
        True while a foot (or another part) touches the ground.
    accel_ned_m_s2 : ndarray (3,)
        Acceleration over the last step [m/s^2] (kinematic, without gravity removed).
    gear_state : ndarray (8, 3) or None
        Ground contact state per contact point (friction anchor north, east [m], mode 0 off the
        ground / 1 gripping / 2 sliding); None: not in contact yet.
    """

    t_s: float = 0.0
    pos_ned_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    vel_ned_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    q_wxyz: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    omega_frd_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotor_thrust_n: np.ndarray = field(default_factory=lambda: np.zeros(4))
    on_ground: bool = True
    accel_ned_m_s2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gear_state: np.ndarray | None = None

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
        self._torque_cols = np.ascontiguousarray(self._b[1:].T)  # (n, 3) torque per newton
        self.contacts = contact_points(airframe)
        self._dt_cache = None
        self._pc = None

    def initial_state(self, yaw_rad: float = 0.0, pos_ned_m=(0.0, 0.0, 0.0)) -> PlantState:
        """Vehicle at rest standing on its feet (or at ``pos_ned_m``), motors stopped."""
        q = np.array([math.cos(yaw_rad / 2), 0.0, 0.0, math.sin(yaw_rad / 2)])
        pos = np.array(pos_ned_m, dtype=float)
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        feet = self.contacts.copy()
        feet[:, 0], feet[:, 1] = c * self.contacts[:, 0] - s * self.contacts[:, 1], s * self.contacts[:, 0] + c * self.contacts[:, 1]
        return PlantState(
            pos_ned_m=pos, q_wxyz=q, rotor_thrust_n=np.zeros(self.airframe.n_rotors),
            on_ground=bool(pos[2] >= 0.0), gear_state=resting_gear(feet, pos),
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
        if dt_s != self._dt_cache:
            self._dt_cache = dt_s
            self._pc = physics_constants(self.airframe, dt_s)
        x = pack_state(state)
        x_new = np.empty(N_X)
        acc = np.empty(3)
        e = np.array([*ext.accel_ned_m_s2, *ext.ang_accel_frd_rad_s2, *ext.wind_ned_m_s], dtype=float)
        u = np.ascontiguousarray(cmd.u, dtype=float)
        gear = np.zeros((N_CONTACTS, 3)) if state.gear_state is None else np.array(state.gear_state, dtype=float)
        flags = physics_step(x, bool(state.on_ground), u, dt_s, self._torque_cols, self._pc, e, x_new, acc,
                             self.contacts, gear)
        return unpack_state(state.t_s + dt_s, x_new, bool(flags & CONTACT), acc, gear)


def pack_state(state: PlantState) -> np.ndarray:
    """State vector of :mod:`sitl_plant._kernels` (17,) from a :class:`PlantState`."""
    return np.concatenate([state.pos_ned_m, state.vel_ned_m_s, state.q_wxyz, state.omega_frd_rad_s,
                           state.rotor_thrust_n]).astype(float)


def unpack_state(t_s: float, x: np.ndarray, on_ground: bool, acc: np.ndarray,
                 gear: np.ndarray | None = None) -> PlantState:
    """:class:`PlantState` from a state vector and the contact state (copies, so the arrays may
    be reused)."""
    return PlantState(t_s, x[0:3].copy(), x[3:6].copy(), x[6:10].copy(), x[10:13].copy(),
                      x[13:].copy(), bool(on_ground), acc.copy(), None if gear is None else gear.copy())
