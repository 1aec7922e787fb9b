"""Gains, observer parameters and limits: the one place for the defaults of control-law.md
section 13, with a machine-readable schema per field (unit, min, max, default, description, in
the spirit of PX4's ``*_params.yaml``).

Every gain dataclass is frozen and validates itself on construction; :func:`make_gains` turns a
user mapping (a mission file's ``gains:`` block) into one, raising ``ValueError`` that names the
field and the bad value. Gain classes of controllers defined elsewhere (``pid``, ``geometric``)
are looked up lazily through :data:`GAIN_CLASSES`; they declare their fields with
:func:`gain_field` so :func:`gain_schema` reads them the same way.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class GainSpec:
    """Schema of one configuration field.

    Attributes
    ----------
    unit : str
        Physical unit (``"1/s"``, ``"m/s^2"``, ``"-"`` for dimensionless).
    min, max : float or None
        Admissible range (None = unbounded on that side).
    default : float or None
        Default value (None = "not set", e.g. an unlimited thrust).
    description : str
        One sentence for users.
    min_inclusive, max_inclusive : bool
        Whether the bounds themselves are admissible.
    """

    unit: str
    min: float | None
    max: float | None
    default: float | None
    description: str
    min_inclusive: bool = True
    max_inclusive: bool = True

    def check(self, name: str, value: Any) -> float | None:
        """Validate ``value`` for field ``name``; return it as a float (or None if allowed).

        Raises
        ------
        ValueError
            Naming the field, the bad value and the admissible range.
        """
        if self.unit == "bool":
            if not isinstance(value, bool):
                raise ValueError(f"{name}: expected true or false, got {value!r}")
            return value
        if value is None:
            if self.default is None:
                return None
            raise ValueError(f"{name}: a number is required, got None")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"{name}: expected a number [{self.unit}], got {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"{name}: expected a finite number [{self.unit}], got {value!r}")
        lo_ok = self.min is None or (v >= self.min if self.min_inclusive else v > self.min)
        hi_ok = self.max is None or (v <= self.max if self.max_inclusive else v < self.max)
        if not (lo_ok and hi_ok):
            raise ValueError(f"{name}: {value!r} is out of range, expected {self.range_text()}")
        return v

    def range_text(self) -> str:
        """Human-readable admissible range, e.g. ``0 < b < 1``."""
        lo = "" if self.min is None else f"{self.min:g} {'<=' if self.min_inclusive else '<'} "
        hi = "" if self.max is None else f" {'<=' if self.max_inclusive else '<'} {self.max:g}"
        return f"{lo}value{hi} [{self.unit}]"


def gain_field(default, unit, description, *, min=None, max=None, min_inclusive=True,
               max_inclusive=True):
    """A dataclass field carrying its :class:`GainSpec` in ``metadata["spec"]``.

    Parameters
    ----------
    default : float or None
        Default value.
    unit : str
        Physical unit.
    description : str
        One sentence for users.
    min, max : float, optional
        Admissible range.
    min_inclusive, max_inclusive : bool
        Whether the bounds are admissible.

    Returns
    -------
    dataclasses.Field
    """
    spec = GainSpec(unit, min, max, default, description, min_inclusive, max_inclusive)
    return dataclasses.field(default=default, metadata={"spec": spec})


def flag_field(default: bool, description: str):
    """A boolean dataclass field with a :class:`GainSpec` of unit ``"bool"``."""
    spec = GainSpec("bool", None, None, default, description)
    return dataclasses.field(default=default, metadata={"spec": spec})


def validate_fields(obj) -> None:
    """Check every :func:`gain_field` of a dataclass instance against its spec.

    Gain dataclasses call this from ``__post_init__``; the values are normalised to float.
    """
    for f in dataclasses.fields(obj):
        spec = f.metadata.get("spec")
        if spec is not None:
            object.__setattr__(obj, f.name, spec.check(f.name, getattr(obj, f.name)))


_POS = dict(min=0.0, min_inclusive=False)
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
    k3: float = gain_field(0.3, "unit of e/s^2", "Reaching-law gain on tanh(s/eps) (robustness margin).", min=0.0)
    eps: float = gain_field(0.05, "unit of s", "Smoothing width of tanh(s/eps).", **_POS)

    def __post_init__(self) -> None:
        validate_fields(self)


@dataclass(frozen=True)
class SmcGains:
    """Gains of the traditional SMC baseline and its tanh ablation (section 11).
    Defaults: SMC position row of section 13."""

    c: float = gain_field(2.0, "1/s", "Surface slope, s = e' + c e.", **_POS)
    k: float = gain_field(0.3, "unit of e/s^2", "Switching gain on sgn(s) (or tanh(s/eps)).", min=0.0)
    q: float = gain_field(2.0, "1/s", "Proportional reaching gain on s.", min=0.0)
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
    k: float = gain_field(0.3, "unit of e/s^2", "Switching gain on sgn(s) (or tanh(s/eps)).", min=0.0)
    q: float = gain_field(2.0, "1/s", "Proportional reaching gain on s.", min=0.0)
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
    gamma: float = gain_field(200.0, "-", "Adaptation rate of khat.", min=0.0)
    mu: float = gain_field(0.001, "-", "Leakage of khat (trades drift against accuracy).", min=0.0)
    k0: float = gain_field(0.0, "m/s^2", "Initial adaptive gain khat(0).", min=0.0)
    sigma_dead_m_s: float = gain_field(
        0.0, "m/s", "Dead zone of the adaptation: |sigma| below it does not grow khat "
        "(about 2-3 x the velocity noise; 0 = the paper's law).", min=0.0)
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
    thrust_min_n: float = gain_field(0.0, "N", "Lower clip of the total thrust.", min=0.0)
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
    velocity the loop trusts.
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
    velocity: str = dataclasses.field(default="raw", metadata={"spec": None})
    velocity_cutoff_hz: float = gain_field(
        8.0, "Hz", "Cut-off of the velocity low-pass (velocity: filtered).", **_POS)
    velocity_fuse_tau_s: float = gain_field(
        0.5, "s", "Time constant of the velocity-bias estimate against the position's rate "
        "(velocity: fused).", **_POS)

    def __post_init__(self) -> None:
        validate_fields(self)
        if self.velocity not in VELOCITY_SOURCES:
            raise ValueError(f"velocity: expected one of {', '.join(VELOCITY_SOURCES)}, "
                             f"got {self.velocity!r}")

    @property
    def ideal(self) -> bool:
        """True for the paper's loop (nothing of this class active)."""
        return self == LoopOptions()


