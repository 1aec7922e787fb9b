"""Flight modes, arming and offboard rules of the plant, as PX4 v1.16 (and ArduCopter) behave.

The commander sits between the MAVLink server and :class:`~sitl_plant.vehicle.SimVehicle`: the
server hands it decoded commands and setpoints, it answers with MAV_RESULT codes and flies the
vehicle in plant time. No sockets, no clocks: every time here is plant time.

PX4 rules implemented (mavlink.md section 8.1, measured on PX4 v1.16):

* arming is refused (TEMPORARILY_REJECTED) until the estimator is ready (``ready_after_s``);
* disarmed, OFFBOARD is accepted even without setpoints; arming in OFFBOARD needs a setpoint
  newer than ``COM_OF_LOSS_T``; armed in another mode, OFFBOARD without a fresh setpoint is
  TEMPORARILY_REJECTED and not remembered;
* SET_ATTITUDE_TARGET with thrust and SET_POSITION_TARGET_LOCAL_NED are proof of life; an
  attitude setpoint with THROTTLE_IGNORE and no thrust_body is not;
* in OFFBOARD, no setpoint for ``COM_OF_LOSS_T`` -> failsafe ``COM_OBL_RC_ACT`` (0: Position,
  which holds position);
* auto-disarm ``COM_DISARM_LAND`` after landing and ``COM_DISARM_PRFLT`` without takeoff;
* Position, Hold, Land and Takeoff fly with the built-in position controller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sitl_plant.autopilot import PositionControl, PositionSetpoint
from sitl_plant.rotations import quat_normalize, quat_to_euler_zyx
from sitl_plant.vehicle import SimVehicle

# MAV_RESULT
ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4
FORCE_MAGIC = 21196

# PX4 custom modes: name -> (main_mode, sub_mode)
PX4_MODES = {
    "MANUAL": (1, 0),
    "ALTCTL": (2, 0),
    "POSCTL": (3, 0),
    "READY": (4, 1),
    "TAKEOFF": (4, 2),
    "HOLD": (4, 3),
    "MISSION": (4, 4),
    "RTL": (4, 5),
    "LAND": (4, 6),
    "ACRO": (5, 0),
    "OFFBOARD": (6, 0),
    "STABILIZED": (7, 0),
}
_PX4_BY_CODE = {v: k for k, v in PX4_MODES.items()}

# ArduCopter mode numbers
APM_MODES = {
    "STABILIZE": 0, "ACRO": 1, "ALT_HOLD": 2, "AUTO": 3, "GUIDED": 4, "LOITER": 5, "RTL": 6,
    "LAND": 9, "POSHOLD": 16, "BRAKE": 17, "GUIDED_NOGPS": 20,
}
_APM_BY_CODE = {v: k for k, v in APM_MODES.items()}

# landed_state (MAV_LANDED_STATE)
UNDEFINED, ON_GROUND, IN_AIR, TAKEOFF_STATE, LANDING_STATE = 0, 1, 2, 3, 4


def px4_custom_mode(main_mode: int, sub_mode: int = 0) -> int:
    """HEARTBEAT ``custom_mode`` of a PX4 mode: ``(sub_mode << 24) | (main_mode << 16)``."""
    return (sub_mode << 24) | (main_mode << 16)


@dataclass
class OffboardSetpoint:
    """Latest offboard setpoint (NED/FRD) and its plant receive time [s]."""

    t_s: float
    kind: str  # "attitude", "rates" or "position"
    q_wxyz: np.ndarray | None = None
    rates_frd_rad_s: np.ndarray | None = None
    thrust: float = 0.0
    pos_ned_m: np.ndarray | None = None
    vel_ned_m_s: np.ndarray | None = None
    yaw_rad: float = math.nan
    yaw_rate_rad_s: float = 0.0


class Commander:
    """PX4-like commander (modes, arming, offboard gating, failsafe, land detection).

    Parameters
    ----------
    vehicle : SimVehicle
        The vehicle to fly; its parameter table is shared.
    ready_after_s : float
        Plant time after boot at which the estimator is ready (PREARM_CHECK, home set) [s].
    """

    autopilot = "px4"

    def __init__(self, vehicle: SimVehicle, ready_after_s: float = 4.5) -> None:
        self.vehicle = vehicle
        self.params = vehicle.params
        self.ready_after_s = ready_after_s
        self.pos_ctrl = PositionControl(self.params, vehicle.airframe.g_m_s2)
        self.mode = "POSCTL"
        self.mode_before_land: str | None = None
        self.armed = False
        self.failsafe = False
        self.sp: OffboardSetpoint | None = None
        self.landed_state = ON_GROUND
        self.events: list[tuple[int, str]] = []  # (MAV_SEVERITY, text) for STATUSTEXT
        self._hold_sp: PositionSetpoint | None = None
        self._t_armed = 0.0
        self._airborne = False  # left the ground since arming
        self._takeoff_detected = False
        self._t_contact = 0.0  # plant time since which the body rests on the ground
        self._takeoff_alt_ned_m = 0.0
        self.counters = {"setpoints": 0, "commands": 0}
        self.control_dt_s = 0.01
        self._next_ctrl_t = 0.0

    # ------------------------------------------------------------------ state
    @property
    def t_s(self) -> float:
        """Plant time [s]."""
        return self.vehicle.t_s

    @property
    def ready(self) -> bool:
        """Estimator ready: PREARM_CHECK set, home valid, arming allowed."""
        return self.t_s >= self.ready_after_s

    @property
    def in_air(self) -> bool:
        """Land detector: not resting on the ground."""
        return self.landed_state in (IN_AIR, TAKEOFF_STATE, LANDING_STATE)

    def setpoint_fresh(self) -> bool:
        """A proof-of-life setpoint younger than ``COM_OF_LOSS_T``."""
        return self.sp is not None and (self.t_s - self.sp.t_s) <= self.params["COM_OF_LOSS_T"]

    def custom_mode(self) -> int:
        """HEARTBEAT ``custom_mode``."""
        main, sub = PX4_MODES[self.mode]
        return px4_custom_mode(main, sub)

    def base_mode(self) -> int:
        """HEARTBEAT ``base_mode``: CUSTOM_MODE_ENABLED | armed | HIL | STABILIZE | AUTO+GUIDED."""
        b = 1 | 32  # custom mode enabled, HIL (PX4 SITL sets it)
        if self.armed:
            b |= 128
        if self.mode in ("MANUAL", "ALTCTL", "POSCTL", "ACRO", "STABILIZED"):
            b |= 64 | 16
        else:
            b |= 4 | 8 | 16
        return b

    def system_status(self) -> int:
        """MAV_STATE: STANDBY 3, ACTIVE 4, CRITICAL 5 (armed in failsafe)."""
        if not self.armed:
            return 3
        return 5 if self.failsafe else 4

    def mode_name(self) -> str:
        """Human-readable mode."""
        return self.mode

    def _event(self, text: str, severity: int = 6) -> None:
        self.events.append((severity, text))

    # ------------------------------------------------------------------ commands
    def cmd_arm(self, arm: bool, force: bool = False) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM; returns MAV_RESULT."""
        self.counters["commands"] += 1
        if arm:
            if self.armed:
                return ACCEPTED
            if not force:
                if not self.ready:
                    self._event("Arming denied: system not ready (estimator initializing)", 4)
                    return TEMPORARILY_REJECTED
                if self.mode == "OFFBOARD" and not self.setpoint_fresh():
                    self._event("Arming denied: offboard control signal lost", 4)
                    return TEMPORARILY_REJECTED
                if self.mode in ("MANUAL", "ACRO", "STABILIZED", "MISSION", "RTL"):
                    return TEMPORARILY_REJECTED
            self._arm()
            return ACCEPTED
        if not self.armed:
            return ACCEPTED
        if self.in_air and not force:
            self._event("Disarming denied: not landed", 4)
            return TEMPORARILY_REJECTED
        self._disarm("Disarmed by external command")
        return ACCEPTED

    def _arm(self) -> None:
        self.armed = True
        self.failsafe = False
        self._t_armed = self.t_s
        self._airborne = not self.vehicle.state.on_ground
        self._takeoff_detected = self._airborne
        self.vehicle.arm()
        self.pos_ctrl.reset()
        self._hold_here()
        self._event("Armed by external command")

    def _disarm(self, why: str) -> None:
        self.armed = False
        self.failsafe = False
        self.vehicle.disarm()
        self._event(why)
        if why == "Disarmed by landing" and self.mode_before_land == "OFFBOARD":
            # PX4 shows the last user-selected mode again once disarmed after NAV_LAND.
            self.mode = "OFFBOARD"
        self.mode_before_land = None

    def cmd_set_mode(self, base_mode: float, custom_main: float, custom_sub: float) -> int:
        """MAV_CMD_DO_SET_MODE (param1 base_mode, param2 main, param3 sub); returns MAV_RESULT."""
        self.counters["commands"] += 1
        try:
            b, main, sub = int(base_mode), int(custom_main), int(custom_sub or 0)
        except (TypeError, ValueError):
            return DENIED
        if not b & 1:
            return DENIED
        name = _PX4_BY_CODE.get((main, sub))
        if name is None and main in (1, 2, 3, 5, 6, 7):
            name = _PX4_BY_CODE.get((main, 0))
        if name is None:
            return DENIED
        return self.set_mode(name)

    def set_mode(self, name: str) -> int:
        """Switch to a mode by name, applying PX4's requirements; returns MAV_RESULT."""
        if name in ("MANUAL", "ACRO", "STABILIZED"):
            self._event(f"Switching to {name} is currently not available (no manual control)", 4)
            return TEMPORARILY_REJECTED
        if name in ("MISSION", "RTL", "READY"):
            self._event(f"Switching to {name} is currently not available", 4)
            return TEMPORARILY_REJECTED
        if name == "OFFBOARD" and self.armed and not self.setpoint_fresh():
            self._event("Switching to Offboard is currently not available", 4)
            return TEMPORARILY_REJECTED
        if name == "TAKEOFF":
            return self.cmd_takeoff(math.nan)
        if name == "LAND":
            return self.cmd_land()
        self._enter(name)
        return ACCEPTED

    def _enter(self, name: str) -> None:
        if name != self.mode and name != "OFFBOARD":
            self.pos_ctrl.reset()
        if name in ("POSCTL", "ALTCTL", "HOLD"):
            self._hold_here()
        self.mode = name
        self.failsafe = False

    def _hold_here(self) -> None:
        s = self.vehicle.reported
        yaw = quat_to_euler_zyx(s.q_wxyz)[2]
        self._hold_sp = PositionSetpoint(np.array(s.pos_ned_m), np.zeros(3), yaw)

    def cmd_takeoff(self, alt_amsl_m: float, home_alt_amsl_m: float = 0.0) -> int:
        """MAV_CMD_NAV_TAKEOFF (param7 AMSL altitude, NaN = MIS_TAKEOFF_ALT); returns MAV_RESULT."""
        self.counters["commands"] += 1
        if not self.armed or not self.ready:
            self._event("Takeoff denied: disarmed", 4)
            return TEMPORARILY_REJECTED
        if math.isfinite(alt_amsl_m):
            rel = alt_amsl_m - home_alt_amsl_m
        else:
            rel = self.params["MIS_TAKEOFF_ALT"]
        if not (0.5 <= rel <= 1000.0):
            return DENIED
        self._takeoff_alt_ned_m = -rel
        self._hold_here()
        self.mode = "TAKEOFF"
        self.failsafe = False
        self._event("Takeoff detected" if self._airborne else "Taking off")
        return ACCEPTED

    def cmd_land(self) -> int:
        """MAV_CMD_NAV_LAND; PX4 always accepts it."""
        self.counters["commands"] += 1
        if self.mode != "LAND":
            self.mode_before_land = self.mode
        self._hold_here()
        self.mode = "LAND"
        self.failsafe = False
        return ACCEPTED

    # ------------------------------------------------------------------ setpoints
    def on_attitude_target(
        self, type_mask: int, q_wxyz, rates_frd, thrust: float, thrust_body=None
    ) -> bool:
        """SET_ATTITUDE_TARGET (PX4 semantics); returns True when it counted as proof of life."""
        ignore_att = bool(type_mask & 128)
        rates_given = not (type_mask & 1) and not (type_mask & 2)
        if type_mask & 32:
            # THRUST_BODY_SET: PX4 reads thrust_body (FRD, MC: -z); absent field reads as zero.
            tb = thrust_body if thrust_body is not None else (0.0, 0.0, 0.0)
            thr = -float(tb[2])
        elif type_mask & 64:
            return False  # throttle ignored without thrust_body: not a proof of life (PX4#27627)
        else:
            thr = float(thrust)
        if not math.isfinite(thr):
            return False
        if not ignore_att:
            q = np.asarray(q_wxyz, dtype=float)
            if not np.all(np.isfinite(q)) or float(q @ q) < 1e-6:
                return False
            sp = OffboardSetpoint(self.t_s, "attitude", q_wxyz=quat_normalize(q), thrust=thr)
            if not (type_mask & 4) and math.isfinite(rates_frd[2]):
                sp.yaw_rate_rad_s = float(rates_frd[2])
        elif rates_given:
            sp = OffboardSetpoint(
                self.t_s, "rates", rates_frd_rad_s=np.nan_to_num(np.asarray(rates_frd, float)), thrust=thr
            )
        else:
            return False
        self.sp = sp
        self.counters["setpoints"] += 1
        if self.armed and self.mode == "OFFBOARD":
            # PX4 publishes the setpoint on receipt; the rate loop sees it at once.
            if sp.kind == "attitude":
                self.vehicle.set_attitude_target(sp.q_wxyz, sp.thrust, sp.yaw_rate_rad_s)
            else:
                self.vehicle.set_rate_target(sp.rates_frd_rad_s, sp.thrust)
        return True

    def on_position_target(self, type_mask: int, frame: int, pos, vel, yaw: float) -> bool:
        """SET_POSITION_TARGET_LOCAL_NED (LOCAL_NED frame); returns True when accepted."""
        if frame not in (1,) or type_mask & 512:
            return False
        p = np.array([math.nan if type_mask & (1 << i) else float(pos[i]) for i in range(3)])
        v = np.array([math.nan if type_mask & (8 << i) else float(vel[i]) for i in range(3)])
        if np.all(np.isnan(p)) and np.all(np.isnan(v)):
            return False
        yaw_sp = math.nan if type_mask & 1024 else float(yaw)
        self.sp = OffboardSetpoint(self.t_s, "position", pos_ned_m=p, vel_ned_m_s=v, yaw_rad=yaw_sp)
        self.counters["setpoints"] += 1
        return True

    # ------------------------------------------------------------------ time
    def step(self, dt_s: float) -> None:
        """Advance ``dt_s`` [s] in whole physics steps; modes, failsafes and the position loop run
        every ``control_dt_s`` of plant time (100 Hz, PX4's position-control rate order)."""
        v = self.vehicle
        n = max(1, int(round(dt_s / v.dt_s)))
        for _ in range(n):
            if v.t_s + 1e-9 >= self._next_ctrl_t:
                self._next_ctrl_t = v.t_s + self.control_dt_s
                if self.armed:
                    self._supervise()
                    if self.armed:
                        self._control(self.control_dt_s)
                self._land_detector()
            v.advance(1)

    def _supervise(self) -> None:
        t = self.t_s
        if self.mode == "OFFBOARD" and not self.setpoint_fresh():
            act = int(self.params["COM_OBL_RC_ACT"])
            target = {0: "POSCTL", 1: "POSCTL", 2: "POSCTL", 3: "LAND", 4: "LAND", 5: "HOLD"}.get(act)
            self._event("Failsafe activated: offboard control lost", 3)
            if target is None:
                self._disarm("Disarmed by failsafe")
                return
            if target == "LAND":
                self.cmd_land()
            else:
                self._enter(target)
            self.failsafe = True
        if not self._airborne and not self._takeoff_detected:
            if t - self._t_armed > self.params["COM_DISARM_PRFLT"] > 0:
                self._disarm("Disarmed: no takeoff")

    def _control(self, dt_s: float) -> None:
        v = self.vehicle
        s = v.state
        if self.mode == "OFFBOARD" and self.sp is not None:
            sp = self.sp
            if sp.kind == "attitude":
                v.set_attitude_target(sp.q_wxyz, sp.thrust, sp.yaw_rate_rad_s)
                if sp.thrust >= 0.15:
                    self._takeoff_detected = True  # PX4 v1.16: 0.15 already trips takeoff
                return
            if sp.kind == "rates":
                v.set_rate_target(sp.rates_frd_rad_s, sp.thrust)
                if sp.thrust >= 0.15:
                    self._takeoff_detected = True
                return
            yaw = sp.yaw_rad if math.isfinite(sp.yaw_rad) else quat_to_euler_zyx(s.q_wxyz)[2]
            psp = PositionSetpoint(sp.pos_ned_m, sp.vel_ned_m_s, yaw)
            self._fly_position(psp, dt_s)
            return
        hold = self._hold_sp
        if hold is None:
            self._hold_here()
            hold = self._hold_sp
        if self.mode == "TAKEOFF":
            target = np.array([hold.pos_ned_m[0], hold.pos_ned_m[1], self._takeoff_alt_ned_m])
            tko = self.params["MPC_TKO_SPEED"]
            dz = target[2] - s.pos_ned_m[2]
            vz = -min(tko, max(0.3, -dz * self.params["MPC_Z_P"])) if dz < -0.05 else math.nan
            self._fly_position(PositionSetpoint(target, np.zeros(3), hold.yaw_rad, vz), dt_s)
            if abs(dz) < 0.1:
                self._hold_sp = PositionSetpoint(target, np.zeros(3), hold.yaw_rad)
                self.mode = "HOLD"
            return
        if self.mode == "LAND":
            target = np.array([hold.pos_ned_m[0], hold.pos_ned_m[1], math.nan])
            vz = self.params["MPC_LAND_SPEED"]
            self._fly_position(PositionSetpoint(target, np.zeros(3), hold.yaw_rad, vz), dt_s)
            return
        # POSCTL / ALTCTL / HOLD: hold the captured position; on the ground, stay idle.
        if not self.in_air and s.on_ground:
            v.set_attitude_target(s.q_wxyz, 0.0)
            return
        self._fly_position(hold, dt_s)

    def _fly_position(self, sp: PositionSetpoint, dt_s: float) -> None:
        s = self.vehicle.reported  # the autopilot's own loops fly on its estimate
        q, thrust = self.pos_ctrl.update(s.pos_ned_m, s.vel_ned_m_s, sp, dt_s)
        self.vehicle.set_attitude_target(q, thrust)

    def _land_detector(self) -> None:
        s = self.vehicle.state
        t = s.t_s
        if not s.on_ground:
            self._t_contact = t
            if self.armed:
                self._airborne = True
                self._takeoff_detected = True
        landed = s.on_ground and (t - self._t_contact) >= 0.5
        if not self.armed:
            self.landed_state = ON_GROUND if s.on_ground else IN_AIR
            return
        if landed:
            if self.in_air:
                self._event("Landing detected")
            self.landed_state = ON_GROUND
            if self._airborne and t - self._t_contact >= 0.5 + self.params["COM_DISARM_LAND"]:
                self._disarm("Disarmed by landing")
        elif self.mode == "TAKEOFF":
            self.landed_state = TAKEOFF_STATE
        elif self.mode == "LAND" and not s.on_ground:
            self.landed_state = LANDING_STATE
        elif not s.on_ground:
            self.landed_state = IN_AIR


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
        self.mode = "STABILIZE"
        self._vz_int = 0.0
        self._ap_takeoff = False

    def custom_mode(self) -> int:
        return APM_MODES[self.mode]

    def base_mode(self) -> int:
        b = 1 | 16  # custom mode enabled, stabilize enabled
        if self.mode in ("GUIDED", "GUIDED_NOGPS", "AUTO", "RTL", "LAND", "BRAKE"):
            b |= 8
        if self.armed:
            b |= 128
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
                self._event("PreArm: EKF not ready" if not self.ready else "Arm: mode not armable", 4)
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
        if self.mode not in ("GUIDED", "GUIDED_NOGPS") or type_mask & 64:
            return False
        if not type_mask & 128:
            q = np.asarray(q_wxyz, dtype=float)
            if not np.all(np.isfinite(q)) or abs(math.sqrt(float(q @ q)) - 1.0) > 1e-3:
                return False
        ok = super().on_attitude_target(type_mask & ~32, q_wxyz, rates_frd, thrust)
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
        s = self.vehicle.state
        if was_landing and self.armed and s.on_ground and self.t_s - self._t_contact >= 0.5:
            self._disarm("Disarming motors: landed")
