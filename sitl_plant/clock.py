"""Plant clock: plant time runs ``speed`` times faster than wall time (PX4 lockstep speed factor).

Every timestamp the plant sends (``time_boot_ms``, ``time_usec``) and every stream rate is in
plant time. Only the server loop looks at the wall clock, through this object. If the computer
cannot keep up, the plant slows down instead of skipping physics (the lag is counted).
"""

from __future__ import annotations

import time

SPEED_MIN, SPEED_MAX = 0.01, 10.0
"""Range of the speed factor ``--speed`` [plant s per wall s]. Beyond x10 the plant cannot keep
its own schedule on a 2-core machine (measured with ``python -m sitl_plant.bench``: x10 ran at
x4.4 and x20 at x8.4 while another flight shared the machine), and a controller fed that fast
sees its telemetry in bursts (a take-off overshoot of 3.9 m was flown at a requested x1000)."""


class PlantClock:
    """Maps wall time to the plant time the simulation should have reached.

    Parameters
    ----------
    speed : float
        Plant seconds per wall second (> 0).
    max_lag_s : float
        Plant-time lag behind schedule beyond which the schedule is moved (the plant slows
        down) rather than catching up in a burst [s].
    wall : callable
        Monotonic wall clock [s] (``time.monotonic``); injectable for tests.
    """

    def __init__(self, speed: float = 1.0, max_lag_s: float = 0.05, wall=time.monotonic) -> None:
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed!r}")
        self.speed = float(speed)
        self.max_lag_s = max_lag_s
        self._wall = wall
        self._wall0 = wall()
        self._plant0 = 0.0
        self.slips = 0  # times the schedule was moved because the plant fell behind
        self.slipped_s = 0.0  # plant time lost to slips [s]

    def now_wall(self) -> float:
        """Wall clock [s]."""
        return self._wall()

    def target(self, wall_s: float | None = None) -> float:
        """Plant time [s] the simulation should have reached at ``wall_s``."""
        w = self._wall() if wall_s is None else wall_s
        return self._plant0 + (w - self._wall0) * self.speed

    def wall_at(self, plant_s: float) -> float:
        """Wall time [s] at which the plant should reach ``plant_s``."""
        return self._wall0 + (plant_s - self._plant0) / self.speed

    def resync(self, plant_s: float, wall_s: float | None = None) -> None:
        """Declare that the plant is at ``plant_s`` now (used after falling behind)."""
        w = self._wall() if wall_s is None else wall_s
        lag = self.target(w) - plant_s
        if lag > 0:
            self.slips += 1
            self.slipped_s += lag
        self._wall0, self._plant0 = w, plant_s
