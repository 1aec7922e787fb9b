"""PX4 v1.16 commander of the plant: modes, arming, offboard gating, failsafe, land detection.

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
* Position, Hold, Land and Takeoff fly with the built-in position controller, which holds the
  thrust at idle for ``COM_SPOOLUP_TIME`` after arming (PX4's take-off spool-up);
* the landed state is the vehicle's land detector (:mod:`sitl_plant.detectors`: "not landed"
  once the thrust leaves idle, mavlink.md 8.4), and what its crash reaction says and does
  (lockdown, disarm) reaches the client as STATUSTEXT and HEARTBEAT.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as M

from sitl_plant.autopilot import PositionControl, PositionSetpoint, attitude_from_body_z
from sitl_plant.commander.base import (
    ACCEPTED,
    DENIED,
    IN_AIR,
    LANDING_STATE,
    ON_GROUND,
    TAKEOFF_STATE,
    TEMPORARILY_REJECTED,
    THRUST_BODY_SET,
    OffboardSetpoint,
)
from sitl_plant.rotations import quat_normalize, quat_to_euler_zyx
from sitl_plant.vehicle import SimVehicle

log = logging.getLogger(__name__)


def _log_level(severity: int) -> int:
    """The stdlib logging level of a MAV_SEVERITY."""
    if severity <= M.MAV_SEVERITY_ERROR:
        return logging.ERROR
    if severity == M.MAV_SEVERITY_WARNING:
        return logging.WARNING
    return logging.DEBUG if severity >= M.MAV_SEVERITY_DEBUG else logging.INFO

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



def attitude_from_yaw(yaw_rad: float) -> np.ndarray:
    """Level attitude (FRD -> NED) with heading ``yaw_rad``."""
    return attitude_from_body_z((0.0, 0.0, 1.0), yaw_rad)


def px4_custom_mode(main_mode: int, sub_mode: int = 0) -> int:
    """HEARTBEAT ``custom_mode`` of a PX4 mode: ``(sub_mode << 24) | (main_mode << 16)``."""
    return (sub_mode << 24) | (main_mode << 16)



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
        self._takeoff_detected = False  # the land detector said "not landed" since arming
        self._t_landed = 0.0  # plant time since which the land detector says landed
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
        b = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_HIL_ENABLED  # PX4 SITL sets HIL
        if self.armed:
            b |= M.MAV_MODE_FLAG_SAFETY_ARMED
        if self.mode in ("MANUAL", "ALTCTL", "POSCTL", "ACRO", "STABILIZED"):
            b |= M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
        else:
            b |= M.MAV_MODE_FLAG_AUTO_ENABLED | M.MAV_MODE_FLAG_GUIDED_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
        return b

    def system_status(self) -> int:
        """MAV_STATE: STANDBY 3, ACTIVE 4, CRITICAL 5 (armed in failsafe)."""
        if not self.armed:
            return M.MAV_STATE_STANDBY
        return M.MAV_STATE_CRITICAL if self.failsafe else M.MAV_STATE_ACTIVE

    def mode_name(self) -> str:
        """Human-readable mode."""
        return self.mode

    def _event(self, text: str, severity: int = M.MAV_SEVERITY_INFO) -> None:
        self.events.append((severity, text))
        log.log(_log_level(severity), "t=%.2f s %s: %s", self.t_s, self.autopilot, text)

    # ------------------------------------------------------------------ commands
    def cmd_arm(self, arm: bool, force: bool = False) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM; returns MAV_RESULT."""
        self.counters["commands"] += 1
        if arm:
            if self.armed:
                return ACCEPTED
            if not force:
                if not self.ready:
                    self._event("Arming denied: system not ready (estimator initializing)", M.MAV_SEVERITY_WARNING)
                    return TEMPORARILY_REJECTED
                if self.mode == "OFFBOARD" and not self.setpoint_fresh():
                    self._event("Arming denied: offboard control signal lost", M.MAV_SEVERITY_WARNING)
                    return TEMPORARILY_REJECTED
                if self.mode in ("MANUAL", "ACRO", "STABILIZED", "MISSION", "RTL"):
                    return TEMPORARILY_REJECTED
            self._arm()
            return ACCEPTED
        if not self.armed:
            return ACCEPTED
        if self.in_air and not force:
            self._event("Disarming denied: not landed", M.MAV_SEVERITY_WARNING)
            return TEMPORARILY_REJECTED
        self._disarm("Disarmed by external command")
        return ACCEPTED

    def _arm(self) -> None:
        self.armed = True
        self.failsafe = False
        self._t_armed = self.t_s
        self._airborne = not self.vehicle.state.on_ground
        self._takeoff_detected = self._airborne
        self._t_landed = self.t_s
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
        if not b & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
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
            self._event(f"Switching to {name} is currently not available (no manual control)", M.MAV_SEVERITY_WARNING)
            return TEMPORARILY_REJECTED
        if name in ("MISSION", "RTL", "READY"):
            self._event(f"Switching to {name} is currently not available", M.MAV_SEVERITY_WARNING)
            return TEMPORARILY_REJECTED
        if name == "OFFBOARD" and self.armed and not self.setpoint_fresh():
            self._event("Switching to Offboard is currently not available", M.MAV_SEVERITY_WARNING)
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
        if name != self.mode:
            log.info("t=%.2f s mode %s -> %s", self.t_s, self.mode, name)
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
            self._event("Takeoff denied: disarmed", M.MAV_SEVERITY_WARNING)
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
        ignore_att = bool(type_mask & M.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE)
        rates_given = not type_mask & (M.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                                         | M.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE)
        if type_mask & THRUST_BODY_SET:
            # THRUST_BODY_SET: PX4 reads thrust_body (FRD, MC: -z); absent field reads as zero.
            tb = thrust_body if thrust_body is not None else (0.0, 0.0, 0.0)
            thr = -float(tb[2])
        elif type_mask & M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE:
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
            if not (type_mask & M.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE) and math.isfinite(rates_frd[2]):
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
        if frame != M.MAV_FRAME_LOCAL_NED or type_mask & M.POSITION_TARGET_TYPEMASK_FORCE_SET:
            return False
        p = np.array([math.nan if type_mask & (M.POSITION_TARGET_TYPEMASK_X_IGNORE << i) else float(pos[i]) for i in range(3)])
        v = np.array([math.nan if type_mask & (M.POSITION_TARGET_TYPEMASK_VX_IGNORE << i) else float(vel[i]) for i in range(3)])
        if np.all(np.isnan(p)) and np.all(np.isnan(v)):
            return False
        yaw_sp = math.nan if type_mask & M.POSITION_TARGET_TYPEMASK_YAW_IGNORE else float(yaw)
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
            if v.events:
                for sev, text in v.events:
                    self._event(text, sev)
                v.events.clear()
            if self.armed and not v.armed:
                # the flight controller disarmed itself (crash reaction)
                self.armed = False
                self.failsafe = False
                self.mode_before_land = None

    def _supervise(self) -> None:
        t = self.t_s
        if self.mode == "OFFBOARD" and not self.setpoint_fresh():
            act = int(self.params["COM_OBL_RC_ACT"])
            target = {0: "POSCTL", 1: "POSCTL", 2: "POSCTL", 3: "LAND", 4: "LAND", 5: "HOLD"}.get(act)
            self._event("Failsafe activated: offboard control lost", M.MAV_SEVERITY_ERROR)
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
                v.climb_rate_control = False
                v.set_attitude_target(sp.q_wxyz, sp.thrust, sp.yaw_rate_rad_s)
                return
            if sp.kind == "rates":
                v.climb_rate_control = False
                v.set_rate_target(sp.rates_frd_rad_s, sp.thrust)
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
            if v.land_detector.landed:
                # landed: PX4's position controller idles the motors until the disarm
                v.set_attitude_target(s.q_wxyz, 0.0)
                return
            target = np.array([hold.pos_ned_m[0], hold.pos_ned_m[1], math.nan])
            vz = self.params["MPC_LAND_SPEED"]
            self._fly_position(PositionSetpoint(target, np.zeros(3), hold.yaw_rad, vz), dt_s)
            return
        # POSCTL / ALTCTL / HOLD: hold the captured position; on the ground, stay idle.
        if not self.in_air and s.on_ground:
            v.set_attitude_target(s.q_wxyz, 0.0)
            return
        self._fly_position(hold, dt_s)

    def _spoolup_s(self) -> float:
        """Time after arming during which PX4's take-off holds the thrust at idle [s]."""
        return float(self.params.get("COM_SPOOLUP_TIME", 0.0))

    def _fly_position(self, sp: PositionSetpoint, dt_s: float) -> None:
        v = self.vehicle
        v.climb_rate_control = True
        s = v.reported  # the autopilot's own loops fly on its estimate
        if self.t_s - self._t_armed < self._spoolup_s() and not self._airborne:
            # PX4's take-off waits for the motors to spool up: thrust idle, level
            self.pos_ctrl.reset()
            v.set_attitude_target(attitude_from_yaw(sp.yaw_rad if math.isfinite(sp.yaw_rad) else 0.0), 0.0)
            return
        q, thrust = self.pos_ctrl.update(s.pos_ned_m, s.vel_ned_m_s, sp, dt_s)
        v.set_attitude_target(q, thrust)

    def _land_detector(self) -> None:
        """The landed state from the vehicle's land detector, with PX4's take-off and landing
        states and its auto-disarm ``COM_DISARM_LAND`` after a landing that followed a take-off
        detection."""
        v = self.vehicle
        s = v.state
        t = s.t_s
        det = v.land_detector
        if not s.on_ground and self.armed:
            self._airborne = True
        if not self.armed:
            self.landed_state = ON_GROUND if s.on_ground else IN_AIR
            return
        if not det.landed:
            self._takeoff_detected = True
            self._t_landed = t
        if det.landed:
            self.landed_state = ON_GROUND
            if self._takeoff_detected and t - self._t_landed >= self.params["COM_DISARM_LAND"] > 0:
                self._disarm("Disarmed by landing")
        elif self.mode == "TAKEOFF":
            self.landed_state = TAKEOFF_STATE
        elif self.mode == "LAND" and not s.on_ground:
            self.landed_state = LANDING_STATE
        else:
            self.landed_state = IN_AIR
