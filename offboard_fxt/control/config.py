"""Gains, observer parameters and limits: the one place for the defaults of control-law.md
section 13, each field declared with its :class:`~offboard_fxt.fieldspec.FieldSpec` (unit,
range, default, description, in the spirit of PX4's ``*_params.yaml``); and the one registry of
position controllers (:data:`CONTROLLERS`: name, gain class, controller class, whether it takes
the observer, attitude-loop defaults).

Every gain dataclass is frozen and validates itself on construction; :func:`make_gains` turns a
user mapping (a mission file's ``gains:`` block) into one, raising ``ValueError`` that names the
field and the bad value. A gain class may accept other names for its fields (its ``ALIASES``
class attribute, e.g. PX4's ``MPC_XY_P`` for the PX4-style baseline). Gain classes of
controllers defined elsewhere (``pid``, ``geometric``) are looked up lazily through the
registry; they declare their fields with :func:`~offboard_fxt.fieldspec.gain_field` so
:func:`gain_schema` reads them the same way.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from offboard_fxt.fieldspec import (
    FieldSpec,
    enum_field,
    flag_field,
    gain_field,
    validate_fields,
)

__all__ = ["CONTROLLERS", "CONTROLLER_NAMES", "ControllerEntry", "FieldSpec", "flag_field",
           "gain_field", "validate_fields"]


GAIN_MAX = 1e4
"""Largest value of any gain, observer parameter or loop rate of the control core (in its own
unit): a rate of 1e4 1/s is 40 times a 250 Hz loop, an acceleration of 1e4 m/s^2 is 1000 g; far
beyond it the law's output overflows to an invalid command at millimetre errors."""

_POS = dict(min=0.0, min_inclusive=False, max=GAIN_MAX)
_NONNEG = dict(min=0.0, max=GAIN_MAX)
_EXP = dict(min=0.0, max=1.0, min_inclusive=False, max_inclusive=False)


