"""In-process vehicle: physics + PX4-like inner loop + disturbance, no sockets, no clock.

``SimVehicle`` is what the MAVLink server flies, and what an in-process simulation can fly
directly ("the same mission without MAVLink")::

    from sitl_plant.vehicle import SimVehicle
    v = SimVehicle("x500", disturbance="case1", seed=1)
    v.arm()
    v.set_attitude_target(q_ned_frd_wxyz, thrust_norm=0.6)
    v.step(0.02)                      # advances 20 physics steps of 1 ms
    v.state.pos_ned_m                 # true state, NED/FRD
    v.reported.pos_ned_m              # what the autopilot reports (the airframe's estimate)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from offboard_fxt.errors import UserError
from sitl_plant._kernels import (
    CONTACT,
    TIPPED,
    contact_points,
    period_records,
    physics_constants,
    run_period,
)
from sitl_plant.airframe import Airframe, ReportingModel, load_airframe
from sitl_plant.autopilot import AttitudeControl, Mixer, RateControl
from sitl_plant.detectors import CrashReaction, LandDetector
from sitl_plant.estimate import Estimator
from sitl_plant.params import PX4_DEFAULTS, ParamStore
from sitl_plant.physics import CALM, ExternalInput, Physics, PlantState, pack_state, unpack_state
from sitl_plant.rotations import enu_to_ned, flu_to_frd, quat_normalize

_LEVELISH = math.sin(math.radians(30.0) / 2) ** 2
"""``qx^2 + qy^2`` of a 30 deg tilt: below it no roll or pitch reaches PX4's 60 deg failure limit."""


@dataclass(frozen=True)
class DisturbanceSpec:
    """Parsed ``--disturbance`` value.

    Attributes
    ----------
    kind : str
        ``"none"``, ``"case1"``, ``"case2"`` or ``"wind"``.
    wind_ned_m_s : tuple of 3 floats
        Mean wind (air velocity), NED [m/s] (``wind`` only).
    gust_std_m_s : float
        Standard deviation of the gusts per axis [m/s] (``wind`` only).
    """

    kind: str = "none"
    wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_std_m_s: float = 0.0


WIND_MAX_M_S = 50.0
"""Largest mean wind per axis of ``--disturbance wind:N,E,D`` [m/s] (a category-3 hurricane; a
quadrotor's drag model means nothing far beyond it)."""

GUST_STD_MAX_M_S = 20.0
"""Largest gust standard deviation of ``--disturbance wind:...,GUST_STD`` [m/s]."""


def parse_disturbance(text: str) -> DisturbanceSpec:
    """Parse ``none``, ``case1``, ``case2`` or ``wind:N,E,D[,GUST_STD]`` (m/s, NED).

    Raises
    ------
    UserError
        On any other text.
    """
    t = (text or "none").strip().lower()
    if t in ("none", "0", ""):
        return DisturbanceSpec("none")
    if t in ("case1", "1"):
        return DisturbanceSpec("case1")
    if t in ("case2", "2"):
        return DisturbanceSpec("case2")
    if t.startswith("wind:"):
        parts = t[5:].split(",")
        try:
            vals = [float(x) for x in parts]
        except ValueError:
            vals = []
        if len(vals) not in (3, 4) or not all(math.isfinite(v) for v in vals):
            raise UserError(
                f"--disturbance {text!r}: expected wind:N,E,D or wind:N,E,D,GUST_STD (m/s, NED)"
            )
        gust = vals[3] if len(vals) == 4 else 0.0
        if not 0 <= gust <= GUST_STD_MAX_M_S:
            raise UserError(f"--disturbance {text!r}: gust standard deviation must be in "
                            f"[0, {GUST_STD_MAX_M_S:g}] m/s")
        if max(abs(v) for v in vals[:3]) > WIND_MAX_M_S:
            raise UserError(f"--disturbance {text!r}: each wind component must be within "
                            f"+-{WIND_MAX_M_S:g} m/s")
        return DisturbanceSpec("wind", tuple(vals[:3]), gust)
    raise UserError(f"--disturbance {text!r}: expected none, case1, case2 or wind:N,E,D[,GUST_STD]")


