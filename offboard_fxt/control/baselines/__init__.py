"""Baselines flown beside FxT, FT and SMC on the same plant and mission.

* :mod:`~offboard_fxt.control.baselines.pid`: PX4's cascaded multicopter position controller
  (position P -> velocity PID), PX4's default ``MPC_*`` gains.
* :mod:`~offboard_fxt.control.baselines.geometric`: the position part of Lee, Leok and
  McClamroch's geometric controller on SE(3), with or without the observer's estimate as
  feed-forward.
"""

from offboard_fxt.control.baselines.geometric import GeometricGains, GeometricPositionController
from offboard_fxt.control.baselines.pid import PidGains, PidPositionController

__all__ = [
    "GeometricGains",
    "GeometricPositionController",
    "PidGains",
    "PidPositionController",
]
