"""Geofence geometry: the allowed volume of a mission, in local ENU metres about the arming
position."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class GeofenceBox:
    """Axis-aligned box in local ENU [m] (inclusive)."""

    min_enu_m: tuple[float, float, float]
    max_enu_m: tuple[float, float, float]

    def contains(self, p) -> bool:
        """True when point ``p`` [m] is inside."""
        return all(self.min_enu_m[i] - 1e-9 <= p[i] <= self.max_enu_m[i] + 1e-9 for i in range(3))

    def describe(self) -> str:
        """Short text for messages."""
        return f"box {list(self.min_enu_m)}..{list(self.max_enu_m)} m"

    @property
    def floor_m(self) -> float:
        """Lowest height inside [m]."""
        return float(self.min_enu_m[2])


@dataclass(frozen=True)
class GeofenceCylinder:
    """Vertical cylinder in local ENU [m] (inclusive)."""

    centre_enu_m: tuple[float, float]
    radius_m: float
    min_z_m: float
    max_z_m: float

    def contains(self, p) -> bool:
        """True when point ``p`` [m] is inside."""
        r = math.hypot(p[0] - self.centre_enu_m[0], p[1] - self.centre_enu_m[1])
        return r <= self.radius_m + 1e-9 and self.min_z_m - 1e-9 <= p[2] <= self.max_z_m + 1e-9

    def describe(self) -> str:
        """Short text for messages."""
        return (
            f"cylinder r={self.radius_m:g} m about {list(self.centre_enu_m)}, "
            f"z {self.min_z_m:g}..{self.max_z_m:g} m"
        )

    @property
    def floor_m(self) -> float:
        """Lowest height inside [m]."""
        return float(self.min_z_m)
