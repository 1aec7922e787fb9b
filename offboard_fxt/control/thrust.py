"""Collective force [N] <-> what the vehicle's interface takes: the two thrust models.

* :class:`ThrustModel`, for an autopilot that takes a normalized thrust with a hover thrust
  (PX4, ArduPilot): thrust linear in the command with ``hover_thrust`` producing 1 g
  (mavlink.md section 2.4, PositionControl.cpp), so a force ``F`` maps to
  ``u = F / (m g) * hover_thrust``, clamped to ``[thr_min, thr_max]``.
* :class:`NewtonThrust`, for a simulator that takes newtons (rotorpy's ``cmd_thrust``, a
  physics engine's force): floor and ceiling in newtons, no hover thrust to invent. Its
  "normalized" value is the fraction of the ceiling.

Both expose the same limits in newtons (``thrust_min_n``, ``thrust_max_n``), which are exactly
the controller's guards (:func:`offboard_fxt.control.step.flight_limits`), so the observer's idea
of the applied thrust is what is sent. A floor or a ceiling that cannot hold the vehicle (floor at
or above its weight, ceiling at or below it) is refused at construction.

Pure: no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from offboard_fxt.control.config import THR_MIN_NORM
from offboard_fxt.fieldspec import REQUIRED, gain_field, number, spec_field, validate_fields

__all__ = ["DEFAULT_FLOOR_HOVERS", "NewtonThrust", "ThrustModel", "vehicle_thrust"]

DEFAULT_FLOOR_HOVERS = 0.2
"""Thrust floor in flight when a vehicle states none, in hover thrusts [-] (0.2 m g: PX4's
``MPC_THR_MIN`` 0.12 on its x500, whose hover thrust is 0.6; a floor relative to the vehicle, so
a light quad hovering at 0.13 is not floored at 0.9 of its hover)."""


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
        Limits of the normalized command (PX4 ``MPC_THR_MIN`` / ``MPC_THR_MAX``); the floor must
        be below ``hover_thrust`` and the ceiling above it.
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
        if not self.thr_min < self.hover_thrust:
            raise ValueError(f"thr_min: {self.thr_min!r} is not below hover_thrust "
                             f"{self.hover_thrust!r}: the floor cannot let the vehicle descend")
        if not self.hover_thrust < self.thr_max:
            raise ValueError(f"thr_max: {self.thr_max!r} is not above hover_thrust "
                             f"{self.hover_thrust!r}: the ceiling cannot hold the vehicle")

    @property
    def hover_force_n(self) -> float:
        """Force that ``hover_thrust`` produces, ``m g`` [N]."""
        return self.mass_kg * self.g_m_s2

    @property
    def thrust_min_n(self) -> float:
        """Floor in newtons, ``to_newton(thr_min)`` [N]."""
        return self.to_newton(self.thr_min)

    @property
    def thrust_max_n(self) -> float:
        """Ceiling in newtons, ``to_newton(thr_max)`` [N]."""
        return self.to_newton(self.thr_max)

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


@dataclass(frozen=True)
class NewtonThrust:
    """Thrust model of a plant that takes newtons: clamp to ``[thrust_min_n, thrust_max_n]``.

    The normalized value it reports (``StepOutput.thrust_norm``) is the fraction of the ceiling,
    ``F / thrust_max_n``; the plant is sent ``StepOutput.thrust_n``.

    Attributes
    ----------
    mass_kg : float
        Vehicle mass [kg].
    g_m_s2 : float
        Gravity [m/s^2].
    thrust_max_n : float
        Largest collective thrust [N] (above the weight).
    thrust_min_n : float
        Lowest collective thrust sent in flight [N] (below the weight; default
        :data:`DEFAULT_FLOOR_HOVERS` hover thrusts).
    """

    mass_kg: float = spec_field(number(REQUIRED, "kg", "Vehicle mass.", min=0.0,
                                       min_inclusive=False))
    g_m_s2: float = spec_field(number(REQUIRED, "m/s^2", "Gravity.", min=0.0, min_inclusive=False))
    thrust_max_n: float = spec_field(number(REQUIRED, "N", "Largest collective thrust.", min=0.0,
                                            min_inclusive=False))
    thrust_min_n: float | None = gain_field(None, "N", "Lowest collective thrust in flight.",
                                            min=0.0)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.thrust_min_n is None:
            object.__setattr__(self, "thrust_min_n", DEFAULT_FLOOR_HOVERS * self.hover_force_n)
        weight = self.hover_force_n
        if not self.thrust_min_n < weight:
            raise ValueError(f"thrust_min_n: {self.thrust_min_n:.4g} N is not below the weight "
                             f"mass_kg * g_m_s2 = {weight:.4g} N: the floor cannot let the "
                             "vehicle descend")
        if not self.thrust_max_n > weight:
            raise ValueError(f"thrust_max_n: {self.thrust_max_n:.4g} N is not above the weight "
                             f"mass_kg * g_m_s2 = {weight:.4g} N: the ceiling cannot hold the "
                             "vehicle")

    @property
    def hover_force_n(self) -> float:
        """Weight ``m g`` [N]."""
        return self.mass_kg * self.g_m_s2

    @property
    def hover_thrust(self) -> float:
        """Fraction of the ceiling that holds 1 g, ``m g / thrust_max_n`` [-] (a property of the
        vehicle, for laws that think in normalized thrust such as the PX4-style baseline)."""
        return self.hover_force_n / self.thrust_max_n

    @property
    def thr_min(self) -> float:
        """Floor as a fraction of the ceiling [-]."""
        return self.thrust_min_n / self.thrust_max_n

    @property
    def thr_max(self) -> float:
        """Ceiling as a fraction of itself, 1 [-]."""
        return 1.0

    def to_normalized(self, thrust_n: float) -> tuple[float, bool]:
        """Fraction of the ceiling for a collective force, clamped to the floor and ceiling.

        Parameters
        ----------
        thrust_n : float
            Desired collective thrust along body up [N].

        Returns
        -------
        u : float
            ``clip(F, thrust_min_n, thrust_max_n) / thrust_max_n``; the floor for a non-finite
            input.
        saturated : bool
            True when the clamp was active (or the input was not finite).
        """
        if not math.isfinite(thrust_n):
            return self.thr_min, True
        if thrust_n < self.thrust_min_n:
            return self.thr_min, True
        if thrust_n > self.thrust_max_n:
            return 1.0, True
        return thrust_n / self.thrust_max_n, False

    def to_newton(self, u: float) -> float:
        """Force [N] for a fraction ``u`` of the ceiling."""
        return u * self.thrust_max_n

    def implied_hover_thrust(self, dhat_z_m_s2: float) -> float:
        """Fraction of the ceiling the observer's z-estimate implies holds hover
        (see :meth:`ThrustModel.implied_hover_thrust`)."""
        return self.hover_thrust * (1.0 - dhat_z_m_s2 / self.g_m_s2)


def vehicle_thrust(*, mass_kg: float, g_m_s2: float, hover_thrust: float | None = None,
                   thrust_max_n: float | None = None, thrust_min_n: float | None = None,
                   thr_min: float | None = None) -> ThrustModel | NewtonThrust:
    """The thrust model of a vehicle's data (the one rule for ``fly`` and ``for_vehicle``).

    Parameters
    ----------
    mass_kg, g_m_s2 : float
        Mass [kg] and gravity [m/s^2].
    hover_thrust : float, optional
        Normalized hover thrust: a :class:`ThrustModel` (else :class:`NewtonThrust`).
    thrust_max_n : float, optional
        Thrust ceiling [N] (required without ``hover_thrust``; with it, caps the normalized range
        at ``thrust_max_n / (m g) * hover_thrust``, never above 1).
    thrust_min_n : float, optional
        Thrust floor [N] (default :data:`DEFAULT_FLOOR_HOVERS` x the weight).
    thr_min : float, optional
        Instead of ``thrust_min_n``, the autopilot's normalized floor (needs ``hover_thrust``).

    Returns
    -------
    ThrustModel or NewtonThrust

    Raises
    ------
    ValueError
        A missing ceiling, both floors, or limits that cannot hold the vehicle (naming the field).
    """
    if thr_min is not None and thrust_min_n is not None:
        raise ValueError("thr_min: give the thrust floor once, as thrust_min_n [N] or as the "
                         "autopilot's normalized thr_min")
    if hover_thrust is None:
        if thr_min is not None:
            raise ValueError("thr_min: a normalized floor needs hover_thrust; a plant that takes "
                             "newtons has its floor in thrust_min_n [N]")
        if thrust_max_n is None:
            raise ValueError("thrust_max_n: required for a plant that takes newtons (or give "
                             "hover_thrust for an autopilot's normalized thrust)")
        return NewtonThrust(mass_kg=mass_kg, g_m_s2=g_m_s2, thrust_max_n=thrust_max_n,
                            thrust_min_n=thrust_min_n)
    weight_n = mass_kg * g_m_s2
    if thrust_max_n is not None and not thrust_max_n > weight_n:
        raise ValueError(f"thrust_max_n: {thrust_max_n:.4g} N is not above the weight "
                         f"mass_kg * g_m_s2 = {weight_n:.4g} N: the ceiling cannot hold the vehicle")
    thr_max = min(1.0, thrust_max_n / weight_n * hover_thrust) if thrust_max_n else 1.0
    if thr_min is None:
        floor_n = DEFAULT_FLOOR_HOVERS * weight_n if thrust_min_n is None else thrust_min_n
        if not floor_n < weight_n:
            raise ValueError(f"thrust_min_n: {floor_n:.4g} N is not below the weight "
                             f"mass_kg * g_m_s2 = {weight_n:.4g} N: the floor cannot let the "
                             "vehicle descend")
        thr_min = floor_n / weight_n * hover_thrust
    return ThrustModel(mass_kg=mass_kg, g_m_s2=g_m_s2, hover_thrust=hover_thrust, thr_min=thr_min,
                       thr_max=thr_max)
