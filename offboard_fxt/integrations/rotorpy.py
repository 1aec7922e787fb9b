"""rotorpy as a plant: the recommended loop as a rotorpy controller, on rotorpy's ``cmd_ctatt``
interface (collective thrust in newtons + attitude quaternion).

rotorpy (``pip install "offboard-fxt[rotorpy]"``) is imported only when something here is
used. :class:`FxtController` is a rotorpy controller object (``update(t, state, flat_output)``
returning ``cmd_thrust`` and ``cmd_q``) built from a rotorpy vehicle's parameter dictionary by
:func:`vehicle_data`: thrust ceiling and floor from its rotor limits, thrust lag from its motor
time constant, attitude time constant from its ``cmd_ctatt`` attitude loop; the step is
:meth:`offboard_fxt.control.step.ControlStep.for_vehicle` with everything else derived (gains,
observer and loop ``"auto"``). :func:`fly` runs one flight with a wind profile, rotorpy's own
SE(3) controller (:func:`se3_controller`) as the baseline beside it.

rotorpy's conventions match the controller's: world z up, body z along the thrust, quaternions
scalar-last ``[x, y, z, w]`` (reordered here), positions in metres.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import sys
import time
import types
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from offboard_fxt.control.step import ControlStep
from offboard_fxt.control.thrust import DEFAULT_FLOOR_HOVERS
from offboard_fxt.types import Reference, VehicleState

__all__ = ["VEHICLES", "WIND_CASES", "FlightRecord", "FxtController", "ReferenceTrajectory",
           "attitude_tau_s", "dryden_wind", "fly", "hover_state", "require_rotorpy",
           "se3_controller", "vehicle_data", "vehicle_params", "wind_profile"]

INSTALL_HINT = 'rotorpy is not installed: pip install "offboard-fxt[rotorpy]"'

G_M_S2 = 9.81
"""rotorpy's gravity [m/s^2] (``Multirotor.g``)."""

# The cmd_ctatt attitude loop rotorpy's hummingbird parameters state (kp_att, kd_att): critically
# damped at 23 rad/s. rotorpy's default for a parameter set that states none (3000, 360) asks for
# more moment than PX4 SIH's 5 N rotors have: on the SIH set rotorpy's own SE(3) controller falls
# 1.8 m on a 10 cm step, rotors saturating both ways.
_ATTITUDE_GAINS = {"kp_att": 544.0, "kd_att": 46.64}

_X500_ARM_M = 0.1768
_X500: dict = {
    # the x500 of PX4's gz models / the bundled plant (sitl_plant/airframes/x500.yaml): 2 kg,
    # Holybro X500 geometry, motor constant 8.55e-6 N/(rad/s)^2 to 1000 rad/s (34.2 N, hover 0.57),
    # motor lag the mean of its 12.5 ms spin-up and 25 ms spin-down, rotor torque 0.016 N m/N
    "mass": 2.0, "Ixx": 0.0217, "Iyy": 0.0217, "Izz": 0.040, "Ixy": 0.0, "Ixz": 0.0, "Iyz": 0.0,
    "num_rotors": 4,
    "rotor_pos": {"r1": (_X500_ARM_M, -_X500_ARM_M, 0.0), "r2": (-_X500_ARM_M, _X500_ARM_M, 0.0),
                  "r3": (_X500_ARM_M, _X500_ARM_M, 0.0), "r4": (-_X500_ARM_M, -_X500_ARM_M, 0.0)},
    "rotor_directions": (-1, -1, 1, 1), "rI": (0.0, 0.0, 0.0),
    "c_Dx": 1e-2, "c_Dy": 1e-2, "c_Dz": 1e-2,
    "k_eta": 8.54858e-6, "k_m": 8.54858e-6 * 0.016, "k_d": 0.0, "k_z": 0.0, "k_h": 0.0,
    "k_flap": 0.0, "tau_m": 0.01875, "rotor_speed_min": 0.0, "rotor_speed_max": 1000.0,
    "motor_noise_std": 0.0, **_ATTITUDE_GAINS,
}

VEHICLES = ("x500", "sih_quadx")
"""Names :func:`vehicle_params` knows: an x500-like quad and rotorpy's own PX4 SIH quadx set."""


