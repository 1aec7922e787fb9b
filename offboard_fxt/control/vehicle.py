"""The vehicle and loop vocabulary: one set of names and meanings for vehicle files, mission files
and the Python API (:meth:`offboard_fxt.control.step.ControlStep.for_vehicle`).

* :data:`VEHICLE_FIELDS`: what is known about the vehicle (mass, gravity, hover thrust, thrust
  ceiling and floor, tilt limit, thrust lag, attitude time constant, velocity and position
  noise). The mission's
  ``vehicle:`` section and a vehicle file's are these fields (``mission/fields.py`` adds only
  ``airframe`` and ``file``); ``for_vehicle`` takes them as keyword arguments of the same names.
* :data:`LOOP_FIELDS`: the ``loop:`` section (thrust lag on, prediction, rate limits, velocity
  source, feed-forward lead, take-off gate). ``for_vehicle(loop=...)`` takes the same mapping;
  :class:`LoopConfig` is what it becomes, and :meth:`LoopConfig.controller_options` turns it and
  the vehicle data into the controller's :class:`~offboard_fxt.control.config.LoopOptions`, the
  one place this happens for every runtime.
* ``gains: auto`` / ``observer: auto``: :func:`derived_gains`, the gain rule of
  :mod:`offboard_fxt.control.tuning` for the vehicle's data and the loop.

Delays (the one definition, used by :func:`~offboard_fxt.control.tuning.flight_gains`,
``for_vehicle`` and :meth:`~offboard_fxt.control.step.ControlStep.update`): ``delay_s`` is the
time from the instant the state describes to the instant the command computed from it acts on
the vehicle: the state's age when the step runs plus the setpoint's transport. A plant that holds
each command for its step ``T`` (a zero-order hold) applies it on average ``T/2`` after it is
computed, so a simulator that hands over the exact current state and holds the command for ``T``
has ``delay_s = T/2``. With ``predict`` the controller moves its state over ``delay_s`` and the
gain rule leaves no room for it; without, the rule counts it in the inner lag.

Pure: no I/O.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from offboard_fxt.control.config import VELOCITY_SOURCES, LoopOptions
from offboard_fxt.fieldspec import REQUIRED, FieldSpec, field_spec

__all__ = ["CONTROLLER_LOOP_KEYS", "LOOP_FIELDS", "MASS_MAX_KG", "MASS_MIN_KG", "RECOMMENDED_LOOP",
           "THRUST_MAX_N", "VEHICLE_FIELDS",
           "LoopConfig", "derived_gains", "loop_config", "loop_from_values", "recommended_loop",
           "vehicle_spec"]


def _num(name, unit, default=REQUIRED, description="", **kw) -> FieldSpec:
    return FieldSpec(name, "number", unit, default, description=description, **kw)


MASS_MIN_KG, MASS_MAX_KG = 0.01, 200.0
"""Range of a vehicle's take-off mass [kg]: a 10 g micro quadrotor to a 200 kg heavy lifter."""
THRUST_MAX_N = 20_000.0
"""Largest total thrust of a vehicle [N] (ten times the weight of the heaviest mass allowed)."""

