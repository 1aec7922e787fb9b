"""Telemetry the plant streams: one encoder per message, and the table of ids and rates.

Each encoder takes the :class:`~sitl_plant.server.MavlinkServer` and returns the encoded
message (or None when there is nothing to send yet, e.g. HOME_POSITION before the estimator is
ready). What it reports is the autopilot's view (``vehicle.reported``: the airframe's estimate),
in plant time, NED/FRD, with PX4's field conventions (mavlink.md section 8.1).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable

os.environ.setdefault("MAVLINK20", "1")

import numpy as np  # noqa: E402
import pymap3d  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as M  # noqa: E402

from sitl_plant.rotations import quat_to_euler_zyx, quat_to_rotmat  # noqa: E402

HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M = 47.397742, 8.545594, 488.0  # PX4 SITL default home
_DLAT_DN = pymap3d.ned2geodetic(1.0, 0.0, 0.0, HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M)[0] - HOME_LAT_DEG
_DLON_DE = pymap3d.ned2geodetic(0.0, 1.0, 0.0, HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M)[1] - HOME_LON_DEG
PX4_VERSION = (1 << 24) | (16 << 16) | (0 << 8) | 0xFF  # v1.16.0 release


def _bits(*names: str) -> int:
    out = 0
    for n in names:
        out |= getattr(M, n)
    return out


# Mavlink::send_autopilot_capabilities of PX4 (0xE8FF) and ArduPilot's GCS_MAVLINK.
PX4_CAPABILITIES = _bits(*(f"MAV_PROTOCOL_CAPABILITY_{n}" for n in (
    "MISSION_FLOAT", "PARAM_FLOAT", "MISSION_INT", "COMMAND_INT", "PARAM_ENCODE_BYTEWISE", "FTP",
    "SET_ATTITUDE_TARGET", "SET_POSITION_TARGET_LOCAL_NED", "FLIGHT_TERMINATION", "MAVLINK2",
    "MISSION_FENCE", "MISSION_RALLY")))
APM_CAPABILITIES = _bits(*(f"MAV_PROTOCOL_CAPABILITY_{n}" for n in (
    "MISSION_FLOAT", "PARAM_FLOAT", "MISSION_INT", "COMMAND_INT", "FTP", "SET_ATTITUDE_TARGET",
    "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT", "TERRAIN", "RESERVED3",
    "FLIGHT_TERMINATION", "COMPASS_CALIBRATION", "MAVLINK2", "MISSION_RALLY")))

_SENSORS = _bits("MAV_SYS_STATUS_SENSOR_3D_GYRO", "MAV_SYS_STATUS_SENSOR_3D_ACCEL",
                 "MAV_SYS_STATUS_SENSOR_3D_MAG", "MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE",
                 "MAV_SYS_STATUS_SENSOR_GPS", "MAV_SYS_STATUS_AHRS", "MAV_SYS_STATUS_SENSOR_BATTERY")
_SENSORS_BOOTING = _SENSORS & ~_bits("MAV_SYS_STATUS_SENSOR_GPS", "MAV_SYS_STATUS_AHRS")
_PREARM = M.MAV_SYS_STATUS_PREARM_CHECK
_EST_BOOTING = _bits("ESTIMATOR_ATTITUDE", "ESTIMATOR_VELOCITY_HORIZ", "ESTIMATOR_VELOCITY_VERT")
_EST_READY = _EST_BOOTING | _bits("ESTIMATOR_POS_HORIZ_REL", "ESTIMATOR_POS_HORIZ_ABS",
                                  "ESTIMATOR_POS_VERT_ABS", "ESTIMATOR_PRED_POS_HORIZ_REL",
                                  "ESTIMATOR_PRED_POS_HORIZ_ABS")
_RATES_IGNORED = _bits("ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE",
                       "ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE",
                       "ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE")


def geodetic(srv) -> tuple[float, float, float]:
    """Reported position as (lat [deg], lon [deg], alt AMSL [m]).

    A local tangent-plane projection around home, like PX4's own local <-> global mapping: the
    Jacobian of pymap3d's exact NED -> geodetic at home (error ~0.2 m at 1 km).
    """
    p = srv.vehicle.reported.pos_ned_m
    return (HOME_LAT_DEG + _DLAT_DN * p[0], HOME_LON_DEG + _DLON_DE * p[1], HOME_ALT_M - p[2])


def heartbeat(srv):
    c = srv.cmdr
    ap = M.MAV_AUTOPILOT_ARDUPILOTMEGA if srv.ardupilot else M.MAV_AUTOPILOT_PX4
    return srv.mav.heartbeat_encode(M.MAV_TYPE_QUADROTOR, ap, c.base_mode(), c.custom_mode(),
                                    c.system_status(), 3)


def sys_status(srv):
    ready = srv.cmdr.ready
    present = _SENSORS | _PREARM
    health = (_SENSORS | _PREARM) if ready else _SENSORS_BOOTING
    return srv.mav.sys_status_encode(present, present, health, 250, 16200, 1000, 90, 0, 0, 0, 0, 0, 0)


def system_time(srv):
    return srv.mav.system_time_encode(srv._boot_unix_us + srv.time_usec(), srv.time_boot_ms())


def attitude(srv):
    s = srv.vehicle.reported
    r, p, y = quat_to_euler_zyx(s.q_wxyz)
    w = s.omega_frd_rad_s
    return srv.mav.attitude_encode(srv.time_boot_ms(), r, p, y, w[0], w[1], w[2])


def attitude_quaternion(srv):
    s = srv.vehicle.reported
    q, w = s.q_wxyz, s.omega_frd_rad_s
    return srv.mav.attitude_quaternion_encode(
        srv.time_boot_ms(), q[0], q[1], q[2], q[3], w[0], w[1], w[2], [0.0, 0.0, 0.0, 0.0]
    )


def local_position_ned(srv):
    s = srv.vehicle.reported
    p, v = s.pos_ned_m, s.vel_ned_m_s
    return srv.mav.local_position_ned_encode(
        srv.time_boot_ms(), p[0], p[1], p[2] + srv.z_offset_m, v[0], v[1], v[2]
    )


def global_position_int(srv):
    s = srv.vehicle.reported
    lat, lon, alt = geodetic(srv)
    v = s.vel_ned_m_s
    hdg = math.degrees(quat_to_euler_zyx(s.q_wxyz)[2]) % 360.0
    return srv.mav.global_position_int_encode(
        srv.time_boot_ms(), int(lat * 1e7), int(lon * 1e7), int(alt * 1000),
        int(-s.pos_ned_m[2] * 1000), int(v[0] * 100), int(v[1] * 100), int(v[2] * 100),
        int(hdg * 100) % 36000,
    )


def attitude_target(srv):
    v = srv.vehicle
    return srv.mav.attitude_target_encode(srv.time_boot_ms(), _RATES_IGNORED, list(v._q_sp),
                                          0.0, 0.0, 0.0, v.thrust_setpoint)


def vfr_hud(srv):
    s = srv.vehicle.reported
    v = s.vel_ned_m_s
    hdg = int(math.degrees(quat_to_euler_zyx(s.q_wxyz)[2]) % 360.0)
    gs = math.hypot(v[0], v[1])
    return srv.mav.vfr_hud_encode(gs, gs, hdg, int(srv.vehicle.thrust_setpoint * 100),
                                  HOME_ALT_M - s.pos_ned_m[2], -v[2])


def timesync(srv):
    return srv.mav.timesync_encode(0, int(srv.t_s * 1e9))


def altitude(srv):
    z = srv.vehicle.reported.pos_ned_m[2]
    amsl = HOME_ALT_M - z
    local = -(z + srv.z_offset_m)
    return srv.mav.altitude_encode(srv.time_usec(), amsl, amsl, local, -z, math.nan, -z)


def battery_status(srv):
    cells = [4050] * 4 + [65535] * 6
    return srv.mav.battery_status_encode(0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO, 2500,
                                         cells, 1000, -1, -1, 90, 0, 1, [0, 0, 0, 0], 0, 0)


def estimator_status(srv):
    flags = _EST_READY if srv.cmdr.ready else _EST_BOOTING
    return srv.mav.estimator_status_encode(srv.time_usec(), flags, 0.1, 0.1, 0.1, 0.1, 0.0, 0.0, 0.5, 0.8)


def home_position(srv):
    if not srv.cmdr.ready:
        return None
    return srv.mav.home_position_encode(
        int(HOME_LAT_DEG * 1e7), int(HOME_LON_DEG * 1e7), int(HOME_ALT_M * 1000),
        0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, srv.time_usec(),
    )


def extended_sys_state(srv):
    return srv.mav.extended_sys_state_encode(M.MAV_VTOL_STATE_UNDEFINED, srv.cmdr.landed_state)


def odometry(srv):
    s = srv.vehicle.reported
    p, q, w = s.pos_ned_m, s.q_wxyz, s.omega_frd_rad_s
    v_body = quat_to_rotmat(q).T @ s.vel_ned_m_s  # PX4 sends body-frame velocity (BODY_FRD)
    nan21 = [math.nan] * 21
    return srv.mav.odometry_encode(
        srv.time_usec(), M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_FRD, p[0], p[1], p[2] + srv.z_offset_m,
        list(q), v_body[0], v_body[1], v_body[2], w[0], w[1], w[2], nan21, nan21, 0,
        M.MAV_ESTIMATOR_TYPE_NAIVE, 100,
    )


def highres_imu(srv):
    s = srv.vehicle.state
    r = quat_to_rotmat(s.q_wxyz)
    f = r.T @ (np.asarray(s.accel_ned_m_s2) - np.array([0.0, 0.0, srv.vehicle.airframe.g_m_s2]))
    w = s.omega_frd_rad_s
    imu = srv.vehicle.airframe.imu_noise
    if imu is not None:
        # The simulated sensors' white noise (armed set while the rotors give thrust).
        on = float(np.sum(s.rotor_thrust_n)) > 0.0
        f = f + np.array(imu.accel_std_m_s2 if on else imu.accel_std_idle_m_s2) * srv._imu_rng.standard_normal(3)
        w = w + np.array(imu.gyro_std_rad_s if on else imu.gyro_std_idle_rad_s) * srv._imu_rng.standard_normal(3)
    return srv.mav.highres_imu_encode(
        srv.time_usec(), f[0], f[1], f[2], w[0], w[1], w[2], 0.2, 0.0, 0.4, 955.0, 0.0,
        HOME_ALT_M - s.pos_ned_m[2], 25.0, 0x1FFF, 0,
    )


def autopilot_version(srv):
    caps = APM_CAPABILITIES if srv.ardupilot else PX4_CAPABILITIES
    return srv.mav.autopilot_version_encode(
        caps, PX4_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 1, [0] * 18
    )


# name -> (message id, PX4 onboard-mode default rate [Hz] or 0 for off by default, encoder)
STREAMS: dict[str, tuple[int, float, Callable]] = {
    "HEARTBEAT": (M.MAVLINK_MSG_ID_HEARTBEAT, 1.0, heartbeat),
    "SYS_STATUS": (M.MAVLINK_MSG_ID_SYS_STATUS, 5.0, sys_status),
    "SYSTEM_TIME": (M.MAVLINK_MSG_ID_SYSTEM_TIME, 1.0, system_time),
    "ATTITUDE": (M.MAVLINK_MSG_ID_ATTITUDE, 100.0, attitude),
    "ATTITUDE_QUATERNION": (M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, 50.0, attitude_quaternion),
    "LOCAL_POSITION_NED": (M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 30.0, local_position_ned),
    "GLOBAL_POSITION_INT": (M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 50.0, global_position_int),
    "ATTITUDE_TARGET": (M.MAVLINK_MSG_ID_ATTITUDE_TARGET, 10.0, attitude_target),
    "VFR_HUD": (M.MAVLINK_MSG_ID_VFR_HUD, 10.0, vfr_hud),
    "TIMESYNC": (M.MAVLINK_MSG_ID_TIMESYNC, 10.0, timesync),
    "ALTITUDE": (M.MAVLINK_MSG_ID_ALTITUDE, 10.0, altitude),
    "BATTERY_STATUS": (M.MAVLINK_MSG_ID_BATTERY_STATUS, 0.5, battery_status),
    "ESTIMATOR_STATUS": (M.MAVLINK_MSG_ID_ESTIMATOR_STATUS, 1.0, estimator_status),
    "HOME_POSITION": (M.MAVLINK_MSG_ID_HOME_POSITION, 0.5, home_position),
    "EXTENDED_SYS_STATE": (M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 5.0, extended_sys_state),
    "ODOMETRY": (M.MAVLINK_MSG_ID_ODOMETRY, 30.0, odometry),
    # PX4's onboard mode streams it at 50 Hz (mavlink.md 8.1)
    "HIGHRES_IMU": (M.MAVLINK_MSG_ID_HIGHRES_IMU, 50.0, highres_imu),
    # sent on request only (REQUEST_MESSAGE / REQUEST_AUTOPILOT_CAPABILITIES), never streamed
    "AUTOPILOT_VERSION": (M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0.0, autopilot_version),
}
# The default PX4 streams (name -> (id, rate)), as before, and the on-request ones (name -> id).
PX4_STREAMS: dict[str, tuple[int, float]] = {n: (i, hz) for n, (i, hz, _) in STREAMS.items() if hz > 0}
OPTIONAL_STREAMS: dict[str, int] = {n: i for n, (i, hz, _) in STREAMS.items() if hz == 0}
ENCODERS: dict[str, Callable] = {n: f for n, (_, _, f) in STREAMS.items()}
# ArduPilot streams only what is asked for; a client sees HEARTBEAT and a few others [interval s].
ARDUPILOT_DEFAULT_INTERVALS_S = {"HEARTBEAT": 1.0, "ATTITUDE": 0.25, "LOCAL_POSITION_NED": 0.25,
                                 "SYS_STATUS": 1.0}
