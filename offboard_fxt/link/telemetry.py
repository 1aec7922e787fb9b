"""Telemetry decoding: MAVLink (NED/FRD, vehicle clock) -> VehicleState (ENU/FLU) plus link facts.

The only frame conversions are calls into :mod:`offboard_fxt.frames`. Vehicle time comes from the
messages' own ``time_boot_ms`` / ``time_usec``, so the controller's ``dt`` is plant time at any
plant speed; wall-clock receipt times are kept beside it for staleness and rate statistics.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from offboard_fxt import frames
from offboard_fxt.link.dialects import (
    ARDUPILOT_EKF_READY,
    PX4_ESTIMATOR_READY,
    SENSOR_PREARM_CHECK,
    Dialect,
)
from offboard_fxt.types import VehicleState

MAV_FRAME_LOCAL_NED = mavlink.MAV_FRAME_LOCAL_NED
MAV_FRAME_BODY_FRD = mavlink.MAV_FRAME_BODY_FRD
MAV_FRAME_BODY_NED = mavlink.MAV_FRAME_BODY_NED  # legacy ODOMETRY child frame: body axes, NED-like

LANDED_UNDEFINED = mavlink.MAV_LANDED_STATE_UNDEFINED
LANDED_ON_GROUND = mavlink.MAV_LANDED_STATE_ON_GROUND
LANDED_IN_AIR = mavlink.MAV_LANDED_STATE_IN_AIR
LANDED_TAKEOFF = mavlink.MAV_LANDED_STATE_TAKEOFF
LANDED_LANDING = mavlink.MAV_LANDED_STATE_LANDING


class VehicleClock:
    """Maps wall time to vehicle time using the timestamps seen so far.

    The speed factor (vehicle seconds per wall second; 1 for a real vehicle, ``X`` for a plant at
    ``--speed X``) is the slope over a window of several seconds, long enough that latency jitter
    of a few ms moves it by well under 1 %.

    Parameters
    ----------
    window_s : float
        Wall-time length of the window used for the slope [s].
    """

    def __init__(self, window_s: float = 3.0) -> None:
        self.window_s = window_s
        self._pairs: deque[tuple[float, float]] = deque()
        self.last_vehicle_s = math.nan
        self.last_wall_s = math.nan
        self.speed = 1.0

    def observe(self, vehicle_s: float, wall_s: float) -> None:
        """Record a vehicle timestamp [s] received at wall time ``wall_s`` [s]."""
        if not math.isfinite(vehicle_s):
            return
        if math.isfinite(self.last_vehicle_s) and vehicle_s < self.last_vehicle_s - 1.0:
            # the vehicle rebooted (clock went back by more than reordering could explain)
            self._pairs.clear()
        if not math.isfinite(self.last_vehicle_s) or vehicle_s >= self.last_vehicle_s:
            self.last_vehicle_s, self.last_wall_s = vehicle_s, wall_s
        self._pairs.append((wall_s, vehicle_s))
        while len(self._pairs) > 2 and wall_s - self._pairs[0][0] > self.window_s:
            self._pairs.popleft()
        (w0, v0), (w1, v1) = self._pairs[0], self._pairs[-1]
        if w1 - w0 > 0.5:
            self.speed = max(1e-3, (v1 - v0) / (w1 - w0))

    def now(self, wall_s: float) -> float:
        """Best estimate of the vehicle time at wall time ``wall_s`` [s] (NaN before any sample)."""
        if not math.isfinite(self.last_vehicle_s):
            return math.nan
        return self.last_vehicle_s + (wall_s - self.last_wall_s) * self.speed


class RateCounter:
    """Message rate over a sliding wall-time window [Hz]."""

    def __init__(self, window_s: float = 2.0) -> None:
        self.window_s = window_s
        self._t: deque[float] = deque()
        self.count = 0

    def tick(self, wall_s: float) -> None:
        """Count one message received at ``wall_s`` [s]."""
        self.count += 1
        self._t.append(wall_s)
        while self._t and wall_s - self._t[0] > self.window_s:
            self._t.popleft()

    def rate_hz(self, wall_s: float) -> float:
        """Messages per wall second over the window ending at ``wall_s``."""
        while self._t and wall_s - self._t[0] > self.window_s:
            self._t.popleft()
        return len(self._t) / self.window_s


@dataclass(frozen=True)
class StateSample:
    """A decoded state with its receipt time.

    Attributes
    ----------
    state : VehicleState
        Internal-frame state stamped with vehicle time.
    wall_s : float
        Wall time it arrived [s] (``time.monotonic``).
    """

    state: VehicleState
    wall_s: float


class Telemetry:
    """Latest vehicle facts decoded from MAVLink messages of the target system.

    Feed every message of the vehicle to :meth:`handle`; read :attr:`armed`, :attr:`custom_mode`,
    :attr:`ready`, :attr:`landed_state`, and take new states with :meth:`take_state`.

    Parameters
    ----------
    dialect : Dialect
        Autopilot dialect (readiness signals differ).
    """

    def __init__(self, dialect: Dialect) -> None:
        self.dialect = dialect
        self.clock = VehicleClock()
        self.armed = False
        self.custom_mode = -1
        self.base_mode = 0
        self.heartbeats = 0
        self.last_heartbeat_wall_s = math.nan
        self.prearm_ok = False
        self.estimator_ok = False
        self.ekf_ok = False
        self.home_seen = False
        self.landed_state = LANDED_UNDEFINED
        self.statustext: deque[str] = deque(maxlen=20)
        self.statustexts_received = 0  # all of them, for readers that look for new ones
        self._q_enu_flu: np.ndarray | None = None
        self._omega_flu = np.zeros(3)
        self._att_t_s = math.nan
        self.state_source = ""  # the first of LOCAL_POSITION_NED / ODOMETRY seen drives states
        self._pending: StateSample | None = None
        self.latest: StateSample | None = None
        self.rates: dict[str, RateCounter] = {}
        self.states_decoded = 0
        self.dropped_nonfinite = 0
        # the accelerometer's vertical specific force (ENU up, +g at rest) and its arrival
        self.accel_up_m_s2 = math.nan
        self.accel_wall_s = math.nan

    # ------------------------------------------------------------------ readiness
    @property
    def ready(self) -> bool:
        """The vehicle's estimate is valid (not just streaming; mavlink.md 8.1 and 8.2)."""
        if self.dialect.name == "px4":
            return self.prearm_ok or self.estimator_ok
        return self.ekf_ok or self.prearm_ok

    def mode_name(self) -> str:
        """Readable current mode."""
        return self.dialect.mode_name(self.custom_mode) if self.heartbeats else "?"

    # ------------------------------------------------------------------ decoding
    def take_state(self) -> StateSample | None:
        """Return the newest state not yet taken (None if nothing new)."""
        s, self._pending = self._pending, None
        return s

    def _emit(self, state: VehicleState, wall_s: float) -> None:
        if not state.is_finite():
            self.dropped_nonfinite += 1
            return
        if self.latest is not None and state.t_s <= self.latest.state.t_s:
            return  # duplicate or reordered sample: the controller needs increasing time
        sample = StateSample(state, wall_s)
        self.latest = self._pending = sample
        self.states_decoded += 1

    def handle(self, msg, wall_s: float) -> None:
        """Decode one message (pymavlink message object) received at wall time ``wall_s``."""
        kind = msg.get_type()
        rc = self.rates.get(kind)
        if rc is None:
            rc = self.rates[kind] = RateCounter()
        rc.tick(wall_s)
        fn = _HANDLERS.get(kind)
        if fn is not None:
            fn(self, msg, wall_s)

    def _heartbeat(self, m, wall_s: float) -> None:
        self.heartbeats += 1
        self.last_heartbeat_wall_s = wall_s
        self.base_mode = int(m.base_mode)
        self.armed = bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        self.custom_mode = int(m.custom_mode)

    def _sys_status(self, m, wall_s: float) -> None:
        health = int(m.onboard_control_sensors_health)
        present = int(m.onboard_control_sensors_present)
        self.prearm_ok = bool(health & SENSOR_PREARM_CHECK) and bool(present & SENSOR_PREARM_CHECK)

    def _estimator_status(self, m, wall_s: float) -> None:
        self.estimator_ok = (int(m.flags) & PX4_ESTIMATOR_READY) == PX4_ESTIMATOR_READY
        self.clock.observe(m.time_usec * 1e-6, wall_s)

    def _ekf_status(self, m, wall_s: float) -> None:
        self.ekf_ok = (int(m.flags) & ARDUPILOT_EKF_READY) == ARDUPILOT_EKF_READY

    def _ext_sys_state(self, m, wall_s: float) -> None:
        self.landed_state = int(m.landed_state)

    def _home(self, m, wall_s: float) -> None:
        self.home_seen = True

    def _statustext(self, m, wall_s: float) -> None:
        text = m.text if isinstance(m.text, str) else bytes(m.text).decode(errors="replace")
        self.statustext.append(text.rstrip("\x00"))
        self.statustexts_received += 1

    def _attitude(self, m, wall_s: float) -> None:
        self.clock.observe(m.time_boot_ms * 1e-3, wall_s)

    def _attitude_quaternion(self, m, wall_s: float) -> None:
        t_s = m.time_boot_ms * 1e-3
        self.clock.observe(t_s, wall_s)
        q_ned = np.array([m.q1, m.q2, m.q3, m.q4], dtype=float)
        try:
            self._q_enu_flu = frames.q_ned_frd_to_enu_flu(q_ned)
        except ValueError:
            self.dropped_nonfinite += 1
            return
        self._omega_flu = frames.frd_to_flu([m.rollspeed, m.pitchspeed, m.yawspeed])
        self._att_t_s = t_s

    def accel_up(self, wall_s: float, max_age_s: float = 0.25) -> float | None:
        """The accelerometer's vertical specific force [m/s^2] (ENU up, about +g at rest), or
        None when no IMU message arrived within ``max_age_s`` of wall time ``wall_s``."""
        if not (wall_s - self.accel_wall_s <= max_age_s):
            return None
        return self.accel_up_m_s2

    def _accel(self, f_frd, wall_s: float) -> None:
        if self._q_enu_flu is None:
            return
        f = np.asarray(f_frd, dtype=float)
        if not np.all(np.isfinite(f)):
            self.dropped_nonfinite += 1
            return
        self.accel_up_m_s2 = float((frames.quat_to_rotmat(self._q_enu_flu) @ frames.frd_to_flu(f))[2])
        self.accel_wall_s = wall_s

    def _highres_imu(self, m, wall_s: float) -> None:
        self._accel((m.xacc, m.yacc, m.zacc), wall_s)

    def _scaled_imu(self, m, wall_s: float) -> None:
        # SCALED_IMU* carry milli-g
        self._accel((m.xacc * 9.80665e-3, m.yacc * 9.80665e-3, m.zacc * 9.80665e-3), wall_s)

    def _local_position(self, m, wall_s: float) -> None:
        t_s = m.time_boot_ms * 1e-3
        self.clock.observe(t_s, wall_s)
        if self.state_source not in ("", "LOCAL_POSITION_NED") or self._q_enu_flu is None:
            return
        self.state_source = "LOCAL_POSITION_NED"
        state = VehicleState(
            t_s=t_s,
            pos_enu_m=frames.ned_to_enu([m.x, m.y, m.z]),
            vel_enu_m_s=frames.ned_to_enu([m.vx, m.vy, m.vz]),
            q_wxyz=self._q_enu_flu,
            omega_flu_rad_s=self._omega_flu,
        )
        self._emit(state, wall_s)

    def _odometry(self, m, wall_s: float) -> None:
        t_s = m.time_usec * 1e-6
        self.clock.observe(t_s, wall_s)
        if int(m.frame_id) != MAV_FRAME_LOCAL_NED or self.state_source not in ("", "ODOMETRY"):
            return  # other frames (vision, mocap) are not the vehicle's own estimate
        try:
            q_ned = frames.quat_normalize(np.array(m.q, dtype=float))
        except ValueError:
            self.dropped_nonfinite += 1
            return
        vel = np.array([m.vx, m.vy, m.vz], dtype=float)
        if int(m.child_frame_id) in (MAV_FRAME_BODY_FRD, MAV_FRAME_BODY_NED):
            vel = frames.quat_to_rotmat(q_ned) @ vel  # body FRD -> NED
        self.state_source = "ODOMETRY"
        state = VehicleState(
            t_s=t_s,
            pos_enu_m=frames.ned_to_enu([m.x, m.y, m.z]),
            vel_enu_m_s=frames.ned_to_enu(vel),
            q_wxyz=frames.q_ned_frd_to_enu_flu(q_ned),
            omega_flu_rad_s=frames.frd_to_flu([m.rollspeed, m.pitchspeed, m.yawspeed]),
        )
        self._emit(state, wall_s)


_HANDLERS = {
    "HEARTBEAT": Telemetry._heartbeat,
    "SYS_STATUS": Telemetry._sys_status,
    "ESTIMATOR_STATUS": Telemetry._estimator_status,
    "EKF_STATUS_REPORT": Telemetry._ekf_status,
    "EXTENDED_SYS_STATE": Telemetry._ext_sys_state,
    "HOME_POSITION": Telemetry._home,
    "STATUSTEXT": Telemetry._statustext,
    "ATTITUDE": Telemetry._attitude,
    "ATTITUDE_QUATERNION": Telemetry._attitude_quaternion,
    "LOCAL_POSITION_NED": Telemetry._local_position,
    "ODOMETRY": Telemetry._odometry,
    "HIGHRES_IMU": Telemetry._highres_imu,
    "SCALED_IMU": Telemetry._scaled_imu,
}
