"""Collective force [N] <-> the autopilot's normalized thrust, at the link boundary.

PX4 assumes thrust linear in the normalized command with ``hover_thrust`` producing 1 g
(mavlink.md section 2.4, PositionControl.cpp), so a force ``F`` maps to
``u = F / (m g) * hover_thrust``, clamped to ``[thr_min, thr_max]``. ArduPilot Copter reads the
same field as collective thrust only when ``GUID_OPTIONS`` bit 3 is set (otherwise it is a climb
rate, section 3); the link checks or sets that bit before this model is used there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from offboard_fxt.control.config import THR_MIN_NORM
from offboard_fxt.fieldspec import REQUIRED, gain_field, number, spec_field, validate_fields


@dataclass(frozen=True)
class ThrustModel:
    """Linear hover-thrust model ``u = F / (m g) * hover_thrust`` (mavlink.md section 2.4).

    Attributes
    ----------
    mass_kg : float
        Vehicle mass used by the controller [kg].
    g_m_s2 : float
        Gravity [m/s^2].
    hover_thrust : float
        Normalized thrust that holds 1 g (PX4 ``MPC_THR_HOVER``, ArduPilot ``MOT_THST_HOVER``).
    thr_min, thr_max : float
        Limits of the normalized command (PX4 ``MPC_THR_MIN`` / ``MPC_THR_MAX``).
    """

    mass_kg: float = spec_field(number(REQUIRED, "kg", "Vehicle mass.", min=0.0,
                                       min_inclusive=False))
    g_m_s2: float = spec_field(number(REQUIRED, "m/s^2", "Gravity.", min=0.0, min_inclusive=False))
    hover_thrust: float = spec_field(number(REQUIRED, "-", "Normalized thrust that holds 1 g.",
                                            min=0.0, max=1.0, min_inclusive=False,
                                            max_inclusive=False))
    thr_min: float = gain_field(THR_MIN_NORM, "-", "Lowest normalized command.", min=0.0, max=1.0)
    thr_max: float = gain_field(1.0, "-", "Highest normalized command.", min=0.0, max=1.0)

    def __post_init__(self) -> None:
        validate_fields(self)
        if not (self.thr_min < self.hover_thrust < self.thr_max):
            raise ValueError(
                "ThrustModel needs 0 <= thr_min < hover_thrust < thr_max <= 1, got "
                f"thr_min={self.thr_min!r}, hover={self.hover_thrust!r}, thr_max={self.thr_max!r}"
            )

    @property
    def hover_force_n(self) -> float:
        """Force that ``hover_thrust`` produces, ``m g`` [N]."""
        return self.mass_kg * self.g_m_s2

    def to_normalized(self, thrust_n: float) -> tuple[float, bool]:
        """Normalized command for a collective force.

        Parameters
        ----------
        thrust_n : float
            Desired collective thrust along body up [N].

        Returns
        -------
        u : float
            Normalized thrust in ``[thr_min, thr_max]``; ``thr_min`` for a non-finite input.
        saturated : bool
            True when the clamp was active (or the input was not finite).
        """
        if not math.isfinite(thrust_n):
            return self.thr_min, True
        u = thrust_n / self.hover_force_n * self.hover_thrust
        if u < self.thr_min:
            return self.thr_min, True
        if u > self.thr_max:
            return self.thr_max, True
        return u, False

    def to_newton(self, u: float) -> float:
        """Force [N] the model predicts for a normalized command ``u``."""
        return u / self.hover_thrust * self.hover_force_n

    def implied_hover_thrust(self, dhat_z_m_s2: float) -> float:
        """Hover thrust the observer's z-estimate implies.

        The controller asks for ``F = m (g - dhat_z)`` in steady hover; if the vehicle then holds
        height, the real hover command is ``u = F/(m g) * hover = hover * (1 - dhat_z / g)``. The
        estimate also contains any true vertical disturbance, so read it over calm segments.

        Parameters
        ----------
        dhat_z_m_s2 : float
            Observer estimate of the vertical disturbance acceleration (ENU, up) [m/s^2].

        Returns
        -------
        float
            Implied normalized hover thrust.
        """
        return self.hover_thrust * (1.0 - dhat_z_m_s2 / self.g_m_s2)
