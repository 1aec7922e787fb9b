"""What the autopilot decides about the ground, in plant time: land detector and crash reaction.

Both run inside :class:`~sitl_plant.vehicle.SimVehicle` (the autopilot's flight controller runs
them beside its rate loop), so the MAVLink server and an in-process flight see the same:

* :class:`LandDetector`: the landed state the autopilot reports (EXTENDED_SYS_STATE) and its
  rate loop uses.

  PX4 v1.16 (``MulticopterLandDetector``): ``maybe_landed`` (hence ``landed``) is false as soon
  as the thrust output exceeds ``MPC_MANTHR_MIN + 0.01`` in a mode without climb-rate control
  (offboard attitude or rates) or ``MPC_THR_MIN + 0.1 (MPC_THR_HOVER - MPC_THR_MIN)`` with it;
  the vehicle need not move (mavlink.md 8.4: "not landed" 1.00-1.06 s after arming in every
  real take-off, when the thrust leaves idle, long before the vehicle moves). Landed again:
  after a touchdown (ground contact for 0.5 s after having been airborne; the thrust then has
  to come down to idle once before it counts as a new take-off) or, without a flight, after
  ``LNDMC_TRIG_TIME`` of low thrust on the ground.

  ArduCopter (``mode_guided.cpp`` angle control, mavlink.md 8.2): ``land_complete`` is cleared
  by a positive thrust once the motors have spooled up (the arming delay and
  ``MOT_SPOOL_TIME`` of the airframe's ``arming`` section); set again after a touchdown (contact
  for 0.5 s with the throttle at the position controller's lower limit ``MPC_THR_MIN``) or 1 s
  (``LAND_DETECTOR_TRIGGER_SEC``) of zero thrust on the ground.

* :class:`CrashReaction`: what the autopilot does about a vehicle that has tipped over.

  PX4 (``FailureDetector`` + ``Commander``): roll or pitch of the attitude estimate beyond
  ``FD_FAIL_R`` / ``FD_FAIL_P`` for ``FD_FAIL_R_TTRI`` / ``FD_FAIL_P_TTRI`` is an attitude
  failure; within ``COM_LKDOWN_TKO`` of the take-off detection it locks the motors down
  ("Critical failure detected: lockdown", EMERGENCY) and disarms after ``COM_KILL_DISARM``
  ("Disarmed by lockdown"); later it terminates the flight only if ``CBRK_FLIGHTTERM`` is not
  121212 (PX4's default keeps the breaker set: nothing happens).

  ArduCopter (``crash_check.cpp``): armed, not landed, the 1 Hz filtered acceleration below
  3 m/s^2, lean above 15 deg and attitude error above 30 deg for 2 s: "Crash: Disarming:
  AngErr=..>30, Accel=..<3.0" (EMERGENCY) and disarm.

Pure: no clocks, every time is plant time.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as M

TOUCHDOWN_S = 0.5
"""Ground contact after a flight that counts as a touchdown [s]."""
ARDUPILOT_LAND_TRIGGER_S = 1.0
"""ArduCopter's LAND_DETECTOR_TRIGGER_SEC [s]."""
FLIGHTTERM_BREAKER = 121212
"""``CBRK_FLIGHTTERM`` value that disables PX4's flight termination (its default)."""
ARDU_CRASH_TRIGGER_S = 2.0
"""ArduCopter's CRASH_CHECK_TRIGGER_SEC [s]."""
ARDU_CRASH_ANGLE_ERR_DEG = 30.0
"""ArduCopter's CRASH_CHECK_ANGLE_DEVIATION_DEG [deg]."""
ARDU_CRASH_LEAN_DEG = 15.0
"""ArduCopter's CRASH_CHECK_ANGLE_MIN_DEG [deg]."""
ARDU_CRASH_ACCEL_MAX = 3.0
"""ArduCopter's CRASH_CHECK_ACCEL_MAX [m/s^2]."""
ARDU_CRASH_SPEED_MAX = 10.0
"""ArduCopter's CRASH_CHECK_SPEED_MAX [m/s]."""


def _param(params, name: str, default: float) -> float:
    v = params.get(name) if params is not None else None
    return default if v is None else float(v)


class _Cached:
    """Parameter values read again only when the table changed (PARAM_SET): the detectors run
    at 50 Hz inside the plant's physics loop."""

    def __init__(self, params) -> None:
        self.params = params
        self._version = None
        self._vals: dict[str, float] = {}

    def __call__(self, name: str, default: float) -> float:
        version = getattr(self.params, "version", 0)
        if version != self._version:
            self._vals.clear()
            self._version = version
        v = self._vals.get(name)
        if v is None:
            v = self._vals[name] = _param(self.params, name, default)
        return v