@dataclass(frozen=True)
class CommandFilterParams:
    """Second-order command filter of section 3 (desired-angle derivatives)."""

    wf_rad_s: float = gain_field(40.0, "rad/s", "Natural frequency wf.", **_POS)
    zf: float = gain_field(1.0, "-", "Damping ratio zf.", **_POS)

    def __post_init__(self) -> None:
        validate_fields(self)


# name -> "module:Class" of its gain dataclass; looked up lazily so controllers defined in
# modules that are not present yet do not break this one.
GAIN_CLASSES: dict[str, str] = {
    "fxt": "offboard_fxt.control.config:FxtGains",
    "fxt-singular": "offboard_fxt.control.config:FxtGains",
    "smc": "offboard_fxt.control.config:SmcGains",
    "smc-tanh": "offboard_fxt.control.config:SmcGains",
    "ft": "offboard_fxt.control.config:FtGains",
    "ft-tanh": "offboard_fxt.control.config:FtGains",
    "pid": "offboard_fxt.control.baselines.pid:PidGains",
    "geometric": "offboard_fxt.control.baselines.geometric:GeometricGains",
}

CONTROLLER_NAMES: tuple[str, ...] = tuple(GAIN_CLASSES)
"""Every position controller name the factory knows."""

SLIDING_MODE_NAMES: tuple[str, ...] = ("fxt", "fxt-singular", "smc", "smc-tanh", "ft", "ft-tanh")
"""Controllers of control-law.md (they also exist as attitude laws in the simulation)."""

