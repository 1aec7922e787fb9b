"""offboard-fxt: adaptive predefined-time disturbance observer + nonsingular fixed-time
sliding-mode position loop for quadrotors, flown offboard over MAVLink.

Embedding: :class:`ControlStep` is the one per-tick step every runtime uses; build one with
:meth:`ControlStep.for_vehicle` and call :meth:`ControlStep.update` from your own loop (see the
README section "Embedding").
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["ControlStep", "Reference", "StepConfig", "StepOutput", "VehicleState", "__version__"]

_LAZY = {
    "ControlStep": "offboard_fxt.control.step",
    "StepConfig": "offboard_fxt.control.step",
    "StepOutput": "offboard_fxt.control.step",
    "Reference": "offboard_fxt.types",
    "VehicleState": "offboard_fxt.types",
}


def __getattr__(name: str):
    # loaded on first use, so importing a leaf module (offboard_fxt.errors, as the plant does)
    # does not pull in numpy and the compiled control kernels
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'offboard_fxt' has no attribute {name!r}")