@dataclass(frozen=True)
class FxtGains:
    """Gains of the FxT surfaces (42)/(51), controllers (46)/(57) and the reaching law
    (control-law.md sections 8-10). Defaults: FxT position row of section 13."""

    c1: float = gain_field(1.0, "-", "Surface gain on Psi(e) (sliding-phase speed).", **_POS)
    c2: float = gain_field(1.0, "1/s", "Surface gain on e (linear part).", **_POS)
    b: float = gain_field(0.5, "-", "Surface exponent offset, 0 < b < 1.", **_EXP)
    delta: float = gain_field(0.05, "unit of e", "Switching threshold of Psi (51), 0 < delta < 1.", **_EXP)
    k1: float = gain_field(2.0, "-", "Reaching-law gain on |s|^eta tanh(s/eps).", **_POS)
    k2: float = gain_field(2.0, "1/s", "Reaching-law linear gain.", **_POS)
    br: float = gain_field(0.5, "-", "Reaching-law exponent offset, 0 < br < 1.", **_EXP)
    k3: float = gain_field(0.3, "unit of e/s^2", "Reaching-law gain on tanh(s/eps) (robustness margin).", **_NONNEG)
    eps: float = gain_field(0.05, "unit of s", "Smoothing width of tanh(s/eps).", **_POS)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class SmcGains:
    """Gains of the traditional SMC baseline and its tanh ablation (section 11).
    Defaults: SMC position row of section 13."""

    c: float = gain_field(2.0, "1/s", "Surface slope, s = e' + c e.", **_POS)
    k: float = gain_field(0.3, "unit of e/s^2", "Switching gain on sgn(s) (or tanh(s/eps)).", **_NONNEG)
    q: float = gain_field(2.0, "1/s", "Proportional reaching gain on s.", **_NONNEG)
    eps: float = gain_field(0.05, "unit of s", "Smoothing width of the tanh ablation.", **_POS)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class FtGains:
    """Gains of the finite-time NTSM baseline (Feng et al. 2002) and its tanh ablation
    (section 11). Defaults: FT position row of section 13."""

    bf: float = gain_field(2.0, "-", "Surface gain, s = e + sig(e')^(P/Q) / bf.", **_POS)
    p_over_q: float = gain_field(5.0 / 3.0, "-", "Terminal exponent P/Q, 1 < P/Q < 2.",
                                 min=1.0, max=2.0, min_inclusive=False, max_inclusive=False)
    k: float = gain_field(0.3, "unit of e/s^2", "Switching gain on sgn(s) (or tanh(s/eps)).", **_NONNEG)
    q: float = gain_field(2.0, "1/s", "Proportional reaching gain on s.", **_NONNEG)
    eps: float = gain_field(0.05, "unit of e", "Smoothing width of the tanh ablation.", **_POS)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class ObserverParams:
    """Adaptive predefined-time disturbance observer (section 7, eqs (20)-(23)).
    Defaults: section 13 (Tp from the paper, the rest assumed)."""

    tp_s: float = gain_field(2.0, "s", "Predefined time Tp.", **_POS)
    p: float = gain_field(0.5, "-", "Power offset of the injection, 0 < p < 1.", **_EXP)
    eps_o: float = gain_field(
        0.005, "m/s", "Smoothing width of tanh(sigma/eps_o), a velocity (position channels); "
        "keep it above the velocity estimate's noise (PX4 SIH: about 0.02 m/s).", **_POS)
    gamma: float = gain_field(200.0, "-", "Adaptation rate of khat.", **_NONNEG)
    mu: float = gain_field(0.001, "-", "Leakage of khat (trades drift against accuracy).", **_NONNEG)
    k0: float = gain_field(0.0, "m/s^2", "Initial adaptive gain khat(0).", **_NONNEG)
    sigma_dead_m_s: float = gain_field(
        0.0, "m/s", "Dead zone of the adaptation: |sigma| below it does not grow khat "
        "(about 2-3 x the velocity noise; 0 = the paper's law).", **_NONNEG)
    k_max: float | None = gain_field(
        None, "m/s^2", "Upper bound of khat (projection; None = unbounded, the paper's law).", **_POS)
    dhat_max_m_s2: float | None = gain_field(
        None, "m/s^2", "Clip of the disturbance estimate per axis (None = none, the paper's law).",
        **_POS)
    freeze_when_saturated: bool = flag_field(
        False, "Hold khat while the command is saturated (conditional integration).")

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.k_max is not None and self.k0 > self.k_max:
            raise ValueError(f"k0: {self.k0!r} is above k_max {self.k_max!r}")

    @property
    def robust(self) -> bool:
        """True when any safeguard beyond the paper's observer is on."""
        return (self.sigma_dead_m_s > 0 or self.k_max is not None or self.dhat_max_m_s2 is not None
                or self.freeze_when_saturated)

    def as_array(self):
        """``(Tp, p, eps_o, gamma, mu, k0)`` as a float array (layout of the numba kernels)."""
        import numpy as np

        return np.array([self.tp_s, self.p, self.eps_o, self.gamma, self.mu, self.k0])

    def safeguards_array(self):
        """``(sigma_dead, k_max or inf, dhat_max or inf)`` (layout of
        :func:`~offboard_fxt.control.functions.observer_robust_rhs`)."""
        import numpy as np

        return np.array([self.sigma_dead_m_s,
                         math.inf if self.k_max is None else self.k_max,
                         math.inf if self.dhat_max_m_s2 is None else self.dhat_max_m_s2])


@dataclass(frozen=True)
class Limits:
    """Guards of the thrust / desired-angle map eq (3) (section 3). Defaults: section 13.

    ``max_tilt_rad`` clips the desired roll and the desired pitch of eq (3) separately (as the
    spec states them; together they allow up to 48 deg of total tilt at 35 deg);
    ``max_total_tilt_rad`` (None = off, the paper's setting) limits the angle between the thrust
    vector and the vertical by scaling the horizontal virtual control, keeping the vertical one;
    ``uz_min_factor`` keeps ``U_z >= uz_min_factor * g`` so thrust stays positive;
    ``thrust_min_n``/``thrust_max_n`` clip the total thrust (None = unlimited above).
    """

    max_tilt_rad: float = gain_field(math.radians(35.0), "rad",
                                     "Clip of |phi_d| and |theta_d| (35 deg).",
                                     min=0.0, max=math.pi / 2, min_inclusive=False)
    uz_min_factor: float = gain_field(-0.8, "-", "U_z >= uz_min_factor * g (thrust stays positive).",
                                      min=-1.0, max=0.0, min_inclusive=False)
    thrust_min_n: float = gain_field(0.0, "N", "Lower clip of the total thrust.", **_NONNEG)
    thrust_max_n: float | None = gain_field(None, "N", "Upper clip of the total thrust (None = unlimited).",
                                            **_POS)
    max_total_tilt_rad: float | None = gain_field(
        None, "rad", "Limit of the thrust vector's total tilt (None = off).",
        min=0.0, max=math.pi / 2, min_inclusive=False, max_inclusive=False)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.thrust_max_n is not None and self.thrust_max_n < self.thrust_min_n:
            raise ValueError(
                f"thrust_max_n: {self.thrust_max_n!r} is below thrust_min_n {self.thrust_min_n!r}"
            )

    def as_array(self):
        """``(max_tilt_rad, uz_min_factor, thrust_min_n, thrust_max_n or inf,
        max_total_tilt_rad or inf)`` for the kernels."""
        import numpy as np

        tmax = math.inf if self.thrust_max_n is None else self.thrust_max_n
        total = math.inf if self.max_total_tilt_rad is None else self.max_total_tilt_rad
        return np.array([self.max_tilt_rad, self.uz_min_factor, self.thrust_min_n, tmax, total])