VEHICLE_FIELDS: tuple[FieldSpec, ...] = (
    _num("mass_kg", "kg", REQUIRED, "Take-off mass.", minimum=MASS_MIN_KG, maximum=MASS_MAX_KG),
    _num("g_m_s2", "m/s^2", 9.81, "Gravity.", minimum=1.0, maximum=30.0),
    # no floor of its own: the thrust floor is relative to the vehicle (0.2 of the weight by
    # default), so a light quad hovering at 0.066 is a valid vehicle
    _num("hover_thrust", "", None,
         "Normalised thrust that holds hover, below 1 (at 1 the vehicle cannot climb), for an "
         "autopilot that takes a normalised thrust (PX4 MPC_THR_HOVER); unset for a plant that "
         "takes newtons.", exclusive_minimum=0.0, exclusive_maximum=1.0),
    _num("thrust_max_n", "N", None,
         "Largest total thrust; default mass_kg * g_m_s2 / hover_thrust (linear thrust model).",
         exclusive_minimum=0.0, maximum=THRUST_MAX_N),
    _num("thrust_min_n", "N", None,
         "Lowest total thrust sent in flight; default 0.2 x the weight (mass_kg * g_m_s2).",
         minimum=0.0, maximum=THRUST_MAX_N),
    _num("max_tilt_deg", "deg", 35.0, "Largest tilt the airframe may fly.",
         exclusive_minimum=0.0, exclusive_maximum=90.0),
    _num("thrust_lag_s", "s", 0.0,
         "First-order time constant of the thrust behind the command (the motors); default: "
         "the airframe file's motor_tau_up_s/motor_tau_down_s mean, else 0.",
         minimum=0.0, maximum=1.0),
    _num("attitude_tau_s", "s", None,
         "Time constant of the autopilot's attitude loop (63 % rise of the tilt after a tilt "
         "setpoint step); used by the gain rule, the prediction and the feed-forward lead "
         "(unset: 0.15 s, PX4's default loop on the bundled vehicles).",
         exclusive_minimum=0.0, maximum=2.0),
    _num("velocity_noise_m_s", "m/s", None,
         "Noise of the velocity estimate: residual std after a 1 s local fit, the largest axis "
         "(as offboard-fxt identify measures it); sizes the auto observer, the outer pole and "
         "the velocity path of the gain rule, and observer.eps_o below it draws a warning "
         "(PX4 SIH: 0.023 m/s).",
         minimum=0.0, maximum=10.0),
    _num("position_noise_m", "m", None,
         "Noise of the position estimate, measured the same way; with the velocity noise it "
         "places the outer pole and chooses the velocity path of the gain rule (PX4 SIH: "
         "0.003 m; unset: none).",
         minimum=0.0, maximum=10.0),
)
"""The vehicle's data: the fields of a vehicle file's and a mission's ``vehicle:`` section and the
keyword arguments of ``ControlStep.for_vehicle``."""


def vehicle_spec(name: str) -> FieldSpec:
    """The :class:`FieldSpec` of vehicle field ``name``."""
    return next(s for s in VEHICLE_FIELDS if s.name == name)