def require_rotorpy():
    """The ``rotorpy`` package (ImportError with the install command when it is missing)."""
    try:
        return importlib.import_module("rotorpy")
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.split(".")[0] == "rotorpy":
            raise ImportError(INSTALL_HINT) from None
        raise


def vehicle_params(name: str) -> dict:
    """A rotorpy vehicle parameter dictionary.

    Parameters
    ----------
    name : {"x500", "sih_quadx"}
        ``sih_quadx`` is rotorpy's ``px4_sihsim_quadx_params`` (PX4 SIH's 1 kg quad, 5 N rotors,
        50 ms motors) with the hummingbird's ``cmd_ctatt`` attitude gains (its own defaults
        saturate these rotors); ``x500`` is an x500-like 2 kg quad with the same attitude gains.

    Returns
    -------
    dict
        A fresh dictionary (numpy arrays where rotorpy wants them).
    """
    if name == "sih_quadx":
        require_rotorpy()
        from rotorpy.vehicles.px4_sihsim_quadx_params import quad_params

        return {**quad_params, **_ATTITUDE_GAINS}
    if name == "x500":
        p = dict(_X500)
        p["rotor_pos"] = {k: np.array(v) for k, v in _X500["rotor_pos"].items()}
        p["rotor_directions"] = np.array(_X500["rotor_directions"])
        p["rI"] = np.array(_X500["rI"])
        return p
    raise ValueError(f"vehicle: expected one of {', '.join(VEHICLES)}, got {name!r}")


def attitude_tau_s(params: Mapping) -> float:
    """Time constant of a rotorpy vehicle's ``cmd_ctatt`` attitude loop [s]: the 63 % rise of the
    tilt after a small tilt step, for the loop ``theta'' = -kp_att e - kd_att theta'`` behind the
    motors' first-order lag ``tau_m`` (``kp_att / (tau_m s^3 + s^2 + kd_att s + kp_att)``).

    Parameters
    ----------
    params : mapping
        rotorpy parameters (``kp_att``, ``kd_att`` default to rotorpy's 3000 and 360).
    """
    from scipy import signal

    kp = float(params.get("kp_att", 3000.0))
    kd = float(params.get("kd_att", 360.0))
    tau_m = float(params["tau_m"])
    t = np.linspace(0.0, 3.0, 30001)
    _, y = signal.step(signal.lti([kp], [tau_m, 1.0, kd, kp]), T=t)
    return float(t[int(np.argmax(y >= 1.0 - math.exp(-1.0)))])


def vehicle_data(params: Mapping) -> dict:
    """``ControlStep.for_vehicle`` keyword arguments for a rotorpy vehicle (newtons out).

    Parameters
    ----------
    params : mapping
        rotorpy vehicle parameters.

    Returns
    -------
    dict
        ``mass_kg``, ``g_m_s2``, ``thrust_max_n`` (every rotor at ``rotor_speed_max``),
        ``thrust_min_n`` (every rotor at ``rotor_speed_min``, at least
        :data:`~offboard_fxt.control.thrust.DEFAULT_FLOOR_HOVERS` of the weight, which keeps
        attitude authority), ``thrust_lag_s`` (``tau_m``), ``attitude_tau_s``
        (:func:`attitude_tau_s`) and ``velocity_noise_m_s`` 0 (rotorpy hands over its exact state).
    """
    n, k = int(params["num_rotors"]), float(params["k_eta"])
    mass = float(params["mass"])
    floor = max(n * k * float(params["rotor_speed_min"]) ** 2, DEFAULT_FLOOR_HOVERS * mass * G_M_S2)
    return {"mass_kg": mass, "g_m_s2": G_M_S2,
            "thrust_max_n": n * k * float(params["rotor_speed_max"]) ** 2, "thrust_min_n": floor,
            "thrust_lag_s": float(params["tau_m"]), "attitude_tau_s": attitude_tau_s(params),
            "velocity_noise_m_s": 0.0}


def _reference(t_s: float, flat: Mapping) -> Reference:
    return Reference(t_s, flat["x"], flat.get("x_dot", np.zeros(3)), flat.get("x_ddot", np.zeros(3)),
                     yaw_rad=float(flat.get("yaw", 0.0)), yaw_rate_rad_s=float(flat.get("yaw_dot", 0.0)),
                     jerk_enu_m_s3=flat.get("x_dddot", np.zeros(3)))