VELOCITY_SOURCES = ("raw", "filtered", "fused")
"""How the loop reads the velocity: the estimate as is, low-passed, or fused with the position
rate (:class:`~offboard_fxt.control.robust.VelocityFilter`)."""


@dataclass(frozen=True)
class LoopOptions:
    """How the position loop meets a real vehicle (control/robust.py); every default is the
    paper's ideal loop (instant motors, no delay, no rate limits), so the paper study is
    unchanged unless a mission opts in.

    ``thrust_lag_s`` comes from the vehicle (its motors' first-order time constant);
    ``predict`` moves the measured state forward to the time the command will act (state age +
    setpoint transport delay) before the law sees it; ``thrust_rate_max``/``tilt_rate_max_rad_s``
    limit how fast the setpoint may move (the vehicle's bandwidth); ``velocity`` chooses the
    velocity the loop trusts; ``tilt_decouple`` keeps a thrust dip from steepening the tilt of
    eq (3) (:func:`~offboard_fxt.control.functions.thrust_map`).
    """

    thrust_lag_s: float = gain_field(
        0.0, "s", "First-order time constant of the applied thrust behind the command "
        "(the motors; 0 = instant, the paper's assumption).", min=0.0, max=1.0)
    attitude_tau_s: float = gain_field(
        0.0, "s", "First-order time constant of the thrust axis behind the commanded one (the "
        "autopilot's attitude loop), used by the prediction (0 = the measured axis is held).",
        min=0.0, max=2.0)
    predict: bool = flag_field(
        False, "Predict the state forward to the time the command acts (state age + transport "
        "delay) before the control law.")
    thrust_rate_max: float | None = gain_field(
        None, "1/s", "Largest rate of the thrust command, in hover thrusts per second "
        "(None = unlimited).", **_POS)
    tilt_rate_max_rad_s: float | None = gain_field(
        None, "rad/s", "Largest angular rate of the commanded thrust direction (None = unlimited).",
        **_POS)
    velocity: str = enum_field(
        "raw", VELOCITY_SOURCES,
        "Velocity the loop uses: the autopilot's estimate as is, low-passed (filtered), or with "
        "the bias against its own position's rate removed (fused).")
    velocity_cutoff_hz: float = gain_field(
        8.0, "Hz", "Cut-off of the velocity low-pass (velocity: filtered).", **_POS)
    feedforward_lead: bool = flag_field(
        False, "Lead the law's feed-forward terms over the inner loop's lag (attitude_tau_s + "
        "thrust_lag_s horizontally, thrust_lag_s vertically): the observer's estimate, and the "
        "reference acceleration by the reference jerk.")
    velocity_fuse_tau_s: float = gain_field(
        0.3, "s", "Time constant of the velocity-bias estimate against the position's rate "
        "(velocity: fused); the position's noise enters as about its std over this time "
        "(PX4 SIH: 3 mm / 0.3 s = 0.01 m/s, half the velocity's own noise).", min=0.0, max=30.0,
        min_inclusive=False)
    tilt_decouple: bool = flag_field(
        False, "Find the tilt as if the vertical acceleration were no less than hover's, so a "
        "thrust below hover does not steepen it (PX4's MPC_ACC_DECOUPLE, on the side where "
        "eq (3) tilts more); the thrust keeps its vertical component.")

    def __post_init__(self) -> None:
        validate_fields(self)

    @property
    def ideal(self) -> bool:
        """True for the paper's loop (nothing of this class active)."""
        return self == LoopOptions()