# Attitude-loop rows of section 13 (the dataclass defaults are the position rows).
_ATTITUDE_DEFAULTS: dict[str, dict[str, float]] = {
    "fxt": dict(c1=3.0, c2=3.0, b=0.5, delta=0.02, k1=5.0, k2=5.0, br=0.5, k3=0.5, eps=0.02),
    "smc": dict(c=6.0, k=0.5, q=5.0, eps=0.02),
    "ft": dict(bf=2.0, p_over_q=5.0 / 3.0, k=0.5, q=10.0, eps=0.02),
}
_ATTITUDE_DEFAULTS["fxt-singular"] = _ATTITUDE_DEFAULTS["fxt"]
_ATTITUDE_DEFAULTS["smc-tanh"] = _ATTITUDE_DEFAULTS["smc"]
_ATTITUDE_DEFAULTS["ft-tanh"] = _ATTITUDE_DEFAULTS["ft"]


def _load(ref: str):
    mod_name, cls_name = ref.split(":")
    try:
        mod = importlib.import_module(mod_name)
    except ModuleNotFoundError as exc:
        raise ValueError(f"controller module {mod_name} is not available ({exc})") from None
    try:
        return getattr(mod, cls_name)
    except AttributeError:
        raise ValueError(f"{mod_name} does not define {cls_name}") from None


def _check_name(name: str) -> None:
    if name not in GAIN_CLASSES:
        raise ValueError(
            f"unknown controller {name!r}: expected one of {', '.join(CONTROLLER_NAMES)}"
        )


def gain_class(name: str) -> type:
    """The gain dataclass of controller ``name``.

    Raises
    ------
    ValueError
        Unknown name, or its module is missing.
    """
    _check_name(name)
    return _load(GAIN_CLASSES[name])


def default_gains(name: str, loop: str = "position"):
    """Default gains of controller ``name`` for ``loop`` ("position" or "attitude")."""
    cls = gain_class(name)
    if loop == "position":
        return cls()
    if loop == "attitude":
        if name not in _ATTITUDE_DEFAULTS:
            raise ValueError(f"controller {name!r} has no attitude-loop form")
        return cls(**_ATTITUDE_DEFAULTS[name])
    raise ValueError(f"loop: expected 'position' or 'attitude', got {loop!r}")


def gain_schema(name: str, loop: str = "position") -> dict[str, GainSpec]:
    """Schema of every gain of controller ``name``: field -> :class:`GainSpec`.

    Parameters
    ----------
    name : str
        Controller name (one of :data:`CONTROLLER_NAMES`).
    loop : {"position", "attitude"}
        Which default row to report.

    Returns
    -------
    dict of str to GainSpec
    """
    defaults = default_gains(name, loop)
    external = _module_schema(type(defaults))
    out = {}
    for f in dataclasses.fields(defaults):
        spec = f.metadata.get("spec")
        if spec is None and f.name in external:
            e = external[f.name]
            spec = GainSpec(getattr(e, "unit", "-"), getattr(e, "min", None),
                            getattr(e, "max", None), None, getattr(e, "description", ""))
        if spec is None:
            spec = GainSpec("-", None, None, None, "")
        out[f.name] = dataclasses.replace(spec, default=getattr(defaults, f.name))
    return out


def _module_schema(cls) -> dict:
    """A schema declared beside a gain class instead of in field metadata: the module-level
    dict (e.g. ``PID_SCHEMA``) whose keys are the class's field names."""
    names = {f.name for f in dataclasses.fields(cls)}
    mod = importlib.import_module(cls.__module__)
    for attr in dir(mod):
        if attr.endswith("_SCHEMA"):
            obj = getattr(mod, attr)
            if isinstance(obj, dict) and set(obj) == names:
                return obj
    return {}


def _from_mapping(cls, base, mapping: Mapping[str, Any], what: str):
    if mapping is None:
        return base
    if isinstance(mapping, cls):
        return mapping
    if not isinstance(mapping, Mapping):
        raise ValueError(f"{what}: expected a mapping of field -> value, got {mapping!r}")
    names = {f.name for f in dataclasses.fields(cls)}
    for key in mapping:
        if key not in names:
            raise ValueError(
                f"{key}: unknown {what} field, expected one of {', '.join(sorted(names))}"
            )
    return dataclasses.replace(base, **dict(mapping))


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
