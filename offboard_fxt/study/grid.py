"""The study's vocabulary: the vehicle parameters it varies, the grid over them and its flights.

A study vehicle is PX4 SIH's quadx (``sitl_plant`` ``family:`` member) with six things changed:
the motors' time constant, the attitude loop's bandwidth, the estimate's velocity noise and its
delay, the thrust-to-weight ratio and the disturbance. A grid is a list of *planes*: two axes
swept over their values, the other four at their nominal values, so every robustness map is one
plane and the nominal vehicle is shared by all planes (flown once).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from offboard_fxt.errors import UserError

ATTITUDE_TAU_NOMINAL_S = 0.175
"""Attitude-loop time constant of sih_quadx at PX4's default gains [s] (63 % rise of a 5 deg tilt
step, ``offboard_fxt/examples/vehicles/sih_quadx.yaml``); a member with bandwidth factor ``att``
is stated as ``0.175 / att`` (the loop's bandwidth scales with its gains)."""


@dataclass(frozen=True)
class Axis:
    """One vehicle parameter the study varies.

    Attributes
    ----------
    name : str
        Field of :class:`StudyVehicle`.
    unit : str
        Unit of the values.
    nominal : float or str
        Value when the axis is not swept.
    label : str
        Axis label of the figures.
    """

    name: str
    unit: str
    nominal: float | str
    label: str


AXES: dict[str, Axis] = {a.name: a for a in (
    Axis("lag_s", "s", 0.05, "motor time constant [s]"),
    Axis("att", "-", 1.0, "attitude bandwidth (x PX4 default)"),
    Axis("noise_m_s", "m/s", 0.021, "velocity noise std [m/s]"),
    Axis("delay_s", "s", 0.014, "estimate delay [s]"),
    Axis("tw", "-", 2.04, "thrust-to-weight [-]"),
    Axis("disturbance", "", "case1", "disturbance"),
)}
"""The six axes, in the order of :class:`StudyVehicle`'s fields. Nominal values are PX4 SIH's:
SIH_T_TAU 0.05 s, PX4 default attitude gains, 0.021 m/s velocity noise and 14 ms delay as
measured on PX4 v1.16 SIH (``sitl_plant/airframes/sih_quadx.yaml``), thrust-to-weight 20 N /
9.81 N, the paper's case-1 disturbance."""

DISTURBANCES = ("none", "case1", "case2", "wind")
"""Disturbance names of the grid: control-law.md section 13's cases and ``wind`` (3 m/s mean
from the north with 1 m/s gusts, through the airframe's drag)."""

WIND = "wind:3,0,0,1"
"""What ``wind`` stands for (``sitl_plant`` disturbance text, NED m/s)."""


@dataclass(frozen=True)
class StudyVehicle:
    """One vehicle of the grid.

    Attributes
    ----------
    lag_s : float
        Motors' first-order time constant, both ways [s] (0.005-0.2).
    att : float
        Attitude-loop bandwidth factor relative to PX4's defaults on sih_quadx (0.25-4).
    noise_m_s : float
        Std of the reported velocity's white noise [m/s]; the position and attitude noise keep
        sih_quadx's ratio to it. 0 reports the truth (with the delay).
    delay_s : float
        Delay of the reported state [s] (0-0.2).
    tw : float
        Thrust-to-weight ratio (1.2-6).
    disturbance : str
        One of :data:`DISTURBANCES`.
    """

    lag_s: float = 0.05
    att: float = 1.0
    noise_m_s: float = 0.021
    delay_s: float = 0.014
    tw: float = 2.04
    disturbance: str = "case1"

    def __post_init__(self) -> None:
        checks = (("lag_s", 0.005, 0.2), ("att", 0.25, 4.0), ("noise_m_s", 0.0, 0.5),
                  ("delay_s", 0.0, 0.2), ("tw", 1.2, 6.0))
        for name, lo, hi in checks:
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and lo <= v <= hi):
                raise UserError(f"study vehicle: {name} must be in [{lo:g}, {hi:g}], got {v!r}")
        if self.disturbance not in DISTURBANCES:
            raise UserError(f"study vehicle: disturbance must be one of {', '.join(DISTURBANCES)}, "
                            f"got {self.disturbance!r}")

    @property
    def attitude_tau_s(self) -> float:
        """Attitude-loop time constant the gain rules are told [s] (:data:`ATTITUDE_TAU_NOMINAL_S` / att)."""
        return ATTITUDE_TAU_NOMINAL_S / self.att

    @property
    def disturbance_text(self) -> str:
        """The plant's disturbance text."""
        return WIND if self.disturbance == "wind" else self.disturbance

    def as_dict(self) -> dict:
        """Fields as a plain mapping (table columns)."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Plane:
    """Two axes swept over their values (the others nominal): one robustness map.

    Attributes
    ----------
    x, y : str
        Axis names (:data:`AXES`).
    x_values, y_values : tuple
        Values of each.
    """

    x: str
    x_values: tuple
    y: str
    y_values: tuple

    def __post_init__(self) -> None:
        for a in (self.x, self.y):
            if a not in AXES:
                raise UserError(f"study plane: unknown axis {a!r} (axes: {', '.join(AXES)})")
        if self.x == self.y:
            raise UserError(f"study plane: the two axes must differ, got {self.x!r} twice")

    def vehicles(self, base: StudyVehicle) -> list[StudyVehicle]:
        """Every vehicle of the plane, ``base`` elsewhere."""
        return [dataclasses.replace(base, **{self.x: a, self.y: b})
                for a, b in itertools.product(self.x_values, self.y_values)]


@dataclass(frozen=True)
class Flight:
    """One flight of the study: a controller on a vehicle with a seed.

    Attributes
    ----------
    controller : str
        Study controller name (:data:`offboard_fxt.study.tuning.STUDY_CONTROLLERS`).
    vehicle : StudyVehicle
    seed : int
        Seed of the disturbance, the IMU and the estimate's noise.
    duration_s : float
        Flight length [s].
    rate_hz : float
        Control rate [Hz] (the state is sampled and a setpoint sent once per tick).
    """

    controller: str
    vehicle: StudyVehicle
    seed: int = 1
    duration_s: float = 30.0
    rate_hz: float = 100.0

    def row(self) -> dict:
        """The flight's identifying columns of the table."""
        return {"controller": self.controller, **self.vehicle.as_dict(), "seed": self.seed,
                "duration_s": self.duration_s, "rate_hz": self.rate_hz}