def _ahead(ref: Reference, dt_s: float) -> Reference:
    """``ref`` moved ``dt_s`` ahead along its own derivatives (a flat output gives no more)."""
    p, v, a, j = ref.pos_enu_m, ref.vel_enu_m_s, ref.acc_enu_m_s2, ref.jerk_enu_m_s3
    return Reference(ref.t_s + dt_s, p + v * dt_s + a * (dt_s**2 / 2) + j * (dt_s**3 / 6),
                     v + a * dt_s + j * (dt_s**2 / 2), a + j * dt_s,
                     yaw_rad=ref.yaw_rad + ref.yaw_rate_rad_s * dt_s,
                     yaw_rate_rad_s=ref.yaw_rate_rad_s, jerk_enu_m_s3=j)


class FxtController:
    """A rotorpy controller (``update(t, state, flat_output) -> control dict``) running
    :class:`~offboard_fxt.control.step.ControlStep` on ``cmd_ctatt``.

    Parameters
    ----------
    params : mapping
        The rotorpy vehicle's parameters (:func:`vehicle_data` reads them).
    t_step : float
        The simulator's step [s]: each command is held for it, so the loop delay is
        ``t_step / 2`` (zero-order hold, :mod:`offboard_fxt.control.vehicle`).
    reference : callable, optional
        ``t_s -> Reference``: sampled at the time the command acts (else ``flat_output``,
        extrapolated along its derivatives to that time).
    controller : str
        Controller name (default ``fxt``).
    **overrides
        Further ``ControlStep.for_vehicle`` arguments (``gains``, ``observer``, ``loop``, a
        vehicle field).

    Attributes
    ----------
    step : ControlStep
    last : StepOutput or None
        Output of the last update.
    cost_s : list of float
        Wall time of each ``ControlStep.update`` [s].
    """

    def __init__(self, params: Mapping, *, t_step: float, reference: Callable[[float], Reference] | None = None,
                 controller: str = "fxt", **overrides) -> None:
        if not (t_step > 0 and math.isfinite(t_step)):
            raise ValueError(f"t_step: expected a number > 0 [s], got {t_step!r}")
        kw = vehicle_data(params)
        kw.update(overrides)
        kw.setdefault("delay_s", t_step / 2)
        self.delay_s = float(kw["delay_s"])
        self.step = ControlStep.for_vehicle(controller, **kw)
        # for the control dict's cmd_motor_speeds (rotorpy's Environment plots it); a vehicle
        # without the rotor constants gets NaN there
        try:
            self._rotor_gain = float(params["k_eta"]) * int(params.get("num_rotors", 4))
        except (KeyError, TypeError, ValueError):
            self._rotor_gain = math.nan
        self.reference = reference
        self.last = None
        self.cost_s: list[float] = []

    def update(self, t: float, state: Mapping, flat_output: Mapping) -> dict:
        """The command for rotorpy's ``state`` at ``t`` [s]: ``cmd_thrust`` [N] and ``cmd_q``
        (``[x, y, z, w]``), the keys ``cmd_ctatt`` reads, with ``cmd_w`` and ``cmd_moment``
        zero and ``cmd_motor_speeds`` [rad/s] the equal rotor speeds that give ``cmd_thrust``
        (``sqrt(T / (num_rotors k_eta))``; not read by ``cmd_ctatt``, there for rotorpy's
        ``Environment``, whose plots need it)."""
        q = state["q"]
        st = VehicleState(t, state["x"], state["v"], (q[3], q[0], q[1], q[2]), state["w"])
        ahead = self.delay_s if self.step.predicts else 0.0
        if self.reference is not None:
            ref = self.reference(t + ahead)
        else:
            ref = _reference(t, flat_output)
            ref = _ahead(ref, ahead) if ahead > 0.0 else ref
        t0 = time.perf_counter()
        out = self.step.update(st, ref, delay_s=self.delay_s)
        self.cost_s.append(time.perf_counter() - t0)
        if out.valid:
            self.last = out
        if self.last is None:
            raise RuntimeError(f"the control step gave no valid command at t = {t:.3f} s")
        w, x, y, z = self.last.q_wxyz
        thrust = float(self.last.thrust_n)
        speed = math.sqrt(max(thrust, 0.0) / self._rotor_gain) if self._rotor_gain > 0.0 else math.nan
        return {"cmd_thrust": thrust, "cmd_q": np.array([x, y, z, w]), "cmd_w": np.zeros(3),
                "cmd_moment": np.zeros(3), "cmd_motor_speeds": np.full(4, speed)}