class Environment:
    """Disturbance and wind as a function of plant time.

    ``case1`` / ``case2`` are control-law.md section 13's disturbances: the first three channels
    are ENU accelerations (converted to NED), the last three angular accelerations about the
    body roll, pitch, yaw axes of the paper's model (FLU, converted to FRD). ``wind`` is a mean
    air velocity plus Dryden-like gusts (band-limited noise, 0.5 Hz corner), acting through
    the airframe's linear drag.

    Parameters
    ----------
    spec : DisturbanceSpec or str
        What to apply.
    seed : int
        Seed of the random parts.
    duration_s : float
        Length of the sampled random realisation [s]; it is held at its last value after.
    """

    def __init__(self, spec: DisturbanceSpec | str = "none", seed: int = 1, duration_s: float = 1800.0):
        self.spec = parse_disturbance(spec) if isinstance(spec, str) else spec
        self._table = None
        self._gust = None
        k = self.spec.kind
        if k != "none":
            # Imported here: scipy.signal costs seconds at start-up and a calm plant needs none of it.
            from sitl_plant.disturbance import band_limited_noise, case_table
        if k in ("case1", "case2"):
            self._table = case_table(k[-1], duration_s, seed, dt_s=0.005)
        elif k == "wind" and self.spec.gust_std_m_s > 0:
            self._gust = band_limited_noise(
                duration_s, seed, hold_s=0.01, fc_hz=0.5, std=self.spec.gust_std_m_s, n_channels=3
            )
        # The same input as rows (accel NED, angular accel FRD, wind NED) on a uniform grid, for
        # the per-step path: converted once, interpolated per step.
        self._rows = None
        if self._table is not None:
            v = self._table
            self._grid_s = 0.005
            self._rows = np.column_stack([enu_to_ned(v[:, :3]), flu_to_frd(v[:, 3:]), np.zeros((len(v), 3))])
        elif k == "wind":
            self._grid_s = 0.01
            gust = self._gust if self._gust is not None else np.zeros((2, 3))
            self._rows = np.column_stack(
                [np.zeros((len(gust), 6)), gust + np.array(self.spec.wind_ned_m_s)]
            )

    def row_into(self, t_s: float, out: np.ndarray) -> None:
        """Write the external input at ``t_s`` into ``out`` (9,): accel NED, angular accel FRD,
        wind NED (the order of :mod:`sitl_plant._kernels`)."""
        rows = self._rows
        if rows is None:
            out[:] = 0.0
            return
        x = max(t_s, 0.0) / self._grid_s
        k = int(x)
        if k >= len(rows) - 1:
            out[:] = rows[-1]
        elif self._table is not None:
            f = x - k
            out[:] = (1.0 - f) * rows[k] + f * rows[k + 1]
        else:
            out[:] = rows[k]  # gusts are held per 10 ms sample, as __call__ does

    @property
    def calm(self) -> bool:
        """True when nothing acts on the vehicle."""
        return self.spec.kind == "none" or (
            self.spec.kind == "wind" and self._gust is None and not any(self.spec.wind_ned_m_s)
        )

    def __call__(self, t_s: float) -> ExternalInput:
        """External input at plant time ``t_s`` [s]."""
        k = self.spec.kind
        if k == "none":
            return CALM
        if self._table is not None:
            r = np.empty(9)
            self.row_into(t_s, r)
            return ExternalInput((r[0], r[1], r[2]), (r[3], r[4], r[5]))
        wind = np.array(self.spec.wind_ned_m_s)
        if self._gust is not None:
            i = min(int(max(t_s, 0.0) / 0.01), len(self._gust) - 1)
            wind = wind + self._gust[i]
        return ExternalInput(wind_ned_m_s=(wind[0], wind[1], wind[2]))


