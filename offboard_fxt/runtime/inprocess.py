"""Former home of the in-process mission flight, kept so existing imports keep working.

The flight itself is :mod:`offboard_fxt.flights.mission`, a layer above the runtime and the
plant (the runtime does not depend on its own test oracle).
"""

from offboard_fxt.flights.mission import _ref, fly_in_process, plant_accel_up  # noqa: F401

__all__ = ["fly_in_process", "plant_accel_up"]
