"""Crash detection from what a real vehicle reports: its attitude near the ground, its
autopilot's crash messages, a disarm in flight.

Nothing here reads a simulator's private state: the MAVLink flight feeds it telemetry
(ATTITUDE_QUATERNION, LOCAL_POSITION_NED, STATUSTEXT, HEARTBEAT's armed flag), the in-process
flight the plant's reported estimate and autopilot messages. A crash ends the flight as
``crashed`` (:class:`~offboard_fxt.errors.FlightCrashed`, exit code 4), never as OK.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

CRASH_TILT_RAD = math.radians(60.0)
"""Tilt beyond which a vehicle near the ground counts as crashed [rad]: far beyond anything the
loop commands (its tilt guard, 35 deg on the shipped vehicles) and PX4's own attitude failure
limit (FD_FAIL_R / FD_FAIL_P 60 deg)."""
CRASH_TILT_HOLD_S = 0.3
"""How long the tilt must stay beyond :data:`CRASH_TILT_RAD` [s] (PX4's FD_FAIL_R_TTRI 0.3 s):
a single bad attitude sample is not a crash."""
NEAR_GROUND_M = 1.0
"""Height above the arming position below which a large tilt is a tip-over [m]; higher up it
is a flight problem the supervisor's limits judge."""
CRASH_TEXTS = ("Critical failure detected", "Crash: Disarming", "Crash: ")
"""Starts of the STATUSTEXTs in which the autopilot reports a crash: PX4's failure detector
("Critical failure detected: lockdown" / "... terminate flight") and ArduCopter's crash check
("Crash: Disarming: AngErr=..>30, Accel=..<3.0")."""


@dataclass(frozen=True)
class Crash:
    """A detected crash.

    Attributes
    ----------
    t_s : float
        Vehicle time of the detection [s].
    source : str
        ``statustext``, ``attitude`` or ``disarm``.
    message : str
        One line for the user.
    tilt_deg : float
        Tilt of the attitude reported at the detection [deg].
    height_m : float
        Height above the arming position at the detection [m].
    """

    t_s: float
    source: str
    message: str
    tilt_deg: float
    height_m: float


class CrashMonitor:
    """Decides from reported telemetry that the vehicle crashed (see the module docstring)."""

    def __init__(self) -> None:
        self._tilted_since = math.nan
        self._was_armed = False
        self.crash: Crash | None = None

    def update(self, t_s: float, tilt_rad: float, height_m: float, armed: bool,
               texts: list[str] = (), flying: bool = True) -> Crash | None:
        """Feed one observation; return the :class:`Crash` once it is decided (then latched).

        Parameters
        ----------
        t_s : float
            Vehicle time [s].
        tilt_rad : float
            Tilt of the reported attitude (body up against world up) [rad].
        height_m : float
            Reported height above the arming position [m].
        armed : bool
            The vehicle reports itself armed.
        texts : list of str
            STATUSTEXTs received since the last call.
        flying : bool
            The flight is under way (after arming, before the landing was commanded): a disarm
            now is a crash.
        """
        if self.crash is not None:
            return self.crash
        tilt_deg = math.degrees(tilt_rad) if math.isfinite(tilt_rad) else math.nan
        for text in texts:
            if text.startswith(CRASH_TEXTS):
                return self._decide(t_s, "statustext", f'crashed: the autopilot said "{text}"', tilt_deg, height_m)
        if self._was_armed and not armed and flying:
            return self._decide(t_s, "disarm", f"crashed: the vehicle disarmed in flight at {height_m:.2f} m "
                                f"(tilt {tilt_deg:.0f} deg)", tilt_deg, height_m)
        self._was_armed = armed
        if armed and math.isfinite(tilt_rad) and tilt_rad > CRASH_TILT_RAD and height_m < NEAR_GROUND_M:
            if math.isnan(self._tilted_since):
                self._tilted_since = t_s
            if t_s - self._tilted_since >= CRASH_TILT_HOLD_S:
                return self._decide(t_s, "attitude", f"crashed: tilted {tilt_deg:.0f} deg at {height_m:.2f} m "
                                    f"for {t_s - self._tilted_since:.1f} s (tipped over)", tilt_deg, height_m)
        else:
            self._tilted_since = math.nan
        return None

    def _decide(self, t_s: float, source: str, message: str, tilt_deg: float, height_m: float) -> Crash:
        self.crash = Crash(t_s, source, message, tilt_deg, height_m)
        return self.crash
