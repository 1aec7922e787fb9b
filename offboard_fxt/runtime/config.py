"""Runtime configuration: stream rate, step timeouts and the safety limits, validated at build.

Values come from the mission's ``safety`` and ``vehicle`` sections and from the command line;
defaults are here, in one place. Every limit has a test asserting its exact value.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

MIN_STREAM_RATE_HZ = 10.0
"""The setpoint stream never runs slower than this while in offboard [Hz, vehicle time]."""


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

    telemetry_timeout_s: float = 0.5
    max_tilt_rad: float = math.radians(35.0)
    max_pos_error_m: float = 2.0
    geofence: Any = None
    fault_action: str = "hold"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.telemetry_timeout_s) and self.telemetry_timeout_s > 0):
            raise ValueError(f"telemetry_timeout_s must be positive, got {self.telemetry_timeout_s!r}")
        if not 0 < self.max_tilt_rad < math.pi / 2:
            raise ValueError(f"max_tilt_rad must be in (0, pi/2), got {self.max_tilt_rad!r}")
        if not self.max_pos_error_m > 0:
            raise ValueError(f"max_pos_error_m must be positive, got {self.max_pos_error_m!r}")
        if self.fault_action not in ("hold", "land"):
            raise ValueError(f"fault_action must be hold or land, got {self.fault_action!r}")


@dataclass(frozen=True)
class RuntimeConfig:
    """Timing of the flight sequence.

    Step timeouts count vehicle time or wall time, whichever is larger, so they shrink with a
    faster plant yet still expire when telemetry stops.

    Attributes
    ----------
    setpoint_rate_hz : float
        Setpoint stream rate in vehicle time [Hz] (>= 10).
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
    """

    setpoint_rate_hz: float = 50.0
    stream_before_offboard_s: float = 1.0
    connect_timeout_s: float = 15.0
    ready_timeout_s: float = 60.0
    offboard_timeout_s: float = 5.0
    arm_timeout_s: float = 5.0
    land_timeout_s: float = 60.0
    link_lost_s: float = 3.0
    rate_feedforward: bool = False
    settle_band_m: float = 0.1
    status_period_s: float = 0.25
    prepare_timeout_s: float = 5.0
    poll_period_s: float = 0.01
    retry_period_s: float = 1.0
    hold_confirm_s: float = 1.0
    hold_fresh_s: float = 1.0
    hold_retry_window_s: float = 10.0
    hold_timeout_s: float = 15.0
    disarm_after_landed_s: float = 5.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.setpoint_rate_hz) and self.setpoint_rate_hz >= MIN_STREAM_RATE_HZ):
            raise ValueError(
                f"setpoint_rate_hz must be at least {MIN_STREAM_RATE_HZ:g} Hz, got {self.setpoint_rate_hz!r}"
            )
        if not self.stream_before_offboard_s >= 1.0:
            raise ValueError(
                f"stream_before_offboard_s must be at least 1 s, got {self.stream_before_offboard_s!r}"
            )
        for name in ("connect_timeout_s", "ready_timeout_s", "offboard_timeout_s", "arm_timeout_s",
                     "land_timeout_s", "link_lost_s", "settle_band_m", "status_period_s",
                     "prepare_timeout_s", "poll_period_s", "retry_period_s", "hold_confirm_s",
                     "hold_fresh_s", "hold_retry_window_s", "hold_timeout_s", "disarm_after_landed_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive, got {v!r}")

    def as_dict(self) -> dict:
        """Plain dict for the log header."""
        return asdict(self)