class _AutopilotPart:
    """One of the autopilot's decisions, for ``autopilot`` (``"px4"`` or ``"ardupilot"``), on the
    parameter table ``params`` (PX4 names; PARAM_SET applies at the next update)."""

    def __init__(self, autopilot: str, params) -> None:
        if autopilot not in ("px4", "ardupilot"):
            raise ValueError(f"autopilot must be px4 or ardupilot, got {autopilot!r}")
        self.autopilot = autopilot
        self.params = params
        self._p = _Cached(params)


class LandDetector(_AutopilotPart):
    """The autopilot's landed state (see the module docstring).

    Parameters
    ----------
    autopilot : str
        ``"px4"`` or ``"ardupilot"``.
    params : ParamStore
        Parameter table.
    """

    def __init__(self, autopilot: str, params) -> None:
        super().__init__(autopilot, params)
        self.landed = True
        self.airborne = False  # off the ground since arming (plant truth)
        self.t_takeoff_s = math.nan  # last take-off detection [plant s]
        self._contact_since = 0.0
        self._low_since = math.nan
        self._armed = False
        self._can_take_off = True  # a touchdown landing waits for idle thrust first
        self._cfg_version = None
        self._cfg = (0.0, 0.0, 0.0, 0.0)

    def takeoff_threshold(self, climb_rate_control: bool) -> float:
        """Thrust output above which PX4 clears ``landed`` [0, 1] (ArduPilot: any thrust)."""
        if self.autopilot == "ardupilot":
            return 0.0
        p = self._p
        if climb_rate_control:
            lo = p("MPC_THR_MIN", 0.12)
            return lo + 0.1 * (p("MPC_THR_HOVER", 0.5) - lo)
        return p("MPC_MANTHR_MIN", 0.08) + 0.01

    def update(self, t_s: float, armed: bool, thrust_out: float, contact: bool, *,
               climb_rate_control: bool = False, spooled_up: bool = True) -> str | None:
        """Advance to plant time ``t_s``; return ``"takeoff"`` or ``"landing"`` on a change.

        Parameters
        ----------
        t_s : float
            Plant time [s].
        armed : bool
            Motors armed.
        thrust_out : float
            Collective thrust the motors are given now, after any arming delay [0, 1].
        contact : bool
            The vehicle touches the ground (plant truth).
        climb_rate_control : bool
            The autopilot flies a climb-rate-controlled mode (PX4's threshold differs).
        spooled_up : bool
            ArduCopter's motors reached THROTTLE_UNLIMITED (after the arming delay and spool-up).
        """
        if not contact:
            self._contact_since = t_s
        if not armed:
            self._armed = False
            self.landed = True
            self.airborne = False
            self._low_since = math.nan
            return None
        if not self._armed:
            self._armed = True
            self.airborne = not contact
            self._low_since = math.nan
            self._can_take_off = True
        if not contact:
            self.airborne = True
        version = getattr(self.params, "version", 0)
        if version != self._cfg_version:
            self._cfg_version = version
            apm = self.autopilot == "ardupilot"
            self._cfg = (self.takeoff_threshold(False), self.takeoff_threshold(True),
                         ARDUPILOT_LAND_TRIGGER_S if apm else self._p("LNDMC_TRIG_TIME", 1.0),
                         self._p("MPC_THR_MIN", 0.12) + 0.01 if apm else math.inf)
        thr_att, thr_climb, trig, lower_limit = self._cfg
        threshold = thr_climb if climb_rate_control else thr_att
        if self.landed:
            if thrust_out <= threshold:
                self._can_take_off = True
            lifts = self._can_take_off and thrust_out > threshold and (spooled_up or self.autopilot == "px4")
            if lifts or not contact:
                self.landed = False
                self.t_takeoff_s = t_s
                self._low_since = math.nan
                return "takeoff"
            return None
        on_ground_s = t_s - self._contact_since
        if contact and thrust_out <= threshold:
            if math.isnan(self._low_since):
                self._low_since = t_s
        else:
            self._low_since = math.nan
        # (ArduCopter's land detector needs the throttle at its lower limit; PX4's: none here)
        touchdown = self.airborne and contact and on_ground_s >= TOUCHDOWN_S and thrust_out <= lower_limit
        settled = not math.isnan(self._low_since) and t_s - self._low_since >= trig
        if touchdown or settled:
            self.landed = True
            # landed on contact with the thrust still up (the controller has not idled yet):
            # that thrust is no new take-off
            self._can_take_off = thrust_out <= threshold
            return "landing"
        return None