LOOP_FIELDS: tuple[FieldSpec, ...] = (
    FieldSpec("thrust_lag", "boolean", "", False,
              description="The observer integrates the thrust through the vehicle's lag "
              "(vehicle.thrust_lag_s), not the command as if motors were instant."),
    # what the controller itself does: the core's fields (control/config.py LoopOptions)
    field_spec(LoopOptions, "predict"),
    _num("setpoint_delay_s", "s", None,
         "Setpoint transport delay used by the prediction; default: half the measured "
         "TIMESYNC round trip.", minimum=0.0, maximum=1.0),
    field_spec(LoopOptions, "thrust_rate_max"),
    _num("tilt_rate_max_deg_s", "deg/s", None,
         "Largest rate of the commanded tilt (unset = unlimited).", exclusive_minimum=0.0,
         maximum=3600.0),
    dataclasses.replace(
        field_spec(LoopOptions, "velocity"), enum=VELOCITY_SOURCES + ("auto",),
        description=field_spec(LoopOptions, "velocity").description[:-1] + "; auto: the gain "
        "rule's choice for the vehicle's velocity_noise_m_s and position_noise_m "
        "(offboard_fxt.control.tuning.velocity_path), with its velocity_fuse_tau_s."),
    field_spec(LoopOptions, "velocity_cutoff_hz"),
    field_spec(LoopOptions, "velocity_fuse_tau_s"),
    field_spec(LoopOptions, "feedforward_lead"),
    field_spec(LoopOptions, "tilt_decouple"),
    FieldSpec("takeoff_gate", "boolean", "", False,
              description="Ramp the thrust on the ground and start the reference and the "
              "observer at detected lift-off (the autopilot's landed state or the vehicle "
              "rising), not at arming."),
    _num("takeoff_ramp_s", "s", 2.0,
         "Time of the ground thrust ramp from idle to 1.3 x hover.", exclusive_minimum=0.0,
         maximum=30.0),
    _num("takeoff_tilt_max_deg", "deg", 3.0,
         "Past 0.9 hover thrust on the ground, the most the attitude leans against a sideways "
         "slide before lift-off (0 = level until lift-off).", minimum=0.0, maximum=15.0),
    _num("tilt_activity_max_deg", "deg", None,
         "Hold tilt-command std the estimate's noise may cause (gains: auto): the rule lowers "
         "the outer pole until its prediction for the vehicle's velocity_noise_m_s and "
         "position_noise_m stays within it, not below alpha 0.25 "
         "(offboard_fxt.control.tuning.flight_gains). Unset: the pole where the lags put it. "
         "PX4 SIH: 3 deg costs 40 % more tracking RMSE.",
         exclusive_minimum=0.0, maximum=45.0),
    FieldSpec("landing_approach", "enum", "", "auto", enum=("auto", "always", "never"),
              description="Over the mission's last land's final 0.7 m the horizontal feedback softens to "
              "half its slopes, and over the final 0.4 m the tilt stays at most 1 deg more than the lean the "
              "observer's disturbance estimate asks for, so the vehicle's feet meet the ground with "
              "less of the tilt the estimate's noise causes (offboard_fxt.control.step.LandingApproach); auto: with "
              "takeoff_gate, for a vehicle whose velocity_noise_m_s is 0.01 m/s or more."),
)
"""The ``loop:`` section of vehicle and mission files, and ``for_vehicle(loop=...)``."""

CONTROLLER_LOOP_KEYS: tuple[str, ...] = (
    "thrust_lag", "predict", "thrust_rate_max", "tilt_rate_max_deg_s", "velocity",
    "velocity_cutoff_hz", "velocity_fuse_tau_s", "feedforward_lead", "tilt_decouple")
"""Loop fields the controller itself implements (only the sliding-mode laws can); the others
(``setpoint_delay_s``, ``takeoff_gate``, ``takeoff_ramp_s``, ``takeoff_tilt_max_deg``,
``landing_approach``) are the control step's."""

RECOMMENDED_LOOP: Mapping[str, Any] = {"thrust_lag": True, "predict": True, "takeoff_gate": True,
                                       "velocity": "fused", "feedforward_lead": True,
                                       "tilt_decouple": True}
"""``loop: auto``: the loop of the bundled vehicle files and the shipped missions (motor lag in
the observer, prediction over the delay, lift-off gate, fused velocity, feed-forward lead, the
tilt decoupled from a thrust dip)."""



def recommended_loop(velocity_noise_m_s: float | None = None) -> Mapping[str, Any]:
    """``loop: auto`` for a vehicle: :data:`RECOMMENDED_LOOP`, except that a velocity stated
    exact (``velocity_noise_m_s == 0``: a simulator handing over its own state) is used as is
    (``velocity: raw``). The fused velocity removes an estimator's bias against its own position
    rate; an exact state has none, and the 0.3 s bias filter then only lags (rotorpy, light Dryden
    turbulence: 0.43 -> 0.09 mm on the x500-like quad, 0.69 -> 0.45 mm on the SIH quad).

    Parameters
    ----------
    velocity_noise_m_s : float or None
        The velocity estimate's noise [m/s] (None = not stated: an estimator's velocity).
    """
    loop = dict(RECOMMENDED_LOOP)
    if velocity_noise_m_s is not None and velocity_noise_m_s == 0.0:
        loop["velocity"] = "raw"
    return loop


