"""ArduCopter-like commander of the plant (GUIDED / GUIDED_NOGPS attitude setpoints, LAND,
BRAKE), as ArduCopter 4.x behaves in SITL (mavlink.md section 8.2)."""

from __future__ import annotations

import math

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as M

from sitl_plant.autopilot import PositionSetpoint
from sitl_plant.commander.base import ACCEPTED, DENIED, FAILED, THRUST_BODY_SET
from sitl_plant.commander.px4 import Commander
from sitl_plant.rotations import quat_to_euler_zyx
from sitl_plant.vehicle import SimVehicle

# The ArduCopter modes the plant knows, numbered as pymavlink's ArduCopter mode table.
_KNOWN = ("STABILIZE", "ACRO", "ALT_HOLD", "AUTO", "GUIDED", "LOITER", "RTL", "LAND", "POSHOLD",
          "BRAKE", "GUIDED_NOGPS")
APM_MODES = {name: num for num, name in mavutil.mode_mapping_acm.items() if name in _KNOWN}
_APM_BY_CODE = {v: k for k, v in APM_MODES.items()}


class ArduCommander(Commander):
    """ArduCopter-like commander: GUIDED / GUIDED_NOGPS attitude setpoints, LAND, BRAKE.

    Differences from PX4 that a client sees: HEARTBEAT autopilot 3 with ArduCopter mode
    numbers; SET_ATTITUDE_TARGET only in GUIDED (4) or GUIDED_NOGPS (20), with ``thrust`` a
    climb-rate request (0.5 holds, ``(t - 0.5) * 2 * WPNAV_SPEED_UP`` up,
    ``(0.5 - t) * 2 * WPNAV_SPEED_DN`` down) unless ``GUID_OPTIONS`` bit 3 (8) makes it the
    collective thrust (with ArduCopter's angle boost, ``ATC_ANGLE_BOOST``); after
    ``GUID_TIMEOUT`` without setpoints it levels and holds altitude;
    no offboard-loss failsafe; NAV_TAKEOFF param7 is the altitude above home; auto-disarm after
    ``DISARM_DELAY`` on the ground; LAND disarms on touchdown.
    """

    autopilot = "ardupilot"

    def __init__(self, vehicle: SimVehicle, ready_after_s: float = 4.5) -> None:
        super().__init__(vehicle, ready_after_s)
        vehicle.set_autopilot("ardupilot")
        self.mode = "STABILIZE"
        self._vz_int = 0.0
        self._ap_takeoff = False

    def custom_mode(self) -> int:
        return APM_MODES[self.mode]

    def base_mode(self) -> int:
        b = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
        if self.mode in ("GUIDED", "GUIDED_NOGPS", "AUTO", "RTL", "LAND", "BRAKE"):
            b |= M.MAV_MODE_FLAG_GUIDED_ENABLED
        if self.armed:
            b |= M.MAV_MODE_FLAG_SAFETY_ARMED
        return b

    def cmd_set_mode(self, base_mode: float, custom_main: float, custom_sub: float) -> int:
        self.counters["commands"] += 1
        try:
            num = int(custom_main)
        except (TypeError, ValueError):
            return DENIED
        name = _APM_BY_CODE.get(num)
        if name is None:
            return DENIED
        return self.set_mode(name)

    def set_mode(self, name: str) -> int:
        if name in ("AUTO", "RTL", "ACRO"):
            return FAILED
        if name == "LAND":
            return self.cmd_land()
        self._enter(name)
        return ACCEPTED

    def cmd_arm(self, arm: bool, force: bool = False) -> int:
        self.counters["commands"] += 1
        if arm:
            if self.armed:
                return ACCEPTED
            if not force and (not self.ready or self.mode in ("AUTO", "LAND", "BRAKE")):
                self._event("PreArm: EKF not ready" if not self.ready else "Arm: mode not armable", M.MAV_SEVERITY_WARNING)
                return FAILED
            self._arm()
            return ACCEPTED
        if not self.armed:
            return ACCEPTED
        if self.in_air and not force:
            return FAILED
        self._disarm("Disarming motors")
        return ACCEPTED

    def cmd_takeoff(self, alt_rel_m: float, home_alt_amsl_m: float = 0.0) -> int:
        self.counters["commands"] += 1
        if not self.armed or self.mode != "GUIDED" or self.in_air:
            return FAILED
        if not (math.isfinite(alt_rel_m) and alt_rel_m > 0):
            return DENIED
        self._takeoff_alt_ned_m = -alt_rel_m
        self._hold_here()
        self._ap_takeoff = True
        return ACCEPTED

    def on_attitude_target(self, type_mask: int, q_wxyz, rates_frd, thrust: float, thrust_body=None) -> bool:
        if self.mode not in ("GUIDED", "GUIDED_NOGPS") or type_mask & M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE:
            return False
        if not type_mask & M.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE:
            q = np.asarray(q_wxyz, dtype=float)
            if not np.all(np.isfinite(q)) or abs(math.sqrt(float(q @ q)) - 1.0) > 1e-3:
                return False
        ok = super().on_attitude_target(type_mask & ~THRUST_BODY_SET, q_wxyz, rates_frd, thrust)
        sp = self.sp
        if ok and self.armed and not self._thrust_of_is_climb() and sp.kind == "attitude" \
                and not getattr(self, "_ap_takeoff", False):
            # GUID_OPTIONS 8: ArduCopter's 400 Hz loop takes the target at once (no climb-rate
            # controller in between), as PX4 does in OFFBOARD.
            self.vehicle.set_attitude_target(sp.q_wxyz, self._angle_boost(sp.thrust), sp.yaw_rate_rad_s)
        return ok

    def _angle_boost(self, thrust: float) -> float:
        """ArduCopter's ATC_ANGLE_BOOST on a collective thrust (AC_AttitudeControl_Multi::
        get_throttle_boosted): divided by cos(tilt) of the current attitude estimate (cos held
        at 0.5 and above), faded to zero when near inverted; mavlink.md 8.2 saw it on."""
        t = min(max(thrust, 0.0), 1.0)
        if not self.params.get("ATC_ANGLE_BOOST", 1):
            return t
        q = self.vehicle.reported.q_wxyz
        cos_tilt = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])
        inverted = min(max(10.0 * cos_tilt, 0.0), 1.0)
        return min(max(t * inverted / min(max(cos_tilt, 0.5), 1.0), 0.0), 1.0)

    def on_position_target(self, type_mask: int, frame: int, pos, vel, yaw: float) -> bool:
        if self.mode != "GUIDED":
            return False
        return super().on_position_target(type_mask, frame, pos, vel, yaw)

    def _enter(self, name: str) -> None:
        self._ap_takeoff = False
        self._vz_int = 0.0
        super()._enter(name)

    def _supervise(self) -> None:
        if not self._airborne and self.t_s - self._t_armed > self.params.get("DISARM_DELAY", 10.0) > 0:
            if not self._takeoff_detected:
                self._disarm("Disarming motors: auto disarm")

    def _control(self, dt_s: float) -> None:
        v = self.vehicle
        s = v.state
        guided = self.mode in ("GUIDED", "GUIDED_NOGPS")
        if guided and getattr(self, "_ap_takeoff", False):
            hold = self._hold_sp
            target = np.array([hold.pos_ned_m[0], hold.pos_ned_m[1], self._takeoff_alt_ned_m])
            self._fly_position(PositionSetpoint(target, np.zeros(3), hold.yaw_rad), dt_s)
            if abs(target[2] - s.pos_ned_m[2]) < 0.1:
                self._ap_takeoff = False
                self._hold_sp = PositionSetpoint(target, np.zeros(3), hold.yaw_rad)
                self.sp = None
            return
        if guided and self.sp is not None:
            sp = self.sp
            timeout = self.params.get("GUID_TIMEOUT", 3.0)
            fresh = self.t_s - sp.t_s <= timeout
            if sp.kind == "position":  # position targets persist in GUIDED
                yaw = sp.yaw_rad if math.isfinite(sp.yaw_rad) else quat_to_euler_zyx(s.q_wxyz)[2]
                self._fly_position(PositionSetpoint(sp.pos_ned_m, sp.vel_ned_m_s, yaw), dt_s)
                return
            if not fresh:
                # GUID_TIMEOUT: level roll/pitch, keep yaw, climb rate 0.
                yaw = quat_to_euler_zyx(s.q_wxyz)[2]
                q_lvl = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
                v.set_attitude_target(q_lvl, self._climb_thrust(0.0, q_lvl, dt_s))
                return
            if sp.kind == "rates":
                v.set_rate_target(sp.rates_frd_rad_s, self._thrust_of(sp.thrust, None, dt_s))
                return
            v.set_attitude_target(sp.q_wxyz, self._thrust_of(sp.thrust, sp.q_wxyz, dt_s), sp.yaw_rate_rad_s)
            if self._thrust_of_is_climb() and sp.thrust > 0.5:
                self._takeoff_detected = True
            return
        if not self.in_air and s.on_ground:
            v.set_attitude_target(s.q_wxyz, 0.0)
            return
        hold = self._hold_sp
        if self.mode == "LAND":
            target = np.array([hold.pos_ned_m[0], hold.pos_ned_m[1], math.nan])
            vz = self.params.get("LAND_SPEED", 50.0) / 100.0
            self._fly_position(PositionSetpoint(target, np.zeros(3), hold.yaw_rad, vz), dt_s)
            return
        self._fly_position(hold, dt_s)

    def _spoolup_s(self) -> float:
        return 0.0  # ArduCopter's arming delay and spool-up are the airframe's (ArmingModel)

    def _thrust_of_is_climb(self) -> bool:
        return not (int(self.params.get("GUID_OPTIONS", 0)) & 8)

    def _thrust_of(self, thrust: float, q, dt_s: float) -> float:
        if not self._thrust_of_is_climb():
            return self._angle_boost(thrust)
        t = min(max(thrust, 0.0), 1.0)
        if t >= 0.5:
            climb = (t - 0.5) * 2.0 * self.params.get("WPNAV_SPEED_UP", 250.0) / 100.0
        else:
            climb = -(0.5 - t) * 2.0 * self.params.get("WPNAV_SPEED_DN", 150.0) / 100.0
        return self._climb_thrust(climb, q if q is not None else self.vehicle.state.q_wxyz, dt_s)

    def _climb_thrust(self, climb_m_s: float, q, dt_s: float) -> float:
        s = self.vehicle.state
        if s.on_ground and climb_m_s <= 0.0:
            self._vz_int = 0.0
            return 0.0
        g = self.vehicle.airframe.g_m_s2
        hover = self.params["MPC_THR_HOVER"]
        err = -climb_m_s - float(self.vehicle.reported.vel_ned_m_s[2])
        self._vz_int = min(max(self._vz_int + 2.0 * err * dt_s, -g), g)
        acc = 4.0 * err + self._vz_int
        # Angle boost: keep the vertical thrust share when tilted.
        r22 = 1 - 2 * (q[1] * q[1] + q[2] * q[2])
        return min(max(hover * (1.0 - acc / g) / max(r22, 0.5), 0.0), 1.0)

    def _land_detector(self) -> None:
        was_landing = self.mode == "LAND" and self._airborne
        super()._land_detector()
        if was_landing and self.armed and self.vehicle.land_detector.landed:
            self._disarm("Disarming motors: landed")

