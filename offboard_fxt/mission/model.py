"""A loaded mission: frozen dataclasses of its sections, in ENU about the arming position.

Their defaults are the field tables' (``fields.py``); ``loader.py`` builds them from a validated
document.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from offboard_fxt.control.config import ObserverParams
from offboard_fxt.control.vehicle import LoopConfig
from offboard_fxt.fieldspec import default_of
from offboard_fxt.mission.fields import MAX_YAW_RATE_DEG_S, SAFETY, VEHICLE
from offboard_fxt.mission.geofence import GeofenceBox, GeofenceCylinder
from offboard_fxt.trajectory.segments import SegmentBase

__all__ = ["ControllerConfig", "DerivedGains", "FrameConfig", "GeofenceBox", "GeofenceCylinder",
           "LoopConfig", "Mission", "SafetyConfig", "VehicleConfig"]


@dataclass(frozen=True)
class VehicleConfig:
    """The airframe as the runtime needs it.

    Attributes
    ----------
    mass_kg : float
        Take-off mass [kg].
    g_m_s2 : float
        Gravity [m/s^2].
    hover_thrust : float
        Normalised thrust that holds hover, 0..1 (PX4 ``MPC_THR_HOVER``).
    thrust_max_n : float
        Largest total thrust [N].
    max_tilt_deg : float
        Largest tilt of the airframe [deg].
    thrust_min_n : float or None
        Lowest total thrust in flight [N] (None = 0.2 x the weight).
    airframe_path : str or None
        Airframe file the values were read from (resolved path), if any.
    thrust_lag_s : float
        First-order time constant of the thrust behind the command [s].
    attitude_tau_s : float or None
        Time constant of the autopilot's attitude loop [s] (None = not stated).
    velocity_noise_m_s : float or None
        Noise of the velocity estimate [m/s] (residual std after a 1 s fit; None = not stated).
    position_noise_m : float or None
        Noise of the position estimate [m] (the same; None = not stated).
    """

    mass_kg: float = default_of(VEHICLE, "mass_kg")
    g_m_s2: float = default_of(VEHICLE, "g_m_s2")
    hover_thrust: float = default_of(VEHICLE, "hover_thrust")
    thrust_max_n: float = (default_of(VEHICLE, "mass_kg") * default_of(VEHICLE, "g_m_s2")
                           / default_of(VEHICLE, "hover_thrust"))
    max_tilt_deg: float = default_of(VEHICLE, "max_tilt_deg")
    airframe_path: str | None = None
    thrust_lag_s: float = 0.0
    attitude_tau_s: float | None = None
    velocity_noise_m_s: float | None = None
    thrust_min_n: float | None = None
    position_noise_m: float | None = None


@dataclass(frozen=True)
class DerivedGains:
    """What ``gains: auto`` / ``observer: auto`` were resolved from (the gain rule's inputs) and
    what it gave.

    Attributes
    ----------
    gains_auto, observer_auto : bool
        Which of the two sections the rule filled.
    thrust_lag_s, attitude_tau_s, delay_s, velocity_noise_m_s : float
        Inputs of :func:`offboard_fxt.control.tuning.flight_gains` [s, s, s, m/s].
    omega_rad_s : float
        Placed double pole [1/s].
    tau_eff_s : float
        Effective inner lag [s].
    theorem6_bound_s : float
        Ideal Theorem-6 bound of the gains and observer in use [s].
    position_noise_m : float
        Input of the rule [m].
    alpha : float
        Pole factor placed, ``omega tau_eff``.
    activity_deg : float
        Tilt-command std in holds the rule predicts for the estimate's noise [deg].
    velocity : str
        The rule's velocity path (``fused`` or ``raw``) and ``fuse_tau_s`` its bias time [s].
    """

    gains_auto: bool
    observer_auto: bool
    thrust_lag_s: float
    attitude_tau_s: float
    delay_s: float
    velocity_noise_m_s: float
    omega_rad_s: float
    tau_eff_s: float
    theorem6_bound_s: float
    position_noise_m: float = 0.0
    alpha: float = math.nan
    activity_deg: float = math.nan
    velocity: str = "fused"
    fuse_tau_s: float = math.nan

    def describe(self) -> str:
        """One line for ``mission check``."""
        what = " and ".join(n for n, on in (("gains", self.gains_auto),
                                            ("observer", self.observer_auto)) if on)
        return (f"{what} from the vehicle (flight_gains: thrust lag {self.thrust_lag_s * 1e3:.1f} ms, "
                f"attitude tau {self.attitude_tau_s * 1e3:.0f} ms, delay {self.delay_s * 1e3:.0f} ms, "
                f"velocity noise {self.velocity_noise_m_s:g} m/s, position noise "
                f"{self.position_noise_m:g} m): double pole {self.omega_rad_s:.3f} 1/s "
                f"(alpha {self.alpha:.3f}) for tau_eff {self.tau_eff_s * 1e3:.1f} ms, hold tilt "
                f"activity {self.activity_deg:.1f} deg predicted; velocity path {self.velocity}"
                + (f" (bias time {self.fuse_tau_s:g} s)" if self.velocity == "fused" else ""))


@dataclass(frozen=True)
class ControllerConfig:
    """Position controller choice.

    Attributes
    ----------
    name : str
        One of ``offboard_fxt.control.config.CONTROLLER_NAMES``.
    gains : object
        The controller's gain dataclass (defaults overridden by the file, or from the rule).
    derived : DerivedGains or None
        Set when ``gains: auto`` or ``observer: auto`` was resolved.
    """

    name: str
    gains: Any
    derived: DerivedGains | None = None


@dataclass(frozen=True)
class FrameConfig:
    """Coordinate convention of the file and yaw policy.

    Attributes
    ----------
    convention : {"enu", "ned"}
        Axes the file was written in (everything loaded is ENU).
    yaw_policy : {"fixed", "follow", "keep"}
        Default yaw policy.
    yaw_rad : float or None
        Fixed yaw [rad, ENU]; None = the yaw at arming.
    max_yaw_rate_rad_s : float
        Peak yaw rate of yaw blends [rad/s].
    """

    convention: str = "enu"
    yaw_policy: str = "fixed"
    yaw_rad: float | None = None
    max_yaw_rate_rad_s: float = math.radians(MAX_YAW_RATE_DEG_S)


@dataclass(frozen=True)
class SafetyConfig:
    """Limits the path is checked against and the runtime enforces.

    Attributes
    ----------
    geofence : GeofenceBox or GeofenceCylinder or None
        Allowed volume (None = no fence).
    max_tilt_deg : float
        Largest tilt the path may need [deg].
    max_speed_m_s : float
        Largest speed the path may need [m/s].
    max_position_error_m : float
        Tracking error that aborts the flight [m].
    telemetry_timeout_s : float
        Telemetry age that aborts the flight [s].
    fault_action : {"hold", "land"}
        Command sent to the autopilot on a fault.
    """

    geofence: GeofenceBox | GeofenceCylinder | None = None
    max_tilt_deg: float = default_of(SAFETY, "max_tilt_deg")
    max_speed_m_s: float = default_of(SAFETY, "max_speed_m_s")
    max_position_error_m: float = default_of(SAFETY, "max_position_error_m")
    telemetry_timeout_s: float = default_of(SAFETY, "telemetry_timeout_s")
    fault_action: str = default_of(SAFETY, "fault_action")


@dataclass(frozen=True)
class Mission:
    """A validated mission.

    Attributes
    ----------
    vehicle, controller, observer, frame, safety
        The sections (``observer`` is ``offboard_fxt.control.config.ObserverParams``).
    segments : tuple of SegmentBase
        What to fly, in ENU about the arming position.
    source_path : str
        File it was loaded from.
    name : str
        Mission name (the file stem when not given).
    segment_where : tuple of str
        Location of each segment in its source (``"line 12"`` or a JSON path), for messages.
    """

    vehicle: VehicleConfig
    controller: ControllerConfig
    observer: ObserverParams
    frame: FrameConfig
    safety: SafetyConfig
    segments: tuple[SegmentBase, ...]
    source_path: str
    name: str = ""
    description: str = ""
    segment_where: tuple[str, ...] = field(default=())
    loop: LoopConfig = field(default_factory=LoopConfig)

    def trajectory(self, start_yaw_rad: float = 0.0):
        """The smooth reference of this mission, starting at the arming position (origin).

        Parameters
        ----------
        start_yaw_rad : float
            Yaw at arming [rad, ENU]; the fixed yaw policy without a yaw value keeps it.

        Returns
        -------
        offboard_fxt.trajectory.Trajectory
        """
        from offboard_fxt.trajectory import build_trajectory

        return build_trajectory(
            self.segments,
            start_pos_enu_m=(0.0, 0.0, 0.0),
            start_yaw_rad=start_yaw_rad,
            yaw_policy=self.frame.yaw_policy,
            yaw_rad=self.frame.yaw_rad,
            max_yaw_rate_rad_s=self.frame.max_yaw_rate_rad_s,
        )

    @property
    def max_tilt_deg(self) -> float:
        """The tighter of the airframe's and the safety section's tilt limits [deg]."""
        return min(self.vehicle.max_tilt_deg, self.safety.max_tilt_deg)