_LOOP_OPTION_ONLY = {"thrust_lag_s": "the thrust lag is vehicle data: give thrust_lag_s with the "
                                     "vehicle and loop thrust_lag: true",
                     "attitude_tau_s": "the attitude time constant is vehicle data: give "
                                       "attitude_tau_s with the vehicle",
                     "tilt_rate_max_rad_s": "the loop section states it as tilt_rate_max_deg_s"}


@dataclass(frozen=True)
class LoopConfig:
    """The ``loop`` section: how the position loop meets a real vehicle.

    Attributes
    ----------
    options : LoopOptions
        What the controller does (prediction, rate limits, velocity source, feed-forward lead);
        :meth:`controller_options` fills in the vehicle's thrust lag and attitude time constant.
    thrust_lag : bool
        Use the vehicle's thrust lag in the observer.
    setpoint_delay_s : float or None
        Transport delay for the prediction [s] (None = half the measured RTT).
    takeoff_gate : bool
        Start the reference and the observer at lift-off.
    takeoff_ramp_s : float
        Ground thrust ramp time [s].
    velocity_auto : bool
        ``velocity: auto``: :meth:`with_vehicle_noise` puts the gain rule's velocity path into
        ``options`` (until then it holds ``fused``).
    takeoff_tilt_max_deg : float
        Most tilt against a slide on the ground past the ramp's knee [deg]
        (:attr:`~offboard_fxt.control.step.LiftOffGate.ground_tilt_max_deg`).
    tilt_activity_max_deg : float or None
        Hold tilt-command std the auto gains keep the estimate's noise within [deg] (None:
        the pole where the lags put it).
    landing_approach : {"auto", "always", "never"}
        Soften the horizontal feedback over a landing's last 0.7 m and hold the tilt near the
        disturbance's lean over its last 0.4 m
        (:class:`~offboard_fxt.control.step.LandingApproach`); auto: with ``takeoff_gate``, for
        a vehicle whose velocity noise is :data:`~offboard_fxt.control.step.LANDING_NOISE_MIN_M_S`
        or more.
    """

    options: LoopOptions = field(default_factory=LoopOptions)
    thrust_lag: bool = False
    setpoint_delay_s: float | None = None
    takeoff_gate: bool = False
    takeoff_ramp_s: float = 2.0
    velocity_auto: bool = False
    takeoff_tilt_max_deg: float = 3.0
    tilt_activity_max_deg: float | None = None
    landing_approach: str = "auto"

    def with_vehicle_noise(self, velocity_noise_m_s: float | None, position_noise_m: float | None,
                           keep_fuse_tau: bool = False) -> LoopConfig:
        """The loop with ``velocity: auto`` resolved for the vehicle's noise figures (itself
        otherwise): :func:`~offboard_fxt.control.tuning.velocity_path`; ``keep_fuse_tau`` keeps a
        ``velocity_fuse_tau_s`` the section states."""
        if not self.velocity_auto:
            return self
        from offboard_fxt.control.tuning import velocity_path

        path = velocity_path(velocity_noise_m_s or 0.0, position_noise_m or 0.0)
        tau = self.options.velocity_fuse_tau_s if keep_fuse_tau else path.fuse_tau_s
        return dataclasses.replace(self, options=dataclasses.replace(
            self.options, velocity=path.velocity, velocity_fuse_tau_s=tau))

    @property
    def ideal(self) -> bool:
        """True when nothing of the section is on (the paper's loop, today's runtime)."""
        return (self.options.ideal and not self.thrust_lag and not self.takeoff_gate
                and self.landing_approach != "always")

    @property
    def controller_ideal(self) -> bool:
        """True when nothing the controller implements is on (the step's gate may be)."""
        return self.options.ideal and not self.thrust_lag

    def controller_options(self, thrust_lag_s: float, attitude_tau_s: float | None) -> LoopOptions | None:
        """The controller's :class:`LoopOptions` for a vehicle (None for the paper's loop).

        Parameters
        ----------
        thrust_lag_s : float
            The vehicle's thrust lag [s] (used when ``thrust_lag`` is on).
        attitude_tau_s : float or None
            The vehicle's attitude time constant [s] (used by the prediction and the
            feed-forward lead; None = :data:`~offboard_fxt.control.tuning.DEFAULT_ATTITUDE_TAU_S`).
        """
        if self.controller_ideal:
            return None
        from offboard_fxt.control.tuning import DEFAULT_ATTITUDE_TAU_S

        att = attitude_tau_s if attitude_tau_s is not None else DEFAULT_ATTITUDE_TAU_S
        uses_att = self.options.predict or self.options.feedforward_lead
        return dataclasses.replace(self.options, thrust_lag_s=thrust_lag_s if self.thrust_lag else 0.0,
                                   attitude_tau_s=att if uses_att else 0.0)

    def step_config(self, thrust_lag_s: float = 0.0, velocity_noise_m_s: float | None = None,
                    **overrides):
        """The control step's options (:class:`~offboard_fxt.control.step.StepConfig`):
        ``takeoff_gate`` -> a :class:`~offboard_fxt.control.step.LiftOffGate` with the ground
        thrust ramp and the vehicle's motor lag ``thrust_lag_s`` [s] for the lift-off decision,
        and the start-up blend (:class:`~offboard_fxt.control.step.StartupBlend`);
        ``setpoint_delay_s`` -> the transport delay; ``landing_approach`` -> a
        :class:`~offboard_fxt.control.step.LandingApproach` (``auto``: with ``takeoff_gate``,
        for the vehicle's ``velocity_noise_m_s`` [m/s], None = not stated, at or above
        :data:`~offboard_fxt.control.step.LANDING_NOISE_MIN_M_S`). ``overrides`` are further
        StepConfig fields (``rate_feedforward``). The one builder of the step's options, for
        ``fly`` and ``ControlStep.for_vehicle``."""
        from offboard_fxt.control.step import (
            LANDING_NOISE_MIN_M_S,
            LandingApproach,
            LiftOffGate,
            StartupBlend,
            StepConfig,
        )

        gate = (LiftOffGate(thrust_ramp_s=self.takeoff_ramp_s, thrust_lag_s=float(thrust_lag_s),
                            ground_tilt_max_deg=self.takeoff_tilt_max_deg)
                if self.takeoff_gate else None)
        # the first seconds: on the ground the gate's ramp, then the reference starts at the
        # state the vehicle lifts off in (or, started in the air, the one it is found in)
        # auto goes with the rest of the first and last seconds (the lift-off gate, which also
        # hands the touchdown to the autopilot): the paper's ideal loop stays ideal
        noisy = velocity_noise_m_s is not None and velocity_noise_m_s >= LANDING_NOISE_MIN_M_S
        soft = self.landing_approach == "always" or (
            self.landing_approach == "auto" and self.takeoff_gate and noisy)
        overrides.setdefault("landing", LandingApproach() if soft else None)
        return StepConfig(liftoff=gate, transport_delay_s=self.setpoint_delay_s,
                          startup=StartupBlend() if self.takeoff_gate else None, **overrides)