@dataclass(frozen=True)
class CommandFilterParams:
    """Second-order command filter of section 3 (desired-angle derivatives)."""

    wf_rad_s: float = gain_field(40.0, "rad/s", "Natural frequency wf.", **_POS)
    zf: float = gain_field(1.0, "-", "Damping ratio zf.", min=0.0, max=100.0, min_inclusive=False)

    def __post_init__(self) -> None:
        validate_fields(self)


THR_MIN_NORM = 0.12
"""Lowest normalized thrust sent in flight (PX4 ``MPC_THR_MIN`` default): the floor of the
link's thrust model, of the control step built for a vehicle and of the PX4-style baseline."""


@dataclass(frozen=True)
class ControllerEntry:
    """One position controller of the registry.

    Attributes
    ----------
    name : str
        Name in mission files and on the command line.
    gains : str
        ``"module:Class"`` of its gain dataclass (looked up lazily, so a controller family whose
        module is missing only fails when asked for).
    factory : str
        ``"module:Class"`` of the controller (constructor convention: ``control/factory.py``).
    uses_observer : bool
        The factory builds the shared 3-channel disturbance observer and hands it in (else
        ``observer=None``).
    attitude : mapping or None
        Attitude-loop row of control-law.md section 13 (the gain dataclass defaults are the
        position row); set for the sliding-mode laws, which also exist as attitude laws.
    uses_loop : bool
        The controller implements :class:`LoopOptions` (thrust lag, prediction, rate limits,
        velocity source, feed-forward lead, tilt decoupling); giving them to one that does not is
        an error.
    """

    name: str
    gains: str
    factory: str
    uses_observer: bool = True
    attitude: Mapping[str, float] | None = None
    uses_loop: bool = True


_CORE = "offboard_fxt.control.config"
_LAWS = "offboard_fxt.control.controllers"
_FXT_ATT = dict(c1=3.0, c2=3.0, b=0.5, delta=0.02, k1=5.0, k2=5.0, br=0.5, k3=0.5, eps=0.02)
_SMC_ATT = dict(c=6.0, k=0.5, q=5.0, eps=0.02)
_FT_ATT = dict(bf=2.0, p_over_q=5.0 / 3.0, k=0.5, q=10.0, eps=0.02)

CONTROLLERS: dict[str, ControllerEntry] = {e.name: e for e in (
    ControllerEntry("fxt", f"{_CORE}:FxtGains", f"{_LAWS}:FxtPositionController", True, _FXT_ATT),
    ControllerEntry("fxt-singular", f"{_CORE}:FxtGains", f"{_LAWS}:FxtSingularPositionController",
                    True, _FXT_ATT),
    ControllerEntry("smc", f"{_CORE}:SmcGains", f"{_LAWS}:SmcPositionController", True, _SMC_ATT),
    ControllerEntry("smc-tanh", f"{_CORE}:SmcGains", f"{_LAWS}:SmcTanhPositionController", True,
                    _SMC_ATT),
    ControllerEntry("ft", f"{_CORE}:FtGains", f"{_LAWS}:FtPositionController", True, _FT_ATT),
    ControllerEntry("ft-tanh", f"{_CORE}:FtGains", f"{_LAWS}:FtTanhPositionController", True,
                    _FT_ATT),
    ControllerEntry("pid", "offboard_fxt.control.baselines.pid:PidGains",
                    "offboard_fxt.control.baselines.pid:PidPositionController",
                    uses_observer=False, uses_loop=False),
    ControllerEntry("geometric", "offboard_fxt.control.baselines.geometric:GeometricGains",
                    "offboard_fxt.control.baselines.geometric:GeometricPositionController",
                    uses_loop=False),
)}
"""The one registry of position controllers: name -> :class:`ControllerEntry`."""

CONTROLLER_NAMES: tuple[str, ...] = tuple(CONTROLLERS)
"""Every position controller name the factory knows."""

SLIDING_MODE_NAMES: tuple[str, ...] = tuple(n for n, e in CONTROLLERS.items() if e.attitude)
"""Controllers of control-law.md (they also exist as attitude laws in the simulation)."""


