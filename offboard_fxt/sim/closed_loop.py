"""Closed-loop simulation of the paper's 6-DOF model (control-law.md sections 2, 3, 12).

Two timing modes share every formula (the compiled kernels of ``offboard_fxt.control``):

* :func:`run_closed_loop` (discrete): ANY :class:`~offboard_fxt.control.base.PositionController`
  object runs at ``control_rate_hz`` with zero-order hold, as it does over MAVLink; the paper's
  attitude loop (law of the same family, its own 3-channel observer, the command filter) runs
  inside the plant, which is integrated with RK4 at ``dt_s``.
* :func:`run_continuous` (continuous): both loops are evaluated at every RK4 stage of the 28-state
  vector of section 12, like the paper's Simulink model; only for the sliding-mode laws of
  control-law.md on the spiral reference.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from offboard_fxt.control.base import PositionController
from offboard_fxt.control.config import (
    SLIDING_MODE_NAMES,
    CommandFilterParams,
    Limits,
    ObserverParams,
    make_gains,
    make_limits,
    make_observer_params,
)
from offboard_fxt.control.functions import KIND_BY_NAME, gains_array
from offboard_fxt.control.step import ControlStep
from offboard_fxt.disturbances import DisturbanceTable, make_disturbance
from offboard_fxt.frames import euler_zyx_to_quat, quat_to_euler_zyx, unwrap_near
from offboard_fxt.model import PAPER_QUAD, QuadParams
from offboard_fxt.sim import _kernels as K
from offboard_fxt.sim.scenario import (
    PAPER_INITIAL_EULER_RAD,
    PAPER_INITIAL_POS_ENU_M,
    PAPER_REFERENCE,
    SpiralReference,
)
from offboard_fxt.types import Reference, VehicleState

_CSV_NAMES = {
    "t": ["t_s"],
    "pos": ["x_m", "y_m", "z_m"],
    "vel": ["vx_m_s", "vy_m_s", "vz_m_s"],
    "euler": ["phi_rad", "theta_rad", "psi_rad"],
    "rates": ["dphi_rad_s", "dtheta_rad_s", "dpsi_rad_s"],
    "ref_pos": ["x_ref_m", "y_ref_m", "z_ref_m"],
    "ref_vel": ["vx_ref_m_s", "vy_ref_m_s", "vz_ref_m_s"],
    "att_ref": ["phi_ref_rad", "theta_ref_rad", "psi_ref_rad"],
    "err_pos": ["ex_m", "ey_m", "ez_m"],
    "err_att": ["ephi_rad", "etheta_rad", "epsi_rad"],
    "dhat": ["dhat_x", "dhat_y", "dhat_z", "dhat_phi", "dhat_theta", "dhat_psi"],
    "d": ["d_x", "d_y", "d_z", "d_phi", "d_theta", "d_psi"],
    "sliding": ["s_x", "s_y", "s_z", "s_phi", "s_theta", "s_psi"],
    "U": ["Ux_m_s2", "Uy_m_s2", "Uz_m_s2"],
    "thrust": ["u1_n"],
    "tau": ["tau_phi_n_m", "tau_theta_n_m", "tau_psi_n_m"],
    "att_cmd": ["phi_d_rad", "theta_d_rad"],
    "saturated": ["saturated"],
}


@dataclass(frozen=True)
class StateNoise:
    """White noise on the state the controller sees in :func:`run_closed_loop` (an estimate's
    noise on the model's truth); the record keeps the truth.

    Attributes
    ----------
    pos_std_m : float
        Per-axis std of the position noise, drawn at every control tick [m].
    vel_std_m_s : float
        Per-axis std of the velocity noise [m/s].
    seed : int
        Seed of the draws.
    """

    pos_std_m: float = 0.0
    vel_std_m_s: float = 0.0
    seed: int = 1

    def __post_init__(self) -> None:
        for name in ("pos_std_m", "vel_std_m_s"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"state noise: {name} must be >= 0, got {v!r}")


@dataclass
class SimResult:
    """Recorded run: one row per recorded step (signals at the step starts).

    Attributes
    ----------
    data : ndarray (N, NCOL)
        Raw record; use the properties below.
    meta : dict
        Controller names, timing mode, rates, case, seed, observer ``Tp`` and anything the run
        wants in the log header.
    """

    data: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def _c(self, name: str) -> np.ndarray:
        return self.data[:, K.COL[name]]

    @property
    def t(self) -> np.ndarray:
        """Time [s], (N,)."""
        return self.data[:, K.C_T]

    @property
    def pos(self) -> np.ndarray:
        """Position ENU [m], (N, 3)."""
        return self._c("pos")

    @property
    def vel(self) -> np.ndarray:
        """Velocity ENU [m/s], (N, 3)."""
        return self._c("vel")

    @property
    def euler(self) -> np.ndarray:
        """Roll, pitch, yaw [rad], (N, 3)."""
        return self._c("euler")

    @property
    def rates(self) -> np.ndarray:
        """Euler rates [rad/s], (N, 3)."""
        return self._c("rates")

    @property
    def ref_pos(self) -> np.ndarray:
        """Reference position [m], (N, 3)."""
        return self._c("ref_pos")

    @property
    def ref_vel(self) -> np.ndarray:
        """Reference velocity [m/s], (N, 3)."""
        return self._c("ref_vel")

    @property
    def att_ref(self) -> np.ndarray:
        """Attitude reference ``(phi_r, theta_r, psi_d)`` after the command filter [rad], (N, 3)."""
        return self._c("att_ref")

    @property
    def err_pos(self) -> np.ndarray:
        """Position error ``p - p_d`` [m], (N, 3)."""
        return self._c("err_pos")

    @property
    def err_att(self) -> np.ndarray:
        """Attitude error against ``(phi_r, theta_r, psi_d)`` [rad], (N, 3)."""
        return self._c("err_att")

    @property
    def dhat(self) -> np.ndarray:
        """Observer estimates (x, y, z [m/s^2], phi, theta, psi [rad/s^2]), (N, 6)."""
        return self._c("dhat")

    @property
    def d(self) -> np.ndarray:
        """True disturbances, same layout as :attr:`dhat`, (N, 6)."""
        return self._c("d")

    @property
    def sliding(self) -> np.ndarray:
        """Sliding variables (position x, y, z, attitude phi, theta, psi), (N, 6)."""
        return self._c("sliding")

    @property
    def U(self) -> np.ndarray:
        """Virtual controls of eq (3) [m/s^2], (N, 3)."""
        return self._c("U")

    @property
    def thrust(self) -> np.ndarray:
        """Total thrust ``u1`` [N], (N,)."""
        return self.data[:, K.C_THR]

    @property
    def torques(self) -> np.ndarray:
        """Torques ``(u2, u3, u4)`` [N m], (N, 3)."""
        return self._c("tau")

    @property
    def att_cmd(self) -> np.ndarray:
        """Desired roll and pitch of eq (3) before the command filter [rad], (N, 2)."""
        return self._c("att_cmd")

    @property
    def saturated(self) -> np.ndarray:
        """1 where a guard of eq (3) was active, (N,)."""
        return self.data[:, K.C_SAT]

    @property
    def dt_s(self) -> float:
        """Spacing of the recorded rows [s]."""
        return float(self.meta.get("record_dt_s", self.t[1] - self.t[0]))

    def csv_header(self) -> list[str]:
        """Column names of :meth:`to_csv`, with units."""
        out = []
        for name, _ in K.COLUMNS:
            out += _CSV_NAMES[name]
        return out

    def to_csv(self, path) -> None:
        """Write one row per recorded step, with a header of names and units."""
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(self.csv_header())
            np.savetxt(fh, self.data, delimiter=",", fmt="%.9g")

    def metrics(self, **kw) -> dict[str, float]:
        """Metrics of control-law.md section 14 (see :func:`offboard_fxt.sim.metrics.compute_metrics`)."""
        from offboard_fxt.sim.metrics import compute_metrics

        return compute_metrics(self, **kw)


def _plant_params(quad: QuadParams, cf: CommandFilterParams) -> np.ndarray:
    return np.array([quad.mass_kg, quad.g_m_s2, *quad.inertia_kg_m2, cf.wf_rad_s, cf.zf,
                     *quad.drag_lin, *quad.drag_ang])


def _attitude_setup(position_name: str, attitude_law, attitude_gains):
    law = attitude_law or (position_name if position_name in SLIDING_MODE_NAMES else "fxt")
    if law not in SLIDING_MODE_NAMES:
        raise ValueError(f"attitude_law: expected one of {', '.join(SLIDING_MODE_NAMES)}, got {law!r}")
    g = make_gains(law, attitude_gains, loop="attitude")
    return law, KIND_BY_NAME[law], gains_array(KIND_BY_NAME[law], g), g


def _disturbance_table(disturbance, duration_s: float, dt_s: float) -> DisturbanceTable:
    if disturbance is None:
        return make_disturbance("none", duration_s, dt_s=dt_s)
    if isinstance(disturbance, DisturbanceTable):
        return disturbance
    raise TypeError("disturbance must be a DisturbanceTable or None")


def _fill_reference(rec: np.ndarray, reference) -> None:
    t = rec[:, K.C_T]
    if hasattr(reference, "sample_arrays"):
        p, v, _, _ = reference.sample_arrays(t)
    else:
        refs = [reference(float(ti)) for ti in t]
        p = np.array([r.pos_enu_m for r in refs])
        v = np.array([r.vel_enu_m_s for r in refs])
    rec[:, K.COL["ref_pos"]] = p
    rec[:, K.COL["ref_vel"]] = v
    rec[:, K.COL["err_pos"]] = rec[:, K.COL["pos"]] - p


def run_closed_loop(
    controller: PositionController | ControlStep,
    reference: Callable[[float], Reference] | None = None,
    duration_s: float = 20.0,
    *,
    quad: QuadParams = PAPER_QUAD,
    disturbance: DisturbanceTable | None = None,
    control_rate_hz: float = 250.0,
    dt_s: float = 1e-3,
    initial_pos_enu_m=PAPER_INITIAL_POS_ENU_M,
    initial_euler_rad=PAPER_INITIAL_EULER_RAD,
    initial_vel_enu_m_s=(0.0, 0.0, 0.0),
    record_every: int = 1,
    attitude_law: str | None = None,
    attitude_gains=None,
    attitude_observer: ObserverParams | dict | None = None,
    command_filter: CommandFilterParams | None = None,
    progress: Callable[[float], None] | None = None,
    state_noise: StateNoise | None = None,
) -> SimResult:
    """Simulate any position controller on the paper's model at a fixed control rate.

    The controller sees a :class:`VehicleState` built from the model (quaternion of the ZYX
    Euler angles, Euler rates as body rates) at every control tick; its command (quaternion
    -> ZYX roll/pitch/yaw, thrust in N) is held until the next tick. The attitude loop
    (control-law.md eq (57) or the baseline of the same family, its own observer, the command
    filter of section 3) and the plant run inside the RK4 integrator at ``dt_s``.

    Parameters
    ----------
    controller : PositionController or ControlStep
        Any object of the interface, run through a :class:`ControlStep` (the one per-tick step
        of every runtime; give a step to choose its options). It is ``reset`` at the initial
        state.
    reference : callable t -> Reference, optional
        Desired trajectory (default: the section-13 spiral). An object with a vectorised
        ``sample_arrays(t_array) -> (pos, vel, acc, jerk)`` (like :class:`SpiralReference`)
        is recorded faster.
    duration_s : float
        Simulated time [s].
    quad : QuadParams
        Body parameters.
    disturbance : DisturbanceTable or None
        Disturbance realisation (None = no disturbance).
    control_rate_hz : float
        Position-loop rate [Hz]; ticks fall on the first plant step at or after ``k / rate``.
    dt_s : float
        Plant and attitude-loop step [s].
    initial_pos_enu_m, initial_euler_rad, initial_vel_enu_m_s : array_like (3,)
        Initial state.
    record_every : int
        Record one row every that many plant steps.
    attitude_law : str, optional
        Attitude law (default: the controller's own family, ``fxt`` for other controllers).
    attitude_gains : mapping or dataclass, optional
        Overrides of the attitude-loop defaults of section 13.
    attitude_observer : ObserverParams or mapping, optional
        Attitude observer parameters (default: section 13).
    command_filter : CommandFilterParams, optional
        Command filter (default ``wf = 40 rad/s``, ``zf = 1``).
    progress : callable, optional
        Called with the fraction done (0..1) about 50 times.
    state_noise : StateNoise, optional
        White noise added to the position and velocity the controller sees at each tick (the
        record and the plant keep the truth); None: the truth.

    Returns
    -------
    SimResult
        ``meta["diverged"]`` is True (and the record is truncated) if the state became
        non-finite.
    """
    if not (control_rate_hz > 0 and math.isfinite(control_rate_hz)):
        raise ValueError(f"control_rate_hz must be positive, got {control_rate_hz!r}")
    if not (dt_s > 0 and duration_s > 0):
        raise ValueError("dt_s and duration_s must be positive")
    reference = reference if reference is not None else PAPER_REFERENCE
    cf = command_filter or CommandFilterParams()
    pp = _plant_params(quad, cf)
    # the same per-tick step as the MAVLink and in-process flights (no thrust model: the plant
    # takes newtons)
    step = controller if isinstance(controller, ControlStep) else ControlStep(controller, None,
                                                                               warm_up=False)
    controller = step.controller
    att_name, kind_a, ga, _ = _attitude_setup(getattr(controller, "name", ""), attitude_law,
                                              attitude_gains)
    opa = make_observer_params(attitude_observer).as_array()
    table = _disturbance_table(disturbance, duration_s, dt_s)
    dvals = np.ascontiguousarray(table.values, dtype=float)
    nsteps = int(round(duration_s / dt_s))
    every = max(1, int(record_every))
    nrows = (nsteps - 1) // every + 1
    rec = np.zeros((nrows, K.NCOL))

    x = np.zeros(22)
    x[0:3] = initial_pos_enu_m
    x[3:6] = initial_vel_enu_m_s
    x[6:9] = initial_euler_rad
    x[12:15] = x[9:12]  # attitude observer starts with sigma = 0
    x[15:18] = opa[5]

    noise_rng = None
    if state_noise is not None and (state_noise.pos_std_m > 0 or state_noise.vel_std_m_s > 0):
        noise_rng = np.random.default_rng(state_noise.seed)

    def vehicle_state(t):
        pos, vel = x[0:3], x[3:6]
        if noise_rng is not None:
            n = noise_rng.standard_normal(6)
            pos = pos + state_noise.pos_std_m * n[:3]
            vel = vel + state_noise.vel_std_m_s * n[3:]
        return VehicleState(t, pos, vel, euler_zyx_to_quat(x[6], x[7], x[8]), x[9:12])

    ref0 = reference(0.0)
    step.reset(vehicle_state(0.0), ref0)
    period = 1.0 / control_rate_hz
    k = 0
    tick = 0
    psi_cmd = ref0.yaw_rad
    filter_started = False
    diverged = False
    held = None
    n_ticks_invalid = 0
    report_every = max(1, nsteps // 50)
    next_report = 0
    while k < nsteps:
        t = k * dt_s
        ref = reference(t)
        out = step.update(vehicle_state(t), ref)
        if out.valid:
            held = out
        else:
            n_ticks_invalid += 1
        if held is None:
            # Nothing flyable yet: level hover thrust.
            phi_d = theta_d = 0.0
            u1 = quad.mass_kg * quad.g_m_s2
            psi_c = ref.yaw_rad
        else:
            phi_d, theta_d, psi_c = quat_to_euler_zyx(held.q_wxyz)
            u1 = held.thrust_n
        psi_cmd = unwrap_near(psi_c, psi_cmd)
        if not filter_started:
            # Command filter starts at the first desired angles with zero rate (section 3).
            x[18], x[19], x[20], x[21] = phi_d, 0.0, theta_d, 0.0
            filter_started = True
        tick += 1
        t_next = tick * period
        n = max(1, int(math.ceil(round((t_next - t) / dt_s, 9))))
        n = min(n, nsteps - k)
        ok = K.run_inner(x, k, n, dt_s, u1, phi_d, theta_d, psi_cmd, ref.yaw_rate_rad_s,
                         ref.yaw_acc_rad_s2, kind_a, ga, opa, pp, dvals, table.dt_s, rec, every)
        r0 = (k + every - 1) // every
        r1 = min(nrows, (k + n - 1) // every + 1)
        if r1 > r0:
            dg = out.diagnostics
            rec[r0:r1, K.C_DHAT:K.C_DHAT + 3] = dg.dhat
            rec[r0:r1, K.C_S:K.C_S + 3] = dg.s
            rec[r0:r1, K.COL["U"]] = held.command.accel_cmd_enu_m_s2 if held is not None else 0.0
            rec[r0:r1, K.C_THR] = u1
            rec[r0:r1, K.C_ATTCMD] = phi_d
            rec[r0:r1, K.C_ATTCMD + 1] = theta_d
            rec[r0:r1, K.C_SAT] = 1.0 if (held is not None and held.saturated) else 0.0
        k += n
        if not ok:
            diverged = True
            rec = rec[:r1]
            break
        if progress is not None and k >= next_report:
            progress(k / nsteps)
            next_report += report_every
    _fill_reference(rec, reference)
    meta = dict(
        controller=getattr(controller, "name", type(controller).__name__),
        attitude_law=att_name,
        mode="discrete",
        control_rate_hz=float(control_rate_hz),
        dt_s=dt_s,
        record_dt_s=dt_s * every,
        duration_s=duration_s,
        diverged=diverged,
        invalid_commands=n_ticks_invalid,
        tp_s=float(getattr(getattr(getattr(controller, "observer", None), "params", None),
                           "tp_s", ObserverParams().tp_s)),
    )
    if progress is not None:
        progress(1.0)
    return SimResult(rec, meta)


def run_continuous(
    name: str,
    *,
    gains=None,
    attitude_gains=None,
    observer: ObserverParams | dict | None = None,
    attitude_observer: ObserverParams | dict | None = None,
    limits: Limits | dict | None = None,
    command_filter: CommandFilterParams | None = None,
    reference: SpiralReference = PAPER_REFERENCE,
    duration_s: float = 20.0,
    quad: QuadParams = PAPER_QUAD,
    disturbance: DisturbanceTable | None = None,
    dt_s: float = 1e-3,
    initial_pos_enu_m=PAPER_INITIAL_POS_ENU_M,
    initial_euler_rad=PAPER_INITIAL_EULER_RAD,
    record_every: int = 1,
    progress: Callable[[float], None] | None = None,
) -> SimResult:
    """Continuous-time paper simulation (control-law.md section 12): the 28-state vector with
    both loops evaluated at every RK4 stage.

    Parameters
    ----------
    name : str
        One of ``fxt, fxt-singular, smc, smc-tanh, ft, ft-tanh`` (both loops use that law).
    gains, attitude_gains : mapping or dataclass, optional
        Overrides of the position / attitude rows of section 13.
    observer, attitude_observer : ObserverParams or mapping, optional
        Observer parameters of the two loops (default: section 13).
    limits : Limits or mapping, optional
        Guards of eq (3).
    command_filter : CommandFilterParams, optional
        Command filter.
    reference : SpiralReference
        The spiral (default: section 13).
    duration_s, dt_s : float
        Simulated time and RK4 step [s].
    quad : QuadParams
        Body.
    disturbance : DisturbanceTable or None
        Disturbance realisation.
    initial_pos_enu_m, initial_euler_rad : array_like (3,)
        Initial state (zero velocity and rates).
    record_every : int
        Record one row every that many steps.
    progress : callable, optional
        Called with the fraction done (0..1) after each chunk of about 0.5 s simulated.

    Returns
    -------
    SimResult
    """
    if name not in SLIDING_MODE_NAMES:
        raise ValueError(f"continuous mode supports {', '.join(SLIDING_MODE_NAMES)}, got {name!r}")
    kind = KIND_BY_NAME[name]
    gp = gains_array(kind, make_gains(name, gains))
    _, kind_a, ga, _ = _attitude_setup(name, name, attitude_gains)
    op = make_observer_params(observer)
    opa = make_observer_params(attitude_observer).as_array()
    lim = make_limits(limits).as_array()
    cf = command_filter or CommandFilterParams()
    pp = _plant_params(quad, cf)
    table = _disturbance_table(disturbance, duration_s, dt_s)
    rp = reference.as_array()
    nsteps = int(round(duration_s / dt_s))
    every = max(1, int(record_every))
    nrows = (nsteps - 1) // every + 1
    rec = np.zeros((nrows, K.NCOL))
    x = np.zeros(28)
    x[0:3] = initial_pos_enu_m
    x[6:9] = initial_euler_rad
    phi_d0, theta_d0 = K.initial_attitude_command(x, kind, gp, lim, rp, pp)
    x[18], x[20] = phi_d0, theta_d0
    x[22:25] = x[3:6]  # both observers start with sigma = 0
    x[12:15] = x[9:12]
    x[25:28] = op.k0
    x[15:18] = opa[5]
    dvals = np.ascontiguousarray(table.values, dtype=float)
    opp = op.as_array()
    chunk = max(1, int(round(0.5 / dt_s))) if progress is not None else nsteps
    done = 0
    while done < nsteps:
        n = min(chunk, nsteps - done)
        got = K.run_continuous(x, done, n, dt_s, kind, gp, opp, lim, rp, kind_a, ga, opa, pp,
                               dvals, table.dt_s, rec, every)
        done += got
        if got < n:
            break
        if progress is not None:
            progress(done / nsteps)
    diverged = done < nsteps
    if diverged:
        rec = rec[: (done - 1) // every + 1]
    meta = dict(controller=name, attitude_law=name, mode="continuous", control_rate_hz=None,
                dt_s=dt_s, record_dt_s=dt_s * every, duration_s=duration_s, diverged=diverged,
                invalid_commands=0, tp_s=op.tp_s)
    return SimResult(rec, meta)
