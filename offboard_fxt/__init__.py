"""offboard-fxt: adaptive predefined-time disturbance observer + nonsingular fixed-time
sliding-mode position loop for quadrotors, flown offboard over MAVLink.

Embedding: :class:`ControlStep` is the one per-tick step every runtime uses; build one from the
vehicle's data with :meth:`ControlStep.for_vehicle` (or exactly what ``fly`` flies with
:meth:`ControlStep.from_vehicle`) and call :meth:`ControlStep.update` from your own loop (see the
documentation page "Embedding" (docs/embedding.md); :mod:`offboard_fxt.integrations.rotorpy` for rotorpy).
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["ControlStep", "FlightGains", "LiftOffGate", "LoopOptions", "NewtonThrust",
           "ObserverParams", "Reference", "StepConfig", "StepDiagnostics", "StepOutput",
           "ThrustModel", "VehicleState", "__version__", "flight_gains"]

_LAZY = {
    "ControlStep": "offboard_fxt.control.step",
    "LiftOffGate": "offboard_fxt.control.step",
    "StepConfig": "offboard_fxt.control.step",
    "StepDiagnostics": "offboard_fxt.control.step",
    "StepOutput": "offboard_fxt.control.step",
    "LoopOptions": "offboard_fxt.control.config",
    "ObserverParams": "offboard_fxt.control.config",
    "FlightGains": "offboard_fxt.control.tuning",
    "flight_gains": "offboard_fxt.control.tuning",
    "NewtonThrust": "offboard_fxt.control.thrust",
    "ThrustModel": "offboard_fxt.control.thrust",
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
