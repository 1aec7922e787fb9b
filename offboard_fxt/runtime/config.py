"""Runtime configuration: stream rate, step timeouts and the safety limits, validated at build.

Values come from the mission's ``safety`` and ``vehicle`` sections and from the command line.
Every field is declared with its :class:`~offboard_fxt.fieldspec.FieldSpec` (unit, range,
default) and checked by it; the safety limits' defaults and ranges are the mission's ``safety``
table's (``offboard_fxt.mission.fields.SAFETY``), so a flight without a mission section and a
mission that leaves a field out get the same limit. Every limit has a test asserting its exact
value.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass
from typing import Any

from offboard_fxt.fieldspec import flag_field, gain_field, number, spec_field, validate_fields
from offboard_fxt.mission import fields as _mission
from offboard_fxt.runtime.limits import MAX_STREAM_RATE_HZ, MIN_STREAM_RATE_HZ

__all__ = ["MAX_STREAM_RATE_HZ", "MIN_STREAM_RATE_HZ", "RuntimeConfig", "SafetyLimits"]


def _safety(name: str):
    """The mission safety table's spec of ``name`` (its default, unit and range)."""
    return dataclasses.replace(next(f for f in _mission.SAFETY if f.name == name), name="")


@dataclass(frozen=True)
class SafetyLimits:
    """What the safety supervisor enforces (issue: safety supervisor).

    Attributes
    ----------
    telemetry_timeout_s : float
        Largest state age, by vehicle time and by wall time scaled to vehicle time [s].
    max_tilt_rad : float
        Largest tilt of the commanded attitude; beyond it the command is saturated [rad].
    max_pos_error_m : float
        Position error beyond which the flight is aborted to hold [m].
    geofence : object with ``contains(p_enu_m) -> bool``, or None
        Flight volume relative to the arming position (the mission's box or cylinder); a breach
        means hold, then land.
    fault_action : str
        After a telemetry or error fault and the hold: ``hold`` (stay) or ``land``.
    """

    telemetry_timeout_s: float = spec_field(_safety("telemetry_timeout_s"))
    max_tilt_rad: float = spec_field(number(
        math.radians(_safety("max_tilt_deg").default), "rad",
        "Largest tilt of the commanded attitude.", min=0.0, max=math.pi / 2,
        min_inclusive=False, max_inclusive=False))
    max_pos_error_m: float = spec_field(_safety("max_position_error_m"))
    geofence: Any = None
    fault_action: str = spec_field(_safety("fault_action"))

    def __post_init__(self) -> None:
        validate_fields(self)


def _positive(default: float, unit: str, description: str):
    return gain_field(default, unit, description, min=0.0, min_inclusive=False)