def load_ref(ref: str):
    """The object named by ``"module:Name"`` (ValueError when the module or name is missing)."""
    mod_name, cls_name = ref.split(":")
    try:
        mod = importlib.import_module(mod_name)
    except ModuleNotFoundError as exc:
        raise ValueError(f"controller module {mod_name} is not available ({exc})") from None
    try:
        return getattr(mod, cls_name)
    except AttributeError:
        raise ValueError(f"{mod_name} does not define {cls_name}") from None


def controller_entry(name: str) -> ControllerEntry:
    """The registry entry of controller ``name`` (ValueError naming the valid ones)."""
    try:
        return CONTROLLERS[name]
    except (KeyError, TypeError):
        raise ValueError(
            f"unknown controller {name!r}: expected one of {', '.join(CONTROLLERS)}"
        ) from None


def gain_class(name: str) -> type:
    """The gain dataclass of controller ``name``.

    Raises
    ------
    ValueError
        Unknown name, or its module is missing.
    """
    return load_ref(controller_entry(name).gains)


def default_gains(name: str, loop: str = "position"):
    """Default gains of controller ``name`` for ``loop`` ("position" or "attitude")."""
    entry = controller_entry(name)
    cls = load_ref(entry.gains)
    if loop == "position":
        return cls()
    if loop == "attitude":
        if not entry.attitude:
            raise ValueError(f"controller {name!r} has no attitude-loop form")
        return cls(**entry.attitude)
    raise ValueError(f"loop: expected 'position' or 'attitude', got {loop!r}")


def gain_schema(name: str, loop: str = "position") -> dict[str, FieldSpec]:
    """Schema of every gain of controller ``name``: field -> :class:`FieldSpec`.

    Parameters
    ----------
    name : str
        Controller name (one of :data:`CONTROLLER_NAMES`).
    loop : {"position", "attitude"}
        Which default row to report.

    Returns
    -------
    dict of str to FieldSpec
        Each spec named by its field, with the default of the row asked for.
    """
    defaults = default_gains(name, loop)
    return {f.name: dataclasses.replace(f.metadata["spec"], name=f.name,
                                        default=getattr(defaults, f.name))
            for f in dataclasses.fields(defaults)}


def _from_mapping(cls, base, mapping: Mapping[str, Any], what: str):
    if mapping is None:
        return base
    if isinstance(mapping, cls):
        return mapping
    if not isinstance(mapping, Mapping):
        raise ValueError(f"{what}: expected a mapping of field -> value, got {mapping!r}")
    names = {f.name for f in dataclasses.fields(cls)}
    aliases = getattr(cls, "ALIASES", {})
    values: dict[str, Any] = {}
    for key, value in mapping.items():
        name = aliases.get(key, key)
        if name not in names:
            raise ValueError(
                f"{key}: unknown {what} field, expected one of {', '.join(sorted(names))}"
            )
        if name in values:
            raise ValueError(f"{key}: {name} is given twice (as {name} and as its alias)")
        values[name] = value
    return dataclasses.replace(base, **values)


def make_gains(name: str, mapping: Mapping[str, Any] | None = None, loop: str = "position"):
    """Build the gain dataclass of controller ``name`` from a mapping over its defaults.

    Parameters
    ----------
    name : str
        Controller name.
    mapping : mapping or dataclass or None
        Fields to override (None = all defaults); a dataclass instance is returned as is.
    loop : {"position", "attitude"}
        Which default row the mapping overrides.

    Returns
    -------
    dataclass

    Raises
    ------
    ValueError
        Unknown controller, unknown field, or a value out of range; the message starts with
        the field name.
    """
    cls = gain_class(name)
    return _from_mapping(cls, default_gains(name, loop), mapping, f"{name} gains")


def make_observer_params(mapping: Mapping[str, Any] | ObserverParams | None = None) -> ObserverParams:
    """:class:`ObserverParams` from a mapping over the defaults (ValueError names the field)."""
    return _from_mapping(ObserverParams, ObserverParams(), mapping, "observer")


def make_loop_options(mapping: Mapping[str, Any] | LoopOptions | None = None) -> LoopOptions:
    """:class:`LoopOptions` from a mapping over the defaults (ValueError names the field)."""
    return _from_mapping(LoopOptions, LoopOptions(), mapping, "loop")


def make_limits(mapping: Mapping[str, Any] | Limits | None = None) -> Limits:
    """:class:`Limits` from a mapping over the defaults (ValueError names the field)."""
    return _from_mapping(Limits, Limits(), mapping, "limits")
