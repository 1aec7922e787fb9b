"""Airframe data files (YAML) loaded into a validated, frozen :class:`Airframe`.

An airframe states the rigid body, the rotor geometry and the motor model. The maximum thrust is
not given directly: it follows from ``hover_thrust`` (PX4's ``MPC_THR_HOVER``), so the normalised
command that balances gravity is exactly the stated one, which is what PX4's thrust model assumes.

Optional sections model what a real autopilot adds to the rigid body (each validated here, each
error one line naming the file, the field and the value):

* ``rotor_max_thrust_n``: a cross-check of ``hover_thrust`` against a published per-rotor maximum;
* ``imu_noise``: gyro / accelerometer noise (armed and idle) and the gyro low-pass the rate loop
  sees it through (:class:`ImuNoise`);
* ``estimate``: the reporting model, what the autopilot's estimator reports instead of the truth
  (:class:`ReportingModel`);
* ``arming``: the delay between arming and the motors following the thrust, and the spool-up
  (:class:`ArmingModel`);
* ``autopilot_params``: values of the plant's parameter table (PX4 names, ``sitl_plant.params``)
  for this vehicle, e.g. its attitude and rate loop gains;
* ``landing_gear``: where the feet are, how hard they are and how they grip the ground
  (:class:`LandingGear`); the tip-over angle follows from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path

import numpy as np

from offboard_fxt.errors import ConfigError
from offboard_fxt.safeyaml import load as load_yaml
from offboard_fxt.safeyaml import read_text


@dataclass(frozen=True)
class Rotor:
    """One rotor.

    Attributes
    ----------
    x_m, y_m : float
        Position in the body FRD frame [m].
    spin : str
        ``"ccw"`` or ``"cw"`` seen from above; a CCW rotor pushes the body clockwise (+yaw FRD).
    """

    x_m: float
    y_m: float
    spin: str


_ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ImuNoise:
    """Gyro and accelerometer noise of the simulated IMU, and the gyro filter of the rate loop.

    Attributes
    ----------
    gyro_std_rad_s, accel_std_m_s2 : tuple of 3 floats
        White noise per IMU sample while the motors produce thrust, body FRD [rad/s], [m/s^2].
    gyro_std_idle_rad_s, accel_std_idle_m_s2 : tuple of 3 floats
        The same with the motors stopped.
    sample_hz : float
        IMU sample rate the standard deviations refer to [Hz]; the rate loop's own sampling
        keeps the same noise density (std scaled by ``sqrt(rate_hz / sample_hz)``).
    gyro_cutoff_hz : float
        Second-order Butterworth low-pass on the gyro before the rate controller [Hz]
        (PX4 ``IMU_GYRO_CUTOFF``); 0 leaves the gyro unfiltered.
    """

    gyro_std_rad_s: tuple[float, float, float] = _ZERO3
    accel_std_m_s2: tuple[float, float, float] = _ZERO3
    gyro_std_idle_rad_s: tuple[float, float, float] = _ZERO3
    accel_std_idle_m_s2: tuple[float, float, float] = _ZERO3
    sample_hz: float = 250.0
    gyro_cutoff_hz: float = 40.0


@dataclass(frozen=True)
class ReportingModel:
    """What the autopilot reports (its estimate) instead of the true state.

    Reported position ``p(t - delay) + wander(t) + e_p(t) + n_p + g_p(t)``, velocity ``v(t -
    delay) + bias(t) + e_v(t) + n_v + g_v(t)``, attitude ``q(t - delay)`` turned by a small
    random rotation ``n_att``; the estimate is refreshed ``rate_hz`` times a second and held in
    between. ``n_*`` are white per refresh; ``bias`` is a first-order Gauss-Markov process,
    ``wander`` one smoothed by a first-order low-pass of ``pos_wander_smooth_s``; they are
    independent (so the reported velocity is not the reported position's rate), and hold their
    values while the vehicle stands armed on the ground (there the ground drift ``g_p, g_v``
    stands for the estimator).

    ``(e_p, e_v)`` is the inertial error in flight: an estimator that integrates its
    accelerometer carries the accelerometer's white noise (``inertial_noise_std_m_s2`` per
    refresh, body FRD, while the vehicle is off the ground) into its velocity and, integrated
    once more, its position, and its position fix pulls both back with a second-order correction
    of natural frequency ``inertial_fusion_hz`` (damping 1/sqrt(2)): ``e_p' = e_v``,
    ``e_v' = a_n - 2 zeta w e_v - w^2 e_p``. Above that frequency the velocity error is the
    accelerometer noise's random walk (amplitude spectrum ``sqrt(2 S) / (2 pi f)``,
    ``S = std^2 / rate_hz``) and the position error its integral, and the two are consistent
    (``e_v`` is the rate of ``e_p``).

    ``g_v``, ``g_p`` is the ground drift: while the vehicle stands on the ground armed, the
    velocity error ``g_v`` is a Gauss-Markov process started at zero at arming (stationary
    std ``ground_vel_drift_std_m_s``, time constant ``ground_vel_drift_tau_s``) and the
    position follows its integral, pulled back with ``ground_pos_tau_s``
    (``dg_p = (g_v - g_p / tau) dt``): an estimator that no longer holds a vehicle at rest once
    its motors spin. Off the ground both decay, per axis, with ``ground_drift_release_tau_s``
    and no new drift enters.

    On the ground the velocity error has a second part, tied to the attitude: it follows, with
    time constant ``ground_tilt_vel_tau_s``, ``-ground_tilt_vel_m_s`` times the horizontal part
    of the body's thrust axis (the sine of the tilt, towards the side the vehicle leans), and
    its integral enters the position like ``g_v``'s. EKF2 on PX4 SIH does this when the vehicle
    is tilted on the ground (SIH holds the position and lets the attitude follow the torques):
    its velocity read 0.30-0.34 m/s per unit sine of tilt *against* the lean in the real
    take-offs, so a loop that leans to chase its estimate sees the estimate run away from it.

    Attributes
    ----------
    delay_s : float
        Estimator and telemetry delay of position, velocity and attitude [s].
    rate_hz : float
        Estimate refresh rate [Hz].
    vel_noise_std_m_s, pos_noise_std_m : tuple of 3 floats
        White noise per refresh, NED [m/s], [m].
    pos_wander_std_m : tuple of 3 floats
        Stationary standard deviation of the position wander, NED [m].
    pos_wander_tau_s : float
        Correlation time of the wander [s].
    vel_bias_std_m_s : tuple of 3 floats
        Stationary standard deviation of the velocity bias, NED [m/s].
    vel_bias_tau_s : float
        Correlation time of the velocity bias [s].
    att_noise_std_rad : tuple of 3 floats
        White attitude noise per refresh, small rotation about body FRD axes [rad].
    pos_wander_smooth_s : float
        Time constant of the low-pass that smooths the wander [s].
    inertial_noise_std_m_s2 : tuple of 3 floats
        White acceleration error per refresh, body FRD [m/s^2], integrated into the velocity and
        position errors ``e_v``, ``e_p`` in flight (0: no inertial error).
    inertial_fusion_hz : float
        Natural frequency of the correction that bounds the inertial error [Hz].
    ground_vel_drift_std_m_s : tuple of 3 floats
        Stationary standard deviation of the ground drift's velocity error, NED [m/s].
    ground_vel_drift_tau_s : float
        Its time constant [s].
    ground_pos_tau_s : float
        Time constant that pulls the ground drift's position error back [s].
    ground_drift_release_tau_s : tuple of 3 floats
        Decay of both once the vehicle is off the ground, per axis, NED [s] (a single number is
        taken for all three).
    ground_tilt_vel_m_s : float
        Velocity error per unit sine of tilt on the ground, against the lean [m/s] (0: none).
    ground_tilt_vel_tau_s : float
        Time constant with which that error follows the tilt [s].
    """

    delay_s: float = 0.0
    rate_hz: float = 250.0
    vel_noise_std_m_s: tuple[float, float, float] = _ZERO3
    pos_noise_std_m: tuple[float, float, float] = _ZERO3
    pos_wander_std_m: tuple[float, float, float] = _ZERO3
    pos_wander_tau_s: float = 30.0
    vel_bias_std_m_s: tuple[float, float, float] = _ZERO3
    vel_bias_tau_s: float = 5.0
    att_noise_std_rad: tuple[float, float, float] = _ZERO3
    pos_wander_smooth_s: float = 2.0
    inertial_noise_std_m_s2: tuple[float, float, float] = _ZERO3
    inertial_fusion_hz: float = 0.1
    ground_vel_drift_std_m_s: tuple[float, float, float] = _ZERO3
    ground_vel_drift_tau_s: float = 4.0
    ground_pos_tau_s: float = 1.0
    ground_drift_release_tau_s: tuple[float, float, float] = (0.6, 0.6, 0.6)
    ground_tilt_vel_m_s: float = 0.0
    ground_tilt_vel_tau_s: float = 0.1

    @property
    def is_truth(self) -> bool:
        """True when the model reports the truth unchanged."""
        return self.delay_s == 0.0 and not any(
            any(v) for v in (self.vel_noise_std_m_s, self.pos_noise_std_m, self.pos_wander_std_m,
                             self.vel_bias_std_m_s, self.att_noise_std_rad,
                             self.inertial_noise_std_m_s2, self.ground_vel_drift_std_m_s)
        )

    def noise_figures(self) -> tuple[np.ndarray, np.ndarray]:
        """Velocity [m/s] and position [m] noise per NED axis as a log shows them: the residual
        std after a 1 s local order-2 fit of 30 Hz samples
        (:func:`sitl_plant.estimate.fit_residual_std`)."""
        from sitl_plant.estimate import fit_residual_std

        return fit_residual_std(self)

    @property
    def velocity_noise_m_s(self) -> float:
        """Largest per-axis velocity noise of :meth:`noise_figures` [m/s] (what ``offboard-fxt
        identify`` measures and a vehicle file's ``velocity_noise_m_s`` states)."""
        return float(np.max(self.noise_figures()[0]))

    @property
    def position_noise_m(self) -> float:
        """Largest per-axis position noise of :meth:`noise_figures` [m]."""
        return float(np.max(self.noise_figures()[1]))

    def scaled_by(self, factor: float) -> ReportingModel:
        """A copy with every noise, wander, bias and drift amplitude multiplied by ``factor``
        (time constants, delay and rate unchanged)."""
        k = float(factor)
        return replace(self, **{name: tuple(k * x for x in getattr(self, name)) for name in _NOISE_TERMS})

    def scaled(self, noise: float | None = None, delay_s: float | None = None) -> ReportingModel:
        """A copy with the noise terms scaled so the velocity noise (:attr:`velocity_noise_m_s`)
        is ``noise`` [m/s] (the other terms keep their ratio to it; see
        :data:`DEFAULT_NOISE_SHAPE` when this model has none) and/or the delay replaced by
        ``delay_s`` [s]."""
        m = self
        if noise is not None:
            base = self if self.velocity_noise_m_s > 0.0 else DEFAULT_NOISE_SHAPE
            shaped = base.scaled_by(noise / base.velocity_noise_m_s)
            keep = ("pos_wander_tau_s", "vel_bias_tau_s", "pos_wander_smooth_s", "inertial_fusion_hz")
            m = replace(m, **{n: getattr(shaped, n) for n in _NOISE_TERMS + keep})
        if delay_s is not None:
            m = replace(m, delay_s=delay_s)
        return m


_NOISE_TERMS = ("vel_noise_std_m_s", "pos_noise_std_m", "pos_wander_std_m", "vel_bias_std_m_s",
                "att_noise_std_rad", "inertial_noise_std_m_s2", "ground_vel_drift_std_m_s")
"""The amplitude fields of :class:`ReportingModel` (what :meth:`ReportingModel.scaled_by` scales)."""

TRUTH = ReportingModel()
"""The reporting model of an airframe without an ``estimate`` section: the truth, at once."""

DEFAULT_NOISE_SHAPE = ReportingModel(
    vel_noise_std_m_s=(0.021, 0.021, 0.021), pos_noise_std_m=(0.002, 0.002, 0.003),
    pos_wander_std_m=(0.25, 0.25, 0.25), pos_wander_tau_s=30.0,
    vel_bias_std_m_s=(0.03, 0.03, 0.03), vel_bias_tau_s=5.0, att_noise_std_rad=(0.002, 0.002, 0.004),
)
"""Shape of the noise terms that ``--estimate-noise`` scales when the airframe has none: the
ratios of ``sih_quadx.yaml``'s estimate section (PX4 v1.16 SIH, measured; ``sih_quadx_ekf2.yaml``
has EKF2's fitted error instead)."""

SIH_WHITE_NOISE = ReportingModel(
    delay_s=0.014, rate_hz=250.0, vel_noise_std_m_s=(0.021, 0.021, 0.021),
    pos_noise_std_m=(0.002, 0.002, 0.003), att_noise_std_rad=(0.002, 0.002, 0.004),
    ground_vel_drift_std_m_s=(0.105, 0.105, 0.090), ground_vel_drift_tau_s=4.0, ground_pos_tau_s=2.7,
    ground_drift_release_tau_s=(4.8, 4.8, 0.64),
)
"""PX4 SIH's estimate as white noise with the same 1 s fit figures (0.021 m/s, 2-3 mm) and
``sih_quadx.yaml``'s ground drift, without the inertial error's spectrum, wander or bias: the
reporting model of studies that vary a white estimate noise (``scaled_by(noise / 0.021)``) and
what the batched :class:`~sitl_plant.batch.Fleet` reproduces."""

REPORT_DELAY_MAX_S = 0.5
"""Largest estimate delay [s]; the plant keeps this much of its truth history."""

ESTIMATE_NOISE_MAX_M_S = 10.0
"""Largest reported velocity noise std of an estimate section or ``--estimate-noise`` [m/s]."""


@dataclass(frozen=True)
class ArmingModel:
    """Arming to thrust: after arming the motors ignore the thrust command for ``delay_s`` and
    then for the spool-up ``spool_up_s``, and follow it from then on. This is ArduCopter's
    behaviour as its own log shows it (mavlink.md 8.2: armed 43.05 s, motor interlock 45.05 s,
    "not landed" 45.55 s): a 2 s arming delay with the interlock off, then ``MOT_SPOOL_TIME``
    0.5 s, with the throttle at zero until the spool-up ends whatever is commanded. PX4 has
    neither in offboard (its log: thrust followed within 0.1 s of arming).

    Attributes
    ----------
    delay_s : float
        Arming delay (motor interlock off) [s].
    spool_up_s : float
        Spool-up after the delay, no thrust either [s].
    """

    delay_s: float = 0.0
    spool_up_s: float = 0.0


GZ_X500_GEAR_M = (0.125, 0.132, 0.227)
"""Feet of PX4's Gazebo x500 (PX4-gazebo-models ``x500_base/model.sdf``: two skids 0.25 m long
at y = +-0.132 m, their lower edge 0.2195 + 0.0075 m below the body origin), body FRD [m]."""
GZ_X500_ARM_M = 0.174
"""Rotor offset along body x and y of that model (``rotor_*`` poses at +-0.174 m) [m]."""


@dataclass(frozen=True)
class LandingGear:
    """Four feet at ``(+-foot_x_m, +-foot_y_m, foot_z_m)`` in body FRD, each a spring-damper
    against the ground with Coulomb friction (static, then kinetic once it slides).

    The legs' stiffness follows from ``deflection_m``: each foot carries a quarter of the weight
    at that compression, with critical damping. The body tips over an edge once the centre of
    mass passes over it: :attr:`tip_angle_rad`.

    Attributes
    ----------
    foot_x_m, foot_y_m : float
        Half the distance between the feet along body x and y [m] (> 0).
    foot_z_m : float
        How far below the centre of mass the feet are, along body z [m] (> 0).
    friction_static, friction_kinetic : float
        Coulomb friction coefficients of a foot on the ground; the kinetic one applies while
        the foot slides and is at most the static one [-].
    deflection_m : float
        Static compression of the legs under the vehicle's weight [m].
    model : str
        ``"legs"`` (the feet above) or ``"sih"``: PX4 SIH's own ground, which has no feet: at
        or below the ground plane with the forces pushing down it cancels them all, so the
        position holds while the attitude follows the torques freely, and nothing tips over
        (a vehicle on it stands at 35 deg of tilt, as the real SIH log did).
    """

    foot_x_m: float = GZ_X500_GEAR_M[0]
    foot_y_m: float = GZ_X500_GEAR_M[1]
    foot_z_m: float = GZ_X500_GEAR_M[2]
    friction_static: float = 0.6
    friction_kinetic: float = 0.45
    deflection_m: float = 0.002
    model: str = "legs"

    @property
    def tip_angle_rad(self) -> float:
        """Tilt at which the centre of mass stands over the nearest edge of the feet [rad]:
        ``atan(min(foot_x_m, foot_y_m) / foot_z_m)``; tilted further on its feet, gravity no
        longer brings the body back."""
        return math.atan(min(self.foot_x_m, self.foot_y_m) / self.foot_z_m)

    def scaled(self, factor: float) -> LandingGear:
        """The same gear with every length multiplied by ``factor`` (friction unchanged)."""
        return replace(self, foot_x_m=self.foot_x_m * factor, foot_y_m=self.foot_y_m * factor,
                       foot_z_m=self.foot_z_m * factor, deflection_m=self.deflection_m * factor)


def gear_like_x500(rotors) -> LandingGear:
    """Landing gear in the proportions of PX4's Gazebo x500 (:data:`GZ_X500_GEAR_M` against its
    rotor offset :data:`GZ_X500_ARM_M`), scaled to the mean rotor offset of ``rotors``: the gear
    of an airframe file without a ``landing_gear`` section."""
    arm = sum(max(abs(r.x_m), abs(r.y_m)) for r in rotors) / len(rotors)
    return LandingGear().scaled(arm / GZ_X500_ARM_M)


@dataclass(frozen=True)
class Airframe:
    """A multirotor airframe (body FRD, world NED).

    Attributes
    ----------
    name : str
        Airframe name.
    mass_kg : float
        Mass [kg].
    g_m_s2 : float
        Gravity [m/s^2].
    inertia_kg_m2 : tuple of 3 floats
        Principal inertia ``(Ixx, Iyy, Izz)`` [kg m^2].
    hover_thrust : float
        Normalised command ``u`` in (0, 1) whose thrust balances ``m g`` [-].
    thrust_model_factor : float
        ``f`` in ``T(u) = T_max ((1 - f) u + f u^2)`` (PX4 ``THR_MDL_FAC``); 0 is linear [-].
    motor_tau_up_s, motor_tau_down_s : float
        First-order motor time constants, thrust rising / falling [s].
    yaw_moment_m : float
        Reaction torque per newton of rotor thrust [N m / N].
    drag_lin_n_s_m : tuple of 3 floats
        Linear drag against the air-relative velocity, world axes [N s/m].
    drag_ang_n_m_s : tuple of 3 floats
        Linear rotational drag, body axes [N m s/rad].
    rotors : tuple of Rotor
        Rotor geometry.
    imu_noise : ImuNoise or None
        IMU noise and gyro filter; None: the rate loop sees the true body rate.
    estimate : ReportingModel
        What the autopilot reports (:data:`TRUTH` when the file has no ``estimate`` section).
    arming : ArmingModel
        Arming delay and spool-up (none by default).
    autopilot_params : tuple of (str, float)
        Parameter values for this vehicle (PX4 names of ``sitl_plant.params``).
    landing_gear : LandingGear or None
        Feet and ground friction (None: :func:`gear_like_x500` of the rotors, see
        :attr:`gear`).
    source : str
        File the airframe was read from.
    """

    name: str
    mass_kg: float
    g_m_s2: float
    inertia_kg_m2: tuple[float, float, float]
    hover_thrust: float
    thrust_model_factor: float
    motor_tau_up_s: float
    motor_tau_down_s: float
    yaw_moment_m: float
    drag_lin_n_s_m: tuple[float, float, float]
    drag_ang_n_m_s: tuple[float, float, float]
    rotors: tuple[Rotor, ...]
    imu_noise: ImuNoise | None = None
    estimate: ReportingModel = TRUTH
    arming: ArmingModel = ArmingModel()
    autopilot_params: tuple[tuple[str, float], ...] = ()
    landing_gear: LandingGear | None = None
    source: str = "<built-in>"

    @property
    def gear(self) -> LandingGear:
        """The landing gear the physics uses: the file's, else :func:`gear_like_x500`."""
        return self.landing_gear if self.landing_gear is not None else gear_like_x500(self.rotors)

    @property
    def n_rotors(self) -> int:
        """Number of rotors."""
        return len(self.rotors)

    def thrust_fraction(self, u: float) -> float:
        """Fraction of the maximum thrust produced by a normalised command ``u`` in [0, 1]."""
        f = self.thrust_model_factor
        return (1.0 - f) * u + f * u * u

    @property
    def rotor_max_thrust_n(self) -> float:
        """Maximum thrust of one rotor [N], such that ``hover_thrust`` balances gravity."""
        return self.mass_kg * self.g_m_s2 / (self.n_rotors * self.thrust_fraction(self.hover_thrust))

    @property
    def max_thrust_n(self) -> float:
        """Maximum total thrust [N]."""
        return self.rotor_max_thrust_n * self.n_rotors

    def effectiveness(self) -> np.ndarray:
        """Control effectiveness ``B`` (4 x n): ``[T, Mx, My, Mz] = B @ thrust_per_rotor_n``.

        Rows: total thrust along -z body [N] and body FRD torques [N m]. A rotor at ``(x, y)``
        pushing along -z gives ``r x F = (-y T, x T, 0)``.
        """
        cols = []
        for r in self.rotors:
            s = 1.0 if r.spin == "ccw" else -1.0
            cols.append([1.0, -r.y_m, r.x_m, s * self.yaw_moment_m])
        return np.array(cols).T


_FIELDS_POS = ("mass_kg", "g_m_s2", "motor_tau_up_s", "motor_tau_down_s")


def _num(file: str, where: str, value, *, lo=None, hi=None, lo_open=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(file, where, f"expected a finite number, got {value!r}")
    v = float(value)
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ConfigError(file, where, f"must be {'>' if lo_open else '>='} {lo}, got {v!r}")
    if hi is not None and v > hi:
        raise ConfigError(file, where, f"must be <= {hi}, got {v!r}")
    return v


def _vec(file: str, where: str, value, *, lo=0.0, lo_open=False) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ConfigError(file, where, f"expected a list of 3 numbers, got {value!r}")
    return tuple(_num(file, f"{where}[{i}]", v, lo=lo, lo_open=lo_open) for i, v in enumerate(value))


def parse_airframe(data, file: str) -> Airframe:
    """Validate a decoded YAML mapping and build an :class:`Airframe`.

    Parameters
    ----------
    data : dict
        Decoded YAML.
    file : str
        File name used in error messages.

    Raises
    ------
    ConfigError
        Naming the file, the field and the bad value.
    """
    if not isinstance(data, dict):
        raise ConfigError(file, "", f"expected a mapping of airframe fields, got {type(data).__name__}")
    known = {
        "name", "mass_kg", "g_m_s2", "inertia_kg_m2", "hover_thrust", "thrust_model_factor",
        "motor_tau_up_s", "motor_tau_down_s", "yaw_moment_m", "drag_lin_n_s_m", "drag_ang_n_m_s",
        "rotors", "rotor_max_thrust_n", "imu_noise", "estimate", "arming", "autopilot_params",
        "landing_gear",
    }
    for key in data:
        if key not in known:
            raise ConfigError(file, str(key), f"unknown field (expected one of {', '.join(sorted(known))})")
    for key in ("mass_kg", "inertia_kg_m2", "hover_thrust", "rotors"):
        if key not in data:
            raise ConfigError(file, key, "required field is missing")
    vals = {}
    for key in _FIELDS_POS:
        default = {"g_m_s2": 9.81, "motor_tau_up_s": 0.0125, "motor_tau_down_s": 0.025}.get(key)
        raw = data.get(key, default)
        vals[key] = _num(file, key, raw, lo=0.0, lo_open=True)
    vals["hover_thrust"] = _num(file, "hover_thrust", data["hover_thrust"], lo=0.05, hi=0.95)
    vals["thrust_model_factor"] = _num(
        file, "thrust_model_factor", data.get("thrust_model_factor", 0.0), lo=0.0, hi=1.0
    )
    vals["yaw_moment_m"] = _num(file, "yaw_moment_m", data.get("yaw_moment_m", 0.016), lo=0.0, lo_open=True)
    vals["inertia_kg_m2"] = _vec(file, "inertia_kg_m2", data["inertia_kg_m2"], lo_open=True)
    vals["drag_lin_n_s_m"] = _vec(file, "drag_lin_n_s_m", data.get("drag_lin_n_s_m", [0, 0, 0]))
    vals["drag_ang_n_m_s"] = _vec(file, "drag_ang_n_m_s", data.get("drag_ang_n_m_s", [0, 0, 0]))
    rotors_raw = data["rotors"]
    if not isinstance(rotors_raw, list) or len(rotors_raw) != 4:
        raise ConfigError(file, "rotors", f"expected a list of 4 rotors (quadrotor), got {rotors_raw!r}")
    rotors = []
    for i, r in enumerate(rotors_raw):
        where = f"rotors[{i}]"
        if not isinstance(r, dict) or set(r) != {"x_m", "y_m", "spin"}:
            raise ConfigError(file, where, f"expected {{x_m, y_m, spin}}, got {r!r}")
        spin = r["spin"]
        if spin not in ("cw", "ccw"):
            raise ConfigError(file, f"{where}.spin", f"expected 'cw' or 'ccw', got {spin!r}")
        xy = (_num(file, f"{where}.x_m", r["x_m"]), _num(file, f"{where}.y_m", r["y_m"]))
        for axis, v in zip(("x_m", "y_m"), xy, strict=True):
            if abs(v) > ROTOR_ARM_MAX_M:
                raise ConfigError(file, f"{where}.{axis}",
                                  f"must be within +-{ROTOR_ARM_MAX_M:g} m of the centre, got {v!r}")
        rotors.append(Rotor(xy[0], xy[1], spin))
    name = data.get("name", Path(file).stem)
    if not isinstance(name, str) or not name:
        raise ConfigError(file, "name", f"expected a non-empty string, got {name!r}")
    if "imu_noise" in data:
        vals["imu_noise"] = _section(file, "imu_noise", data["imu_noise"], ImuNoise, _IMU_LIMITS)
    if "estimate" in data:
        vals["estimate"] = _section(file, "estimate", data["estimate"], ReportingModel, _ESTIMATE_LIMITS)
    if "arming" in data:
        vals["arming"] = _section(file, "arming", data["arming"], ArmingModel, _ARMING_LIMITS)
    if "autopilot_params" in data:
        vals["autopilot_params"] = _autopilot_params(file, data["autopilot_params"])
    if "landing_gear" in data:
        gear = _section(file, "landing_gear", data["landing_gear"], LandingGear, _GEAR_LIMITS)
        if gear.friction_kinetic > gear.friction_static:
            raise ConfigError(file, "landing_gear.friction_kinetic",
                              f"must be <= friction_static {gear.friction_static!r}, got {gear.friction_kinetic!r}")
        vals["landing_gear"] = gear
    af = Airframe(name=name, rotors=tuple(rotors), source=file, **vals)
    if "rotor_max_thrust_n" in data:
        t_max = _num(file, "rotor_max_thrust_n", data["rotor_max_thrust_n"], lo=0.0, lo_open=True)
        if abs(af.rotor_max_thrust_n - t_max) > 0.005 * t_max:
            raise ConfigError(
                file, "rotor_max_thrust_n",
                f"{t_max!r} N disagrees with hover_thrust {af.hover_thrust!r}, which gives "
                f"{af.rotor_max_thrust_n:.4g} N per rotor (m g / (n thrust_fraction(hover)))",
            )
    b = af.effectiveness()
    if np.linalg.matrix_rank(b) < 4:
        raise ConfigError(file, "rotors", "rotor geometry cannot produce independent roll, pitch and yaw torques")
    return af


# Per section: field -> (lower bound, lower bound open, upper bound); vectors are bounded per element.
_IMU_LIMITS = {
    "gyro_std_rad_s": (0.0, False, 10.0), "accel_std_m_s2": (0.0, False, 50.0),
    "gyro_std_idle_rad_s": (0.0, False, 10.0), "accel_std_idle_m_s2": (0.0, False, 50.0),
    "sample_hz": (0.0, True, 100000.0), "gyro_cutoff_hz": (0.0, False, 1000.0),
}
_ESTIMATE_LIMITS = {
    "delay_s": (0.0, False, REPORT_DELAY_MAX_S), "rate_hz": (1.0, False, 10000.0),
    "vel_noise_std_m_s": (0.0, False, ESTIMATE_NOISE_MAX_M_S), "pos_noise_std_m": (0.0, False, 10.0),
    "pos_wander_std_m": (0.0, False, 100.0), "pos_wander_tau_s": (0.0, True, 1e6),
    "vel_bias_std_m_s": (0.0, False, 10.0), "vel_bias_tau_s": (0.0, True, 1e6),
    "att_noise_std_rad": (0.0, False, 0.5), "pos_wander_smooth_s": (0.0, True, 1e3),
    "inertial_noise_std_m_s2": (0.0, False, 50.0), "inertial_fusion_hz": (0.001, False, 10.0),
    "ground_vel_drift_std_m_s": (0.0, False, 10.0), "ground_vel_drift_tau_s": (0.0, True, 1e6),
    "ground_pos_tau_s": (0.0, True, 1e6), "ground_drift_release_tau_s": (0.0, True, 1e6),
    "ground_tilt_vel_m_s": (0.0, False, 10.0), "ground_tilt_vel_tau_s": (0.0, True, 1e6),
}
_SCALAR_FOR_ALL = {"ground_drift_release_tau_s"}
"""Vector fields a single number may give for all three axes."""
_ARMING_LIMITS = {"delay_s": (0.0, False, 60.0), "spool_up_s": (0.0, False, 60.0)}
_CHOICES = {"model": ("legs", "sih")}
"""Text fields of a section and their values."""
_GEAR_LIMITS = {
    "foot_x_m": (0.0, True, 10.0), "foot_y_m": (0.0, True, 10.0), "foot_z_m": (0.0, True, 10.0),
    "friction_static": (0.0, False, 5.0), "friction_kinetic": (0.0, False, 5.0),
    "deflection_m": (0.0, True, 0.05), "model": (None, None, None),
}


def _section(file: str, name: str, raw, cls, limits: dict):
    """Validate an optional mapping section into the frozen dataclass ``cls``."""
    if not isinstance(raw, dict):
        raise ConfigError(file, name, f"expected a mapping of {', '.join(limits)}, got {raw!r}")
    names = [f.name for f in fields(cls)]
    out = {}
    for key, value in raw.items():
        if key not in limits:
            raise ConfigError(file, f"{name}.{key}", f"unknown field (expected one of {', '.join(names)})")
        lo, lo_open, hi = limits[key]
        where = f"{name}.{key}"
        if key in _CHOICES:
            if value not in _CHOICES[key]:
                raise ConfigError(file, where, f"must be one of {', '.join(_CHOICES[key])}, got {value!r}")
            out[key] = value
        elif isinstance(getattr(cls(), key), tuple):
            if key in _SCALAR_FOR_ALL and isinstance(value, (int, float)) and not isinstance(value, bool):
                value = [value] * 3
            v = _vec(file, where, value, lo=lo, lo_open=lo_open)
            for i, x in enumerate(v):
                if x > hi:
                    raise ConfigError(file, f"{where}[{i}]", f"must be <= {hi:g}, got {x!r}")
            out[key] = v
        else:
            out[key] = _num(file, where, value, lo=lo, lo_open=lo_open, hi=hi)
    return cls(**out)


def _autopilot_params(file: str, raw) -> tuple[tuple[str, float], ...]:
    from sitl_plant.params import ARDUPILOT_DEFAULTS, PX4_DEFAULTS

    known = {n for n, _, _ in PX4_DEFAULTS + ARDUPILOT_DEFAULTS}
    if not isinstance(raw, dict):
        raise ConfigError(file, "autopilot_params", f"expected a mapping NAME: value, got {raw!r}")
    out = []
    for key, value in raw.items():
        if key not in known:
            raise ConfigError(file, f"autopilot_params.{key}",
                              "unknown parameter (see sitl_plant/params.py for the names the plant has)")
        if key == "MPC_THR_HOVER":
            raise ConfigError(file, "autopilot_params.MPC_THR_HOVER", "set hover_thrust instead")
        out.append((str(key), _num(file, f"autopilot_params.{key}", value)))
    return tuple(out)


ROTOR_ARM_MAX_M = 10.0
"""Largest rotor offset from the centre along body x or y [m]; far beyond any multirotor, and it
keeps the mixer's normalisation well conditioned (an offset of ~1e5 m makes it divide by zero)."""


def bundled_airframes() -> list[str]:
    """Names of the airframes shipped in ``sitl_plant/airframes``."""
    d = resources.files("sitl_plant") / "airframes"
    return sorted(f.name[:-5] for f in d.iterdir() if f.name.endswith(".yaml"))


def load_airframe(path: str | Path | None = None) -> Airframe:
    """Load an airframe file; ``None`` or a bare name (``"x500"``) loads a bundled one, and
    ``family:KEY=VALUE,...`` builds a member of the generated family (:mod:`sitl_plant.family`).

    Parameters
    ----------
    path : str or Path or None
        YAML file, the name of a file in ``sitl_plant/airframes``, or a ``family:`` text.

    Raises
    ------
    ConfigError
        If the file is missing, is not YAML or has a bad field.
    """
    if path is None:
        path = "x500"
    if isinstance(path, str) and path.startswith("family:"):
        from sitl_plant.family import parse_family

        return parse_family(path)
    p = Path(path)
    if not p.suffix and not p.exists():
        bundled = resources.files("sitl_plant") / "airframes" / f"{p.name}.yaml"
        if not bundled.is_file():
            raise ConfigError(str(path), "", "no such airframe file or bundled airframe name (bundled: "
                              f"{', '.join(bundled_airframes())}, or family:KEY=VALUE,...)")
        text, file = bundled.read_text(), f"{p.name}.yaml"
    else:
        # bounded: size, UTF-8 and alias expansion are checked before the content is looked at
        text, file = read_text(str(p), "airframe"), str(p)
    return parse_airframe(load_yaml(text, file), file)