@dataclass(frozen=True)
class RuntimeConfig:
    """Timing of the flight sequence.

    Step timeouts count vehicle time or wall time, whichever is larger, so they shrink with a
    faster plant yet still expire when telemetry stops.

    Attributes
    ----------
    setpoint_rate_hz : float
        Setpoint stream rate in vehicle time [Hz] (10..250).
    stream_before_offboard_s : float
        Stream this long before requesting offboard [s] (>= 1, the issue's rule).
    connect_timeout_s, ready_timeout_s, offboard_timeout_s, arm_timeout_s : float
        Step timeouts [s].
    land_timeout_s : float
        From the landing command to disarmed [s].
    link_lost_s : float
        Nothing at all from the vehicle (no heartbeat, no state) for this long, in any phase
        (landing and hold included), ends the flight as "link lost" [wall s]. Heartbeats come at
        1 Hz or more, so 3 s is two lost in a row plus margin.
    rate_feedforward : bool
        Send the controller's body-rate feed-forward (type_mask 0) instead of type_mask 7.
    settle_band_m : float
        Band of the settle-time metric [m].
    status_period_s : float
        Wall period of the live status line [s].
    prepare_timeout_s : float
        Longest wait for the link's preparation (stream requests answered) after connect [wall s].
    poll_period_s : float
        Longest wait for a message in one loop tick; bounds the loop's latency to a new state
        and to a due setpoint [wall s].
    retry_period_s : float
        At most one retry of a refused hold or land command per this period [wall s].
    hold_confirm_s : float
        In HOLD, time the confirmed hold must last before the flight ends there or lands
        [vehicle s, wall s before the first timestamp].
    hold_fresh_s : float
        In HOLD, landing is commanded only if the newest state is younger than this, so a
        vehicle that stopped talking is not sent a land it cannot acknowledge [wall s].
    hold_retry_window_s : float
        A refused hold is retried only this long after entering HOLD [s].
    hold_timeout_s : float
        HOLD not confirmed within this long ends the flight as failed [s].
    disarm_after_landed_s : float
        After landing, on the ground this long (vehicle time, scaled from wall time by the
        speed factor) without the autopilot disarming, we send disarm [s].
    touchdown_thrust : float
        Normalized thrust sent with the level attitude from the touchdown to the disarm [0, 1]
        (0.05, at most 0.08). Below every land detector's low-thrust limit (PX4: MPC_MANTHR_MIN
        0.08 + 0.01 in attitude mode; ArduCopter: its throttle's lower limit), so the landing
        completes and disarms, but not zero: at zero collective thrust the rate loop has no
        torque, and on a ground that does not hold the attitude (PX4 SIH's) the rate the vehicle
        touched down with turns it on: 0.3 rad/s became 15 deg in 2 s, 40 deg after a real
        descent in the plant; at 0.05 it stays within 1 deg.
    """

    setpoint_rate_hz: float = gain_field(50.0, "Hz", "Setpoint stream rate (vehicle time).",
                                         min=MIN_STREAM_RATE_HZ, max=MAX_STREAM_RATE_HZ)
    stream_before_offboard_s: float = gain_field(1.0, "s", "Stream before requesting offboard.",
                                                 min=1.0)
    connect_timeout_s: float = _positive(15.0, "s", "Connect timeout.")
    ready_timeout_s: float = _positive(60.0, "s", "Timeout of the vehicle's readiness.")
    offboard_timeout_s: float = _positive(5.0, "s", "Offboard request timeout.")
    arm_timeout_s: float = _positive(5.0, "s", "Arm timeout.")
    land_timeout_s: float = _positive(60.0, "s", "From the landing command to disarmed.")
    # the mission's telemetry timeout is bounded by this (a longer one would never act)
    link_lost_s: float = _positive(_mission.TELEMETRY_TIMEOUT_MAX_S, "s",
                                   "Silence that ends the flight as link lost.")
    rate_feedforward: bool = flag_field(False, "Send the body-rate feed-forward.")
    settle_band_m: float = _positive(0.1, "m", "Band of the settle-time metric.")
    status_period_s: float = _positive(0.25, "s", "Period of the live status line.")
    prepare_timeout_s: float = _positive(5.0, "s", "Wait for the link's preparation.")
    poll_period_s: float = _positive(0.01, "s", "Longest wait for a message in one tick.")
    retry_period_s: float = _positive(1.0, "s", "Period of hold/land command retries.")
    hold_confirm_s: float = _positive(1.0, "s", "Confirmed hold time before ending or landing.")
    hold_fresh_s: float = _positive(1.0, "s", "Largest state age to command a landing in HOLD.")
    hold_retry_window_s: float = _positive(10.0, "s", "Window of hold retries.")
    hold_timeout_s: float = _positive(15.0, "s", "HOLD not confirmed within this fails.")
    disarm_after_landed_s: float = _positive(5.0, "s", "On the ground this long: send disarm.")
    touchdown_thrust: float = gain_field(0.05, "1", "Thrust sent level after touchdown.", min=0.0, max=0.08)

    def __post_init__(self) -> None:
        validate_fields(self)

    def as_dict(self) -> dict:
        """Plain dict for the log header."""
        return asdict(self)