class CrashReaction(_AutopilotPart):
    """The autopilot's reaction to a tipped-over vehicle (see the module docstring); parameters
    as :class:`LandDetector`'s."""

    def __init__(self, autopilot: str, params) -> None:
        super().__init__(autopilot, params)
        self.reset()

    def reset(self) -> None:
        """Forget the failure timers (on arming)."""
        self.lockdown = False
        self.terminated = False
        self._bad_since = math.nan
        self._lockdown_t = math.nan
        self._acc_f = 0.0

    @property
    def idle(self) -> bool:
        """No failure timer running and the motors not held off (nothing to decide yet)."""
        return math.isnan(self._bad_since) and not self.lockdown and not self.terminated

    @property
    def motors_stopped(self) -> bool:
        """The autopilot holds the motors off (PX4 lockdown or flight termination)."""
        return self.lockdown or self.terminated

    def update(self, t_s: float, dt_s: float, armed: bool, landed: bool, t_takeoff_s: float,
               roll_rad: float, pitch_rad: float, angle_err_rad: float, accel_m_s2: float,
               speed_m_s: float) -> tuple[list[tuple[int, str]], bool]:
        """Advance by ``dt_s`` to ``t_s``; return the STATUSTEXTs (severity, text) to send and
        whether the autopilot disarms now.

        Parameters
        ----------
        t_s, dt_s : float
            Plant time and the time since the last call [s].
        armed, landed : bool
            Armed; the land detector's landed state.
        t_takeoff_s : float
            The land detector's last take-off detection [plant s] (NaN: none).
        roll_rad, pitch_rad : float
            Roll and pitch of the attitude estimate [rad].
        angle_err_rad : float
            Angle between the attitude and its setpoint [rad] (ArduCopter's check).
        accel_m_s2 : float
            Norm of the earth-frame acceleration with gravity removed [m/s^2].
        speed_m_s : float
            Speed of the estimate [m/s].
        """
        if not armed:
            self.reset()
            return [], False
        p = self._p
        if self.autopilot == "ardupilot":
            # AP's land_accel_ef_filter: 1 Hz low-pass of the earth-frame acceleration
            self._acc_f += (1.0 - math.exp(-2.0 * math.pi * 1.0 * dt_s)) * (accel_m_s2 - self._acc_f)
            crashing = (not landed and p("FS_CRASH_CHECK", 1.0) != 0.0
                        and self._acc_f < ARDU_CRASH_ACCEL_MAX
                        and math.degrees(math.acos(max(-1.0, min(1.0, math.cos(roll_rad) * math.cos(pitch_rad)))))
                        > ARDU_CRASH_LEAN_DEG
                        and math.degrees(angle_err_rad) > ARDU_CRASH_ANGLE_ERR_DEG
                        and speed_m_s < ARDU_CRASH_SPEED_MAX)
            if not crashing:
                self._bad_since = math.nan
                return [], False
            if math.isnan(self._bad_since):
                self._bad_since = t_s
            if t_s - self._bad_since + 1e-9 < ARDU_CRASH_TRIGGER_S:
                return [], False
            text = (f"Crash: Disarming: AngErr={math.degrees(angle_err_rad):.0f}>{ARDU_CRASH_ANGLE_ERR_DEG:.0f}, "
                    f"Accel={self._acc_f:.1f}<{ARDU_CRASH_ACCEL_MAX:.1f}")
            return [(M.MAV_SEVERITY_EMERGENCY, text)], True
        out: list[tuple[int, str]] = []
        if self.lockdown:
            if t_s - self._lockdown_t + 1e-9 >= p("COM_KILL_DISARM", 5.0):
                return [(M.MAV_SEVERITY_INFO, "Disarmed by lockdown")], True
            return [], False
        lim_r, lim_p = p("FD_FAIL_R", 60.0), p("FD_FAIL_P", 60.0)
        bad = ((lim_r > 0 and abs(roll_rad) > math.radians(lim_r))
               or (lim_p > 0 and abs(pitch_rad) > math.radians(lim_p)))
        if not bad:
            self._bad_since = math.nan
            return out, False
        if math.isnan(self._bad_since):
            self._bad_since = t_s
        ttri = min(p("FD_FAIL_R_TTRI", 0.3), p("FD_FAIL_P_TTRI", 0.3))
        if t_s - self._bad_since + 1e-9 < ttri:
            return out, False
        if not math.isnan(t_takeoff_s) and t_s - t_takeoff_s < p("COM_LKDOWN_TKO", 3.0):
            self.lockdown = True
            self._lockdown_t = t_s
            return [(M.MAV_SEVERITY_EMERGENCY, "Critical failure detected: lockdown")], False
        if not self.terminated and int(p("CBRK_FLIGHTTERM", FLIGHTTERM_BREAKER)) != FLIGHTTERM_BREAKER:
            self.terminated = True
            return [(M.MAV_SEVERITY_EMERGENCY, "Critical failure detected: terminate flight")], False
        return out, False
