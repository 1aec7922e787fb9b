"""The thrust models at the link boundary: the control layer's (:mod:`offboard_fxt.control.thrust`).

PX4 assumes thrust linear in the normalized command with ``hover_thrust`` producing 1 g
(mavlink.md section 2.4); ArduPilot Copter reads the same field as collective thrust only when
``GUID_OPTIONS`` bit 3 is set (otherwise it is a climb rate, section 3); the link checks or sets
that bit before this model is used there.
"""

from offboard_fxt.control.thrust import NewtonThrust, ThrustModel

__all__ = ["NewtonThrust", "ThrustModel"]