def loop_from_values(vals: Mapping[str, Any]) -> LoopConfig:
    """:class:`LoopConfig` from every field of :data:`LOOP_FIELDS` (already validated)."""
    tilt = vals["tilt_rate_max_deg_s"]
    auto = vals["velocity"] == "auto"
    opts = LoopOptions(
        predict=vals["predict"],
        thrust_rate_max=vals["thrust_rate_max"],
        tilt_rate_max_rad_s=None if tilt is None else math.radians(tilt),
        # auto: resolved once the vehicle's noise is known (LoopConfig.with_vehicle_noise)
        velocity="fused" if auto else vals["velocity"],
        velocity_cutoff_hz=vals["velocity_cutoff_hz"],
        velocity_fuse_tau_s=vals["velocity_fuse_tau_s"],
        feedforward_lead=vals["feedforward_lead"],
        tilt_decouple=vals["tilt_decouple"],
    )
    return LoopConfig(options=opts, thrust_lag=vals["thrust_lag"],
                      setpoint_delay_s=vals["setpoint_delay_s"],
                      takeoff_gate=vals["takeoff_gate"], takeoff_ramp_s=vals["takeoff_ramp_s"],
                      takeoff_tilt_max_deg=vals["takeoff_tilt_max_deg"],
                      velocity_auto=auto, tilt_activity_max_deg=vals["tilt_activity_max_deg"],
                      landing_approach=vals["landing_approach"])