@dataclass(frozen=True)
class StudySpec:
    """A study: controllers x grid planes x seeds.

    Attributes
    ----------
    controllers : tuple of str
    planes : tuple of Plane
    seeds : tuple of int
    duration_s, rate_hz : float
        Every flight's length [s] and control rate [Hz].
    base : StudyVehicle
        The nominal vehicle.
    chunk : int
        Flights per task (one task is simulated at once and saved at once).
    """

    controllers: tuple[str, ...]
    planes: tuple[Plane, ...]
    seeds: tuple[int, ...] = (1, 2, 3)
    duration_s: float = 30.0
    rate_hz: float = 100.0
    base: StudyVehicle = field(default_factory=StudyVehicle)
    chunk: int = 32

    def vehicles(self) -> list[StudyVehicle]:
        """Distinct vehicles of all planes, in plane order."""
        seen: dict[StudyVehicle, None] = {}
        for p in self.planes:
            for v in p.vehicles(self.base):
                seen.setdefault(v, None)
        return list(seen)

    def flights(self) -> list[Flight]:
        """Every flight, controller-major."""
        return [Flight(c, v, s, self.duration_s, self.rate_hz)
                for c in self.controllers for v in self.vehicles() for s in self.seeds]

    def to_dict(self) -> dict:
        """Plain settings (recorded in the output directory; a resumed study must match)."""
        d = dataclasses.asdict(self)
        d["planes"] = [dataclasses.asdict(p) for p in self.planes]
        return json.loads(json.dumps(d))


@dataclass(frozen=True)
class StudyTask:
    """A chunk of flights of one controller: the unit of work and of the resumable store.

    Attributes
    ----------
    controller : str
    flights : tuple of Flight
    batched : bool
        Fly them with the batched simulator (else one at a time on ``SimVehicle``).
    """

    controller: str
    flights: tuple[Flight, ...]
    batched: bool = True

    @property
    def key(self) -> str:
        """Stable name of the chunk (a digest of its flights and path)."""
        text = json.dumps([f.row() for f in self.flights] + [self.batched], sort_keys=True)
        return hashlib.sha1(text.encode()).hexdigest()[:16]


def make_tasks(flights: Sequence[Flight], chunk: int, batched: bool = True) -> list[StudyTask]:
    """Chunks of at most ``chunk`` flights of one controller each."""
    by_ctrl: dict[str, list[Flight]] = {}
    for f in flights:
        by_ctrl.setdefault(f.controller, []).append(f)
    tasks = []
    for name, fl in by_ctrl.items():
        for i in range(0, len(fl), max(1, chunk)):
            tasks.append(StudyTask(name, tuple(fl[i:i + chunk]), batched))
    return tasks


def parse_values(axis: str, text: str) -> tuple:
    """Values of an axis from ``a,b,c`` (numbers, or disturbance names)."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    if not parts:
        raise UserError(f"--plane: no values for {axis}")
    if axis == "disturbance":
        return tuple(parts)
    try:
        return tuple(float(p) for p in parts)
    except ValueError:
        raise UserError(f"--plane: {axis} values must be numbers, got {text!r}") from None


def parse_plane(text: str) -> Plane:
    """``AXIS=v1,v2,..:AXIS=v1,v2,..`` -> :class:`Plane`."""
    try:
        a, b = text.split(":")
        xa, xv = a.split("=")
        ya, yv = b.split("=")
    except ValueError:
        raise UserError(f"--plane {text!r}: expected AXIS=v1,v2:AXIS=v1,v2") from None
    xa, ya = xa.strip(), ya.strip()
    return Plane(xa, parse_values(xa, xv), ya, parse_values(ya, yv))


def distinct(values: Iterable) -> list:
    """Values in first-seen order without repeats."""
    return list(dict.fromkeys(values))