def se3_controller(params: Mapping):
    """rotorpy's own SE(3) controller (Lee et al.) for the baseline."""
    require_rotorpy()
    from rotorpy.controllers.quadrotor_control import SE3Control

    return SE3Control(dict(params))


class ReferenceTrajectory:
    """A ``t_s -> Reference`` function as a rotorpy trajectory (``update(t) -> flat outputs``)."""

    def __init__(self, reference: Callable[[float], Reference]) -> None:
        self.reference = reference

    def update(self, t: float) -> dict:
        """rotorpy flat outputs at ``t`` [s]."""
        r = self.reference(t)
        return {"x": r.pos_enu_m, "x_dot": r.vel_enu_m_s, "x_ddot": r.acc_enu_m_s2,
                "x_dddot": r.jerk_enu_m_s3, "x_ddddot": np.zeros(3), "yaw": r.yaw_rad,
                "yaw_dot": r.yaw_rate_rad_s, "yaw_ddot": r.yaw_acc_rad_s2}


def _dryden_utils():
    try:
        return importlib.import_module("rotorpy.wind.dryden_utils")
    except ModuleNotFoundError as exc:
        if exc.name != "torch":
            raise
    # rotorpy 3.0.0 imports torch at the top of dryden_utils for its batched model only; its
    # numpy model (GustModelBase, DrydenWind) never touches it. Load the module with an empty
    # stand-in for torch, removed again at once, so nothing else sees a torch that is not there.
    spec = importlib.util.find_spec("rotorpy.wind.dryden_utils")
    stand_in = types.ModuleType("torch")
    sys.modules["torch"] = stand_in
    try:
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    finally:
        if sys.modules.get("torch") is stand_in:
            del sys.modules["torch"]
    return mod


WIND_CASES: dict[str, tuple] = {
    "constant_2_0_0": ("constant", (2.0, 0.0, 0.0), None),
    "constant_3_2_0.5": ("constant", (3.0, 2.0, 0.5), None),
    "dryden_light": ("dryden", (1.0, 0.0, 0.0), (0.5, 0.5, 0.5)),
    "dryden_moderate": ("dryden", (3.0, 1.0, 0.0), (1.0, 1.0, 0.5)),
    "dryden_strong": ("dryden", (2.0, 2.0, 0.0), (2.0, 2.0, 1.0)),
}
"""The wind cases of ``scripts/fly_rotorpy.py``: name -> (kind, mean [m/s], Dryden sigma [m/s])."""


def wind_profile(case: str, dt_s: float):
    """A rotorpy wind profile of :data:`WIND_CASES` (Dryden gusts draw from numpy's global
    generator: seed it for a repeatable flight)."""
    require_rotorpy()
    try:
        kind, mean, sigma = WIND_CASES[case]
    except KeyError:
        raise ValueError(f"wind: expected one of {', '.join(WIND_CASES)}, got {case!r}") from None
    if kind == "constant":
        from rotorpy.wind.default_winds import ConstantWind

        return ConstantWind(*mean)
    return dryden_wind(mean, sigma, dt_s=dt_s)


class _Dryden:
    def __init__(self, wind, dt_s: float) -> None:
        self.wind, self.dt_s = wind, dt_s

    def update(self, t: float, position) -> np.ndarray:
        return self.wind.getWind(self.dt_s)


def dryden_wind(mean_m_s, sigma_m_s, *, dt_s: float, altitude_m: float = 2.0):
    """rotorpy's Dryden gust model (``DrydenWind``) as a wind profile (``update(t, x)``).

    Parameters
    ----------
    mean_m_s, sigma_m_s : sequence of 3 float
        Mean wind and turbulence intensity per world axis [m/s].
    dt_s : float
        The simulator's step [s].
    altitude_m : float
        Height of the turbulence scale lengths [m].
    """
    require_rotorpy()
    m, s = [float(v) for v in mean_m_s], [float(v) for v in sigma_m_s]
    return _Dryden(_dryden_utils().DrydenWind(*m, *s, altitude=altitude_m), dt_s)