def loop_config(section: Mapping[str, Any] | str | LoopConfig | None) -> LoopConfig:
    """A ``loop:`` section (or ``"auto"``, :data:`RECOMMENDED_LOOP`) as :class:`LoopConfig`.

    Parameters
    ----------
    section : mapping, "auto", LoopConfig or None
        The section's fields (:data:`LOOP_FIELDS`; None = the paper's ideal loop).

    Returns
    -------
    LoopConfig

    Raises
    ------
    ValueError
        ``"loop.<field>: ..."`` for an unknown field or a bad value.
    """
    if isinstance(section, LoopConfig):
        return section
    if section is None:
        section = {}
    if section == "auto":
        section = RECOMMENDED_LOOP
    if not isinstance(section, Mapping):
        raise ValueError(f"loop: expected a mapping of loop fields, 'auto' or None, got {section!r}")
    specs = {s.name: s for s in LOOP_FIELDS}
    vals: dict[str, Any] = {}
    for key, value in section.items():
        if key in _LOOP_OPTION_ONLY:
            raise ValueError(f"loop.{key}: not a loop field ({_LOOP_OPTION_ONLY[key]})")
        if key not in specs:
            raise ValueError(f"loop.{key}: unknown loop field, expected one of "
                             f"{', '.join(specs)}")
        vals[key] = specs[key].check(f"loop.{key}", value)
    for name, spec in specs.items():
        vals.setdefault(name, spec.default)
    return loop_from_values(vals)


def derived_gains(thrust_lag_s: float, attitude_tau_s: float | None,
                  velocity_noise_m_s: float | None, g_m_s2: float, loop: LoopConfig,
                  delay_s: float = 0.0, position_noise_m: float | None = None):
    """``gains: auto`` / ``observer: auto``: the gain rule for the vehicle's data and its loop.

    Parameters
    ----------
    thrust_lag_s, attitude_tau_s : float or None
        The vehicle's thrust lag and attitude time constant [s] (None attitude = the default).
    velocity_noise_m_s : float or None
        The velocity estimate's noise [m/s] (None = 0).
    g_m_s2 : float
        Gravity [m/s^2].
    loop : LoopConfig
        The loop (its ``predict`` compensates ``delay_s``; its ``tilt_activity_max_deg`` is
        the rule's activity budget).
    delay_s : float
        The loop delay (module docstring) [s].
    position_noise_m : float or None
        The position estimate's noise [m] (None = 0).

    Returns
    -------
    offboard_fxt.control.tuning.FlightGains
    """
    from offboard_fxt.control.tuning import DEFAULT_ATTITUDE_TAU_S, flight_gains

    att = attitude_tau_s if attitude_tau_s is not None else DEFAULT_ATTITUDE_TAU_S
    return flight_gains(thrust_lag_s, att, delay_s=delay_s, predicted=loop.options.predict,
                        velocity_noise_m_s=velocity_noise_m_s or 0.0,
                        position_noise_m=position_noise_m or 0.0, g_m_s2=g_m_s2,
                        tilt_activity_max_deg=loop.tilt_activity_max_deg)