class SimVehicle:
    """Physics + PX4-like attitude/rate loops + mixer + environment.

    Parameters
    ----------
    airframe : Airframe or str or None
        Airframe, file or bundled name (default ``x500``).
    disturbance : DisturbanceSpec or str or None
        ``none``, ``case1``, ``case2``, ``wind:N,E,D[,GUST]``.
    seed : int
        Seed of the random disturbances.
    params : ParamStore or None
        Parameter table (PX4 names); a fresh PX4 default table if None.
    physics_hz : float
        Physics and rate-loop frequency [Hz] (>= 1000 recommended).
    attitude_hz : float
        Attitude-loop frequency [Hz] (PX4 runs it on every attitude estimate, about 250 Hz).
    attitude_law : callable or None
        Inner attitude controller in place of PX4's attitude P + rate PID (None: PX4's), called
        once per rate period as ``attitude_law(q_ned_frd_wxyz, omega_frd_rad_s,
        q_sp_ned_frd_wxyz, inertia_kg_m2, dt_s) -> torque_frd_n_m`` (3,). The plant turns the
        torque into the mixer's normalised torque (clipped to [-1, 1]). The caller supplies it
        (``sitl-plant --attitude-loop fxt`` gives the paper's law): the plant holds no
        controller of the system under test.
    rate_hz : float
        Rate-loop and mixer frequency [Hz]; motor commands are held between updates.
    estimate : ReportingModel or None
        What the autopilot reports (default: the airframe's ``estimate`` section; the truth when
        it has none).
    autopilot : str
        Whose land detector and crash reaction run (:mod:`sitl_plant.detectors`): ``"px4"`` or
        ``"ardupilot"``.

    Attributes
    ----------
    land_detector : LandDetector
        The autopilot's landed state, updated at 50 Hz; the rate loop holds its integrators
        while it says landed.
    crash_reaction : CrashReaction
        The autopilot's reaction to a tipped-over vehicle (lockdown, disarm).
    crashed : bool
        Plant truth, latched: the vehicle tipped over on the ground with thrust (past the
        landing gear's tip angle, or a rotor hub on the ground). Its propellers strike the
        ground: the rotors stop and stay stopped. ``crash_t_s`` and ``crash_reason`` say when
        and how.
    events : list of (int, str)
        What the autopilot says (MAV_SEVERITY, text) since the caller last emptied it.
    climb_rate_control : bool
        Set by the commander while its own position controller flies (PX4's land detector
        uses another threshold then).
    """

    LAND_DETECTOR_HZ = 50.0
    """Rate of the land detector and the crash reaction (PX4's land detector runs at 50 Hz)."""

    def __init__(
        self,
        airframe: Airframe | str | None = None,
        disturbance: DisturbanceSpec | str | None = None,
        seed: int = 1,
        params: ParamStore | None = None,
        physics_hz: float = 1000.0,
        attitude_hz: float = 250.0,
        attitude_law: Callable | None = None,
        rate_hz: float = 500.0,
        estimate: ReportingModel | None = None,
        autopilot: str = "px4",
    ) -> None:
        self.airframe = airframe if isinstance(airframe, Airframe) else load_airframe(airframe)
        if params is None:
            params = ParamStore(PX4_DEFAULTS)
            params.set("MPC_THR_HOVER", self.airframe.hover_thrust)
        for name, value in self.airframe.autopilot_params:
            if name in params:
                params.set(name, value)
        self.params = params
        self.physics = Physics(self.airframe)
        self.env = Environment(disturbance or "none", seed)
        self.dt_s = 1.0 / physics_hz
        self._att_every = max(1, round(physics_hz / attitude_hz))
        # PX4 SITL runs the rate loop on each gyro sample (IMU_GYRO_RATEMAX 400 Hz order).
        self._rate_every = max(1, round(physics_hz / rate_hz))
        self._att_every = max(self._rate_every, self._att_every // self._rate_every * self._rate_every)
        self._k = 0
        self.att_ctrl = AttitudeControl(params)
        self.rate_ctrl = RateControl(params)
        self.mixer = Mixer(self.airframe, params)
        self._law = attitude_law
        if attitude_law is not None:
            af = self.airframe
            self._inertia = np.array(af.inertia_kg_m2, dtype=float)
            # Torque [N m] that a normalised torque of 1 produces on each axis through the mixer.
            self._torque_per_unit = np.diag(af.effectiveness()[1:] * af.rotor_max_thrust_n @ self.mixer.mix).copy()
        # The named records the compiled period works on; the attributes below are views of
        # their fields, so the Python side and the kernel share one copy of each.
        self._rec, self._cfg = period_records(self.airframe.n_rotors)
        rec, cfg = self._rec[0], self._cfg[0]
        self._x, self._acc, self._u = self._rec["x"][0], self._rec["acc"][0], self._rec["u"][0]
        self._rate_sp, self._torque_in = self._rec["rate_sp"][0], self._rec["torque_in"][0]
        self._gyro_z, self._gyro_zs = self._rec["gyro_z"][0], self._rec["gyro_zs"][0]
        self._gear = self._rec["gear"][0]
        self._gyro_out = self._rec["gyro_out"][0]
        rec["rs"][:] = self.rate_ctrl.state
        self.rate_ctrl.state = self._rec["rs"][0]
        rec["sat"][:] = self.mixer.saturation
        self.mixer.saturation = self._rec["sat"][0]
        cfg["mix"][:] = self.mixer.mix
        self.mixer.mix = self._cfg["mix"][0]
        cfg["pc"][:] = physics_constants(self.airframe, self.dt_s)
        cfg["contacts"][:] = contact_points(self.airframe)
        cfg["torque_cols"][:] = self.physics._torque_cols
        cfg["dt"] = self.dt_s
        cfg["rate_dt"] = self.dt_s * self._rate_every
        self._gyro_std, self._gyro_coef = self._cfg["gyro_std"][0], self._cfg["gyro_coef"][0]
        self._cfg_version = -1  # parameter table version the gains in _cfg were read at
        self._ground = True
        self._t_s = 0.0
        self._cache: PlantState | None = None
        self.state = self.physics.initial_state()
        self._ext_zero = np.zeros((1, 9))
        self._ext_row = np.zeros((1, 9))
        self.armed = False
        self._q_sp = np.array([1.0, 0.0, 0.0, 0.0])
        self._thrust_sp = 0.0
        self._rate_mode = False
        self._yaw_ff = 0.0
        self._t_armed = 0.0
        self._arming_until = -1.0  # plant time until which the arming model limits the thrust
        self.autopilot = autopilot
        self.land_detector = LandDetector(autopilot, params)
        self.crash_reaction = CrashReaction(autopilot, params)
        self.crashed = False
        self.crash_t_s = math.nan
        self.crash_reason = ""
        self.events: list[tuple[int, str]] = []
        self.climb_rate_control = False
        self._ld_every = max(1, round(physics_hz / self.LAND_DETECTOR_HZ))
        self._thrust_out = 0.0  # collective the mixer got last [0, 1]
        self._landed = True  # the land detector's state, for the rate loop
        self._motors_off = False  # the crash reaction holds the motors off
        self._no_hist = np.zeros((1, 13))
        self._setup_imu(seed)
        model = self.airframe.estimate if estimate is None else estimate
        self.estimator = None if model.is_truth else Estimator(model, self, seed)

    def _setup_imu(self, seed: int) -> None:
        # The gyro the rate loop sees: the airframe's white noise (same density at the rate-loop
        # sampling as at the IMU's) through PX4's IMU_GYRO_CUTOFF Butterworth low-pass.
        imu = self.airframe.imu_noise
        self._gyro_z[:] = 0.0
        self._gyro_std[:] = 0.0
        self._gyro_coef[:] = (1.0, 0.0, 0.0, 0.0, 0.0)
        self._gyro_block = None
        self._gyro_noisy = False
        if imu is None:
            return
        rate_hz = 1.0 / (self.dt_s * self._rate_every)
        k = math.sqrt(rate_hz / imu.sample_hz)
        self._gyro_std[:] = np.array([imu.gyro_std_rad_s, imu.gyro_std_idle_rad_s]) * k
        if 0.0 < imu.gyro_cutoff_hz < 0.5 * rate_hz:
            from scipy.signal import butter

            b, a = butter(2, imu.gyro_cutoff_hz, fs=rate_hz)
            self._gyro_coef[:] = (b[0], b[1], b[2], a[1], a[2])
        self._imu_rng = np.random.default_rng([int(seed), 0x1A0])
        self._gyro_block = self._imu_rng.standard_normal((4096, 3))
        self._gyro_i = 0
        self._gyro_noisy = bool(self._gyro_std.any())

    # ------------------------------------------------------------------ setpoints
    def arm(self) -> None:
        """Arm: motors spin and follow the setpoints (after the airframe's arming delay and
        spool-up, if it has them)."""
        self.armed = True
        self._t_armed = self._t_s
        self.crash_reaction.reset()
        self._motors_off = False
        am = self.airframe.arming
        self._arming_until = self._t_s + am.delay_s + am.spool_up_s if (am.delay_s or am.spool_up_s) else -1.0

    def thrust_ceiling(self) -> float:
        """Largest collective thrust the motors follow now [0, 1]: 0 while disarmed, during
        the airframe's arming delay and spool-up (:class:`~sitl_plant.airframe.ArmingModel`),
        after a crash and in the autopilot's lockdown, 1 otherwise."""
        if not self.armed or self._t_s < self._arming_until or self.crashed or self._motors_off:
            return 0.0
        return 1.0

    def disarm(self) -> None:
        """Disarm: motors stop, integrators reset."""
        self.armed = False
        self._thrust_sp = 0.0
        self.rate_ctrl.reset()
        self.land_detector.update(self._t_s, False, 0.0, self._ground)
        self._landed = True
        self._motors_off = False

    def set_autopilot(self, autopilot: str) -> None:
        """Use ``autopilot``'s land detector and crash reaction (``"px4"`` or ``"ardupilot"``)."""
        self.autopilot = autopilot
        self.land_detector = LandDetector(autopilot, self.params)
        self.crash_reaction = CrashReaction(autopilot, self.params)

    @property
    def landed(self) -> bool:
        """The autopilot's land detector: landed (:mod:`sitl_plant.detectors`)."""
        return self.land_detector.landed

    def set_attitude_target(
        self, q_ned_frd_wxyz, thrust_norm: float, yaw_rate_ff_rad_s: float = 0.0
    ) -> None:
        """Attitude setpoint (body FRD -> NED, normalised inside) and collective thrust in [0, 1]."""
        q = np.asarray(q_ned_frd_wxyz, dtype=float)
        if not (np.all(np.isfinite(q)) and math.isfinite(thrust_norm)):
            return  # PX4 ignores non-finite setpoints; the previous one stays.
        self._q_sp = quat_normalize(q)
        self._thrust_sp = min(max(float(thrust_norm), 0.0), 1.0)
        self._yaw_ff = float(yaw_rate_ff_rad_s) if math.isfinite(yaw_rate_ff_rad_s) else 0.0
        self._rate_mode = False

    def set_rate_target(self, rate_frd_rad_s, thrust_norm: float) -> None:
        """Body-rate setpoint FRD [rad/s] and collective thrust in [0, 1]."""
        r = np.nan_to_num(np.asarray(rate_frd_rad_s, dtype=float))
        if not math.isfinite(thrust_norm):
            return
        self._rate_sp[:] = r
        self._thrust_sp = min(max(float(thrust_norm), 0.0), 1.0)
        self._rate_mode = True

    @property
    def state(self) -> PlantState:
        """True state (NED/FRD), as PX4 would report it."""
        if self._cache is None:
            self._cache = unpack_state(self._t_s, self._x, self._ground, self._acc, self._gear)
        return self._cache

    @property
    def reported(self) -> PlantState:
        """What the autopilot reports now (NED/FRD): the airframe's estimate of position,
        velocity and attitude, and the body rate as its rate loop measures it (the gyro through
        its filter). Without a reporting model and IMU noise this is the true state."""
        if self.estimator is not None:
            return self.estimator.sample()
        if self._gyro_block is not None and self.armed:
            s = self.state
            return PlantState(s.t_s, s.pos_ned_m, s.vel_ned_m_s, s.q_wxyz, self._gyro_out.copy(),
                              s.rotor_thrust_n, s.on_ground, s.accel_ned_m_s2)
        return self.state

    @property
    def measured_rate_frd_rad_s(self) -> np.ndarray:
        """Body rate as the rate loop measured it last [rad/s]; the true rate without IMU noise
        and while the rate loop does not run (disarmed)."""
        if self._gyro_block is None or not self.armed:
            return self.state.omega_frd_rad_s
        return self._gyro_out.copy()

    @state.setter
    def state(self, value: PlantState) -> None:
        self._x[:] = pack_state(value)
        self._acc[:] = np.asarray(value.accel_ned_m_s2, dtype=float)
        self._gear[:] = 0.0 if value.gear_state is None else np.asarray(value.gear_state, dtype=float)
        self._ground = bool(value.on_ground)
        self._t_s = float(value.t_s)
        self._cache = value
        if getattr(self, "estimator", None) is not None:
            self.estimator.reset()

    @property
    def t_s(self) -> float:
        """Plant time [s]."""
        return self._t_s

    @property
    def thrust_setpoint(self) -> float:
        """Current collective thrust setpoint [0, 1]."""
        return self._thrust_sp

    @property
    def motor_commands(self) -> np.ndarray:
        """Last rotor commands in [0, 1]."""
        return self._u

    # ------------------------------------------------------------------ time
    def step(self, dt_s: float) -> PlantState:
        """Advance by ``dt_s`` [s] in whole physics steps (at least one); returns the state."""
        self.advance(max(1, int(round(dt_s / self.dt_s))))
        return self.state

    def advance(self, n_steps: int = 1) -> None:
        """Advance by ``n_steps`` physics steps (no state object is built)."""
        for _ in range(n_steps):
            self._substep()

    def _substep(self) -> None:
        # One physics step; at the start of each rate period the rate loop (and, when due, the
        # attitude loop) runs first. The arithmetic is in sitl_plant._kernels.
        dt = self.dt_s
        k = self._k
        control = self.armed and k % self._rate_every == 0
        use_torque = False
        if control:
            if self._law is not None and not self._rate_mode:
                s = self.state
                tau = self._law(s.q_wxyz, s.omega_frd_rad_s, self._q_sp, self._inertia, dt * self._rate_every)
                self._torque_in[:] = np.clip(np.asarray(tau, dtype=float) / self._torque_per_unit, -1.0, 1.0)
                use_torque = True
            elif not self._rate_mode and k % self._att_every == 0:
                self._rate_sp[:] = self.att_ctrl.update(self._x[6:10], self._q_sp, self._yaw_ff)
        env = self.env
        if env.calm:
            ext = self._ext_zero
        else:
            ext = self._ext_row
            env.row_into(self._t_s, ext[0])
        thrust = self._thrust_sp
        if self._t_s < self._arming_until or self._motors_off:
            # Arming delay and spool-up, or the autopilot's lockdown / flight termination: the
            # motors stay stopped whatever is commanded.
            thrust = 0.0
            control = False
            self._u[:] = 0.0
        # what the autopilot gives the motors (its land detector's input), even to broken props
        if control:
            self._thrust_out = thrust
        elif thrust == 0.0 or not self.armed:
            self._thrust_out = 0.0
        if self.crashed:
            # struck propellers: the rotors stay stopped whatever the autopilot commands
            thrust = 0.0
            control = False
            self._u[:] = 0.0
        landed = self._landed
        if not self.armed:
            self._u[:] = 0.0
        if control and self._gyro_noisy:
            i = self._gyro_i
            if i == len(self._gyro_block):
                self._gyro_block = self._imu_rng.standard_normal(self._gyro_block.shape)
                i = 0
            self._gyro_z[:] = self._gyro_block[i]  # scaled in the kernel: armed or idle (SIH)
            self._gyro_i = i + 1
        est = self.estimator
        params = self.params
        if params.version != self._cfg_version:  # PARAM_SET in flight: read the gains again
            cfg = self._cfg[0]
            cfg["gains"][:] = self.rate_ctrl.gains()
            cfg["thr_mdl_fac"] = params.get("THR_MDL_FAC", 0.0)
            self._cfg_version = params.version
        flags = run_period(
            self._rec, self._cfg, self._ground, thrust, use_torque, control, landed, 1, ext,
            self._no_hist if est is None else est._hist, -1 if est is None else k,
        )
        self._ground = bool(flags & CONTACT)
        self._k = k + 1
        self._t_s += dt
        self._cache = None
        if est is not None:
            est._k_now = k + 1
        if flags & TIPPED and not self.crashed:
            self._crash()
        if self._k % self._ld_every == 0:
            self._autopilot_checks(dt * self._ld_every)

    def _crash(self) -> None:
        # The propellers strike the ground: the rotors stop at once and stay stopped.
        self.crashed = True
        self.crash_t_s = self._t_s
        x = self._x
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, 1 - 2 * (x[7] * x[7] + x[8] * x[8])))))
        tip = math.degrees(self.airframe.gear.tip_angle_rad)
        self.crash_reason = (f"tipped over on the ground: tilt {tilt:.1f} deg (tip angle {tip:.1f} deg) "
                             f"with {float(np.sum(x[13:])):.1f} N of thrust")
        x[13:] = 0.0
        self._u[:] = 0.0
        self._cache = None

    def _autopilot_checks(self, dt_s: float) -> None:
        """The land detector and the crash reaction, at :attr:`LAND_DETECTOR_HZ`."""
        t = self._t_s
        ld = self.land_detector
        change = ld.update(t, self.armed, self._thrust_out, self._ground,
                           climb_rate_control=self.climb_rate_control,
                           spooled_up=self._t_s >= self._arming_until)
        self._landed = ld.landed
        if change == "takeoff" and self.autopilot == "px4":
            self.events.append((6, "Takeoff detected"))  # MAV_SEVERITY_INFO
        elif change == "landing" and self.autopilot == "px4":
            self.events.append((6, "Landing detected"))
        if not self.armed:
            return
        # The true attitude stands for the estimate's (a few mrad apart; sampling the estimate
        # here would add draws to its random sequence).
        x = self._x
        w, qx, qy, qz = x[6:10].tolist()
        cr = self.crash_reaction
        if self.autopilot == "px4" and cr.idle and qx * qx + qy * qy < _LEVELISH:
            return  # well inside FD_FAIL_R / FD_FAIL_P with no failure timer running
        roll = math.atan2(2 * (w * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
        pitch = math.asin(max(-1.0, min(1.0, 2 * (w * qy - qz * qx))))
        if self.autopilot == "ardupilot":
            sw, sx, sy, sz = self._q_sp.tolist()
            ang_err = 2.0 * math.acos(min(1.0, abs(sw * w + sx * qx + sy * qy + sz * qz)))
            ax, ay, az = self._acc.tolist()
            vx, vy, vz = x[3:6].tolist()
            acc_n = math.sqrt(ax * ax + ay * ay + az * az)
            speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        else:
            ang_err = acc_n = speed = 0.0  # PX4's failure detector reads the attitude only
        texts, disarm = cr.update(t, dt_s, True, ld.landed, ld.t_takeoff_s, roll, pitch, ang_err, acc_n, speed)
        if texts:
            self.events.extend(texts)
        self._motors_off = cr.motors_stopped
        if disarm:
            self.disarm()