def hover_state(params: Mapping, pos_m, vel_m_s=(0.0, 0.0, 0.0), yaw_rad: float = 0.0) -> dict:
    """A rotorpy state at ``pos_m`` moving at ``vel_m_s``, level at ``yaw_rad``, rotors at hover."""
    w_h = math.sqrt(float(params["mass"]) * G_M_S2 / (int(params["num_rotors"]) * float(params["k_eta"])))
    return {"x": np.array(pos_m, dtype=float), "v": np.array(vel_m_s, dtype=float),
            "q": np.array([0.0, 0.0, math.sin(yaw_rad / 2), math.cos(yaw_rad / 2)]),
            "w": np.zeros(3), "wind": np.zeros(3),
            "rotor_speeds": np.full(int(params["num_rotors"]), w_h)}


@dataclass(frozen=True)
class FlightRecord:
    """One rotorpy flight, one row per step (at the step's start).

    Attributes
    ----------
    t : ndarray (N,)
        Time [s].
    pos, vel, ref_pos, ref_vel : ndarray (N, 3)
        Position, velocity and reference [m, m/s] (world, z up).
    q_xyzw, q_cmd_xyzw : ndarray (N, 4)
        Attitude and commanded attitude.
    omega : ndarray (N, 3)
        Body rates [rad/s].
    thrust_cmd_n : ndarray (N,)
        Commanded collective thrust [N].
    dist : ndarray (N, 3)
        True lumped disturbance: acceleration minus what the rotors' thrust and gravity give [m/s^2].
    dhat, sliding, u : ndarray (N, 3)
        Observer estimate, sliding variables and virtual control (NaN for the baseline).
    cost_s : ndarray (N,)
        Wall time of each controller update [s].
    diverged : bool
        The flight was stopped: a non-finite state or a position error above 5 m.
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    ref_pos: np.ndarray
    ref_vel: np.ndarray
    q_xyzw: np.ndarray
    q_cmd_xyzw: np.ndarray
    omega: np.ndarray
    thrust_cmd_n: np.ndarray
    dist: np.ndarray
    dhat: np.ndarray
    sliding: np.ndarray
    u: np.ndarray
    cost_s: np.ndarray
    diverged: bool

    def to_sim_result(self, meta: dict | None = None):
        """The flight as a :class:`~offboard_fxt.sim.closed_loop.SimResult` (what ``sim`` records),
        so its metrics, CSV log and figures are ``sim``'s. The attitude columns are the
        ``cmd_ctatt`` loop's (no attitude observer, no torques: rotorpy's loop makes them)."""
        from offboard_fxt.frames import quat_to_euler_zyx
        from offboard_fxt.sim import _kernels as K
        from offboard_fxt.sim.closed_loop import SimResult

        n = self.t.size
        data = np.zeros((n, K.NCOL))
        eul = np.array([quat_to_euler_zyx(np.roll(q, 1)) for q in self.q_xyzw])
        cmd = np.array([quat_to_euler_zyx(np.roll(q, 1)) for q in self.q_cmd_xyzw])
        dq = np.zeros((n, 3))
        dq[:, :3] = eul - cmd
        dq[:, 2] = (dq[:, 2] + math.pi) % (2 * math.pi) - math.pi
        cols = {"t": self.t[:, None], "pos": self.pos, "vel": self.vel, "euler": eul,
                "rates": self.omega, "ref_pos": self.ref_pos, "ref_vel": self.ref_vel,
                "att_ref": cmd, "err_pos": self.pos - self.ref_pos, "err_att": dq,
                "dhat": np.c_[np.nan_to_num(self.dhat), np.zeros((n, 3))],
                "d": np.c_[self.dist, np.zeros((n, 3))],
                "sliding": np.c_[np.nan_to_num(self.sliding), np.zeros((n, 3))],
                "U": np.nan_to_num(self.u), "thrust": self.thrust_cmd_n[:, None],
                "att_cmd": cmd[:, :2]}
        for name, values in cols.items():
            data[:, K.COL[name]] = values
        m = {"mode": "rotorpy cmd_ctatt", "control_rate_hz": 1.0 / float(np.median(np.diff(self.t)))
             if n > 1 else math.nan, "diverged": self.diverged}
        m.update(meta or {})
        return SimResult(data, m)

    def rmse_after_m(self, after_s: float = 5.0) -> float:
        """Position RMSE after ``after_s`` [m] (inf when the flight diverged)."""
        if self.diverged:
            return math.inf
        e = np.linalg.norm(self.pos - self.ref_pos, axis=1)[self.t >= after_s]
        return float(np.sqrt(np.mean(e**2))) if e.size else math.nan


def fly(params: Mapping, controller, reference: Callable[[float], Reference], *, wind=None,
        duration_s: float = 20.0, t_step: float = 0.01, aero: bool = True) -> FlightRecord:
    """Fly ``controller`` on a rotorpy ``Multirotor`` (``cmd_ctatt``) along ``reference``.

    The loop is rotorpy's ``simulate`` order: the wind is updated, the vehicle integrates the
    last command over ``t_step``, the controller sees the new state and the flat outputs.

    Parameters
    ----------
    params : mapping
        rotorpy vehicle parameters.
    controller : object
        A rotorpy controller (:class:`FxtController`, :func:`se3_controller`).
    reference : callable
        ``t_s -> Reference``; the flight starts on it at t = 0, level at its yaw, at its velocity.
    wind : object, optional
        A rotorpy wind profile (``update(t, x)``; None = calm).
    duration_s, t_step : float
        Flight time and step [s].
    aero : bool
        rotorpy's aerodynamic drag (the wind acts through it).

    Returns
    -------
    FlightRecord
    """
    require_rotorpy()
    from rotorpy.vehicles.multirotor import Multirotor

    r0 = reference(0.0)
    state = hover_state(params, r0.pos_enu_m, r0.vel_enu_m_s, r0.yaw_rad)
    quad = Multirotor(dict(params), state, control_abstraction="cmd_ctatt", aero=aero)
    traj = ReferenceTrajectory(reference)
    n = int(round(duration_s / t_step))
    rows: dict[str, list] = {k: [] for k in ("t", "pos", "vel", "ref_pos", "ref_vel", "q", "qc", "w",
                                             "thr", "dist", "dhat", "s", "u", "cost")}
    k_eta = float(params["k_eta"])
    diverged = False
    for k in range(n):
        t = k * t_step
        state["wind"] = np.zeros(3) if wind is None else np.asarray(wind.update(t, state["x"]), float)
        t0 = time.perf_counter()
        cmd = controller.update(t, state, traj.update(t))
        cost = time.perf_counter() - t0
        ref = reference(t)
        vdot = quad.statedot(state, cmd, t_step)["vdot"]
        qx, qy, qz, qw = state["q"]
        body_z = np.array([2 * (qx * qz + qw * qy), 2 * (qy * qz - qw * qx), 1 - 2 * (qx * qx + qy * qy)])
        rotor_acc = k_eta * float(np.sum(state["rotor_speeds"] ** 2)) / float(params["mass"]) * body_z
        out = getattr(controller, "last", None)
        nan3 = np.full(3, math.nan)
        for key, val in (("t", t), ("pos", state["x"].copy()), ("vel", state["v"].copy()),
                         ("ref_pos", ref.pos_enu_m), ("ref_vel", ref.vel_enu_m_s),
                         ("q", state["q"].copy()), ("qc", np.asarray(cmd["cmd_q"], float)),
                         ("w", state["w"].copy()), ("thr", float(cmd["cmd_thrust"])),
                         ("dist", vdot - rotor_acc + np.array([0.0, 0.0, G_M_S2])),
                         ("dhat", out.diagnostics.dhat if out is not None else nan3),
                         ("s", out.diagnostics.s if out is not None else nan3),
                         ("u", out.diagnostics.u if out is not None else nan3), ("cost", cost)):
            rows[key].append(val)
        state = quad.step(state, cmd, t_step)
        if not np.all(np.isfinite(state["x"])) or np.linalg.norm(state["x"] - reference(t + t_step).pos_enu_m) > 5.0:
            diverged = True
            break
    a = {k: np.array(v, dtype=float) for k, v in rows.items()}
    return FlightRecord(a["t"], a["pos"], a["vel"], a["ref_pos"], a["ref_vel"], a["q"], a["qc"],
                        a["w"], a["thr"], a["dist"], a["dhat"], a["s"], a["u"], a["cost"], diverged)
