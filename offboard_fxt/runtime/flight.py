"""The offboard flight: one telemetry-driven loop, the phase machine and the supervisor.

Each new vehicle state triggers exactly one :class:`~offboard_fxt.control.step.ControlStep` update
(the same step the in-process flight and the discrete simulator run; the controller integrates
with the vehicle's timestamps, so the loop works unchanged at any plant speed); the resulting
setpoint is sent at once, and the last one is repeated so the stream never falls below the
configured rate in vehicle time. On any fault the loop stops streaming and commands the dialect's
hold (and land where the fault calls for it). Nothing runs in the background.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from offboard_fxt import frames
from offboard_fxt.control.base import PositionController
from offboard_fxt.control.robust import LiftoffDetector, TouchdownDetector
from offboard_fxt.control.step import ControlStep, StepConfig, StepOutput
from offboard_fxt.errors import FlightCrashed, FlightError, FlightInterrupted
from offboard_fxt.link.base import RESULT_TIMEOUT, CommandHandle
from offboard_fxt.link.setpoint import (
    AttitudeSetpoint,
    SetpointRefused,
    encode_step_output,
    idle_setpoint,
)
from offboard_fxt.link.telemetry import LANDED_ON_GROUND, StateSample
from offboard_fxt.link.thrust import ThrustModel
from offboard_fxt.runtime.config import RuntimeConfig, SafetyLimits
from offboard_fxt.runtime.crash import Crash, CrashMonitor
from offboard_fxt.runtime.flightlog import FlightLog
from offboard_fxt.runtime.phases import Event, Phase, PhaseMachine, phase_for_segment, segment_event
from offboard_fxt.runtime.recorder import FlightRecorder
from offboard_fxt.runtime.supervisor import Fault, Supervisor, tilt_of
from offboard_fxt.types import Reference, VehicleState

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FlightPlan:
    """Everything the runtime needs from a mission.

    Attributes
    ----------
    name : str
        Mission name (for logs).
    make_controller : callable () -> PositionController
        Builds a fresh controller (observer included).
    make_trajectory : callable (start_yaw_rad) -> trajectory
        Builds the mission trajectory in the mission frame (origin = arming position); the object
        has ``sample(t_s) -> Reference``, ``segment_at(t_s) -> (index, kind)``, ``duration_s``.
    thrust : ThrustModel
        Force -> normalized thrust.
    safety : SafetyLimits
        Supervisor limits.
    runtime : RuntimeConfig
        Rates and timeouts.
    config : dict
        Effective configuration, echoed in the log header and the summary.
    step : StepConfig
        Options of the control step (lift-off gate, transport delay); the default is none.
    """

    name: str
    make_controller: Callable[[], PositionController]
    make_trajectory: Callable[[float], object]
    thrust: ThrustModel
    safety: SafetyLimits
    runtime: RuntimeConfig = field(default_factory=RuntimeConfig)
    config: dict = field(default_factory=dict)
    step: StepConfig = field(default_factory=StepConfig)

    def make_step(self) -> ControlStep:
        """A fresh :class:`ControlStep` (new controller and observer) for one flight.

        The runtime's ``rate_feedforward`` decides whether the step passes body rates.
        """
        cfg = self.step
        if cfg.rate_feedforward != self.runtime.rate_feedforward:
            cfg = dataclasses.replace(cfg, rate_feedforward=self.runtime.rate_feedforward)
        return ControlStep(self.make_controller(), self.thrust, cfg)


def step_row(out: StepOutput, ref: Reference, origin, err_enu_m) -> dict:
    """Log columns of one control step (reference relative to ``origin``; ``err_enu_m`` is the
    measured position error, which differs from the controller's when a predictor is on)."""
    d = out.diagnostics
    rc, pc, yc = frames.quat_to_euler_zyx(out.q_wxyz)
    rref = ref.pos_enu_m - origin
    return dict(
        xd_m=rref[0], yd_m=rref[1], zd_m=rref[2],
        vxd_m_s=ref.vel_enu_m_s[0], vyd_m_s=ref.vel_enu_m_s[1], vzd_m_s=ref.vel_enu_m_s[2],
        yawd_rad=ref.yaw_rad, ex_m=err_enu_m[0], ey_m=err_enu_m[1], ez_m=err_enu_m[2],
        dhat_x_m_s2=d.dhat[0], dhat_y_m_s2=d.dhat[1], dhat_z_m_s2=d.dhat[2],
        s_x=d.s[0], s_y=d.s[1], s_z=d.s[2],
        ux_m_s2=d.u[0], uy_m_s2=d.u[1], uz_m_s2=d.u[2],
        khat_x=d.khat[0], khat_y=d.khat[1], khat_z=d.khat[2],
        thrust_cmd_n=out.thrust_cmd_n, thrust_sent_n=out.thrust_n, thrust_norm=out.thrust_norm,
        roll_cmd_rad=rc, pitch_cmd_rad=pc, yaw_cmd_rad=yc, saturated=bool(out.saturated),
    )


class Flight:
    """Fly one mission over a connected link.

    Parameters
    ----------
    link : Link
        Backend (pymavlink or MAVSDK); ``connect`` is called by :meth:`run`.
    plan : FlightPlan
        What to fly and the limits.
    log_dir : Path
        Where ``flight.csv`` and ``summary.json`` go.
    status : callable (str) -> None, optional
        Receives the live status line a few times per second.
    clock : callable () -> float, optional
        Wall clock [s]; the link must stamp received messages with the same clock. Default
        :func:`time.monotonic`; tests pass a fake one to make timing exact.
    log_listeners : sequence of callable (dict) -> None, optional
        Receive every log row after it is written (the live view); each must return at once.
    """

    def __init__(self, link, plan: FlightPlan, log_dir: Path, status: Callable[[str], None] | None = None,
                 clock: Callable[[], float] = time.monotonic, log_listeners=()):
        self.clock = clock
        self.log_listeners = tuple(log_listeners)
        self.link = link
        self.plan = plan
        self.cfg = plan.runtime
        self.log_dir = Path(log_dir)
        self.status = status
        self.sm = PhaseMachine(self.clock())
        self.sup = Supervisor(plan.safety)
        self.step: ControlStep | None = None
        self._liftoff: LiftoffDetector | None = None
        self._thrust_frac_sent = 0.0   # the last thrust sent, in hover thrusts
        self.t_liftoff_s = math.nan    # vehicle time of the lift-off decision
        self.t_touchdown_s = math.nan  # vehicle time of the touchdown decision
        self.t_disarmed_s = math.nan   # vehicle time of the newest state when the disarm was seen
        self._tilt_after_touchdown_rad = 0.0  # the vehicle's own, from the decision to the disarm
        self._ground_tilt_rad = 0.0    # largest tilt commanded before lift-off
        self._touchdown: TouchdownDetector | None = None
        self.traj = None
        self._landing_height_fn = None
        self.origin = np.zeros(3)
        self.t_track0 = math.nan
        self.streaming = False
        self.sp: AttitudeSetpoint | None = None
        self.last_sent_wall = -math.inf
        self.last_sent_vehicle = -math.inf
        self.cmd: CommandHandle | None = None
        self.fault: Fault | None = None
        self.error: str | None = None
        self._hb_at_ack = 0
        self._land_requested = False
        self._hold_stop_requested = False
        self._interrupts = 0
        self._signum: int | None = None  # the last SIGINT/SIGTERM received, for the result
        self._last_status = -math.inf
        self._disarm_sent = False
        self._last_retry_wall = -math.inf
        self._on_ground_since = math.nan
        self.crash_monitor = CrashMonitor()
        self.crash: Crash | None = None
        self._texts_seen = 0
        self.rec = FlightRecorder(self.cfg.settle_band_m)
        # the recorder's lists, under the names readers of a Flight already use
        self.compute_s = self.rec.compute_s
        self.ages_s = self.rec.ages_s
        self.sent_times_vehicle = self.rec.sent_times_vehicle
        self.log: FlightLog | None = None
        self._log_lost: str | None = None  # why the flight log stopped, once it has
        self.last_summary: dict | None = None
        """The summary of the flight :meth:`run` flew, kept in memory (also when it could not be
        written next to the log)."""

    # ------------------------------------------------------------------ signals
    def _on_signal(self, signum, frame) -> None:
        self._interrupts += 1
        self._signum = signum
        if self.sm.phase == Phase.CONNECTING:
            # nothing has been sent yet: stop waiting for the heartbeat at once
            raise FlightInterrupted("interrupted while waiting for the vehicle's heartbeat; nothing was sent",
                                    signum)
        if self._interrupts == 1:
            self._land_requested = True
        else:
            self._hold_stop_requested = True

    def _install_signals(self):
        if threading.current_thread() is not threading.main_thread():
            return None
        old = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)
        return old

    # ------------------------------------------------------------------ helpers
    def _now(self) -> tuple[float, float]:
        wall = self.clock()
        tel = self.link.telemetry
        veh = tel.clock.now(wall) if tel is not None else math.nan
        return wall, veh

    def _go(self, event: Event, reason: str = "") -> None:
        wall, veh = self._now()
        before = self.sm.phase
        after = self.sm.fire(event, veh, wall, reason)
        if after is not before:
            # a failure's reason is the flight's error, which the caller shows once; here DEBUG
            # would hide the sequence, so every change is INFO
            _log.info("%s -> %s at vehicle %.3f s: %s", before.value, after.value, veh, reason)

    def _elapsed(self) -> float:
        wall, veh = self._now()
        return self.sm.elapsed_s(veh, wall)

    def _vehicle_elapsed(self) -> float:
        wall, veh = self._now()
        if math.isfinite(self.sm.entered_vehicle_s) and math.isfinite(veh):
            return veh - self.sm.entered_vehicle_s
        return wall - self.sm.entered_wall_s

    def _fail(self, message: str) -> None:
        self.error = message
        self._go(Event.FAIL, message)

    def _last_text(self) -> str:
        texts = list(self.link.telemetry.statustext) if self.link.telemetry else []
        return f' (vehicle said: "{texts[-1]}")' if texts else ""

    def _link_hint(self) -> str:
        """What the link saw that explains a vehicle not answering (signing, latency), if any."""
        diag = getattr(self.link, "diagnosis", None)
        text = diag() if callable(diag) else ""
        return f": {text}" if text else ""

    def _command_failed(self, what: str, c) -> str:
        """``the vehicle refused WHAT (...)`` for a refusal; for no answer at all, that, what
        was tried, and what the link saw (a refusal is the vehicle's word, silence is not)."""
        if c.result == RESULT_TIMEOUT:
            return (f"the vehicle did not answer {what} ({c.name}: no ACK to {c.tries} tries "
                    f"{c.retry_s:g} s apart){self._last_text()}{self._link_hint()}")
        return f"the vehicle refused {what} ({c.describe()}){self._last_text()}"

    # ------------------------------------------------------------------ main
    def run(self) -> dict:
        """Fly the mission; return the summary.

        Raises
        ------
        FlightError
            When a step fails or a fault ended the flight (the log and summary are written first).
        """
        old = self._install_signals()
        try:
            try:
                self.link.connect(self.cfg.connect_timeout_s)
            except FlightError as exc:
                self._fail(str(exc))
                raise
            self.log = FlightLog(self.log_dir, self._header(), listeners=self.log_listeners)
            self.link.prepare(self.cfg.prepare_timeout_s)
            self._go(Event.HEARTBEAT, f"{self.link.dialect.name} sys {self.link.target_system}")
            while not self.sm.finished:
                self._tick()
        except FlightError as exc:
            if self.error is None:
                self.error = str(exc)
            if not self.sm.finished:
                self.sm.fire(Event.FAIL, *self._now()[::-1], str(exc))
        finally:
            if old is not None:
                signal.signal(signal.SIGINT, old[0])
                signal.signal(signal.SIGTERM, old[1])
            if self.log is not None:
                self.log.close(wait_mcap=False)  # flight.mcap is written from the CSV after the flight
                self._note_log_lost()  # a failed last flush is a lost log too
            summary = self.last_summary = self.summary()
            if self.log is not None:
                self.log.write_summary(summary)
            try:
                self.link.close()
            except Exception as exc:  # noqa: BLE001 - the flight is over; its result matters
                _log.warning("closing the link: %s: %s", type(exc).__name__, exc)
        if self._signum is not None:
            raise FlightInterrupted(self.error or "interrupted", self._signum)
        if self.crash is not None:
            raise FlightCrashed(self.error or self.crash.message)
        if self.error:
            raise FlightError(self.error)
        return summary

    def _header(self) -> dict:
        return {
            "mission": self.plan.name,
            "autopilot": self.link.dialect.name,
            "target_system": self.link.target_system,
            "target_component": self.link.target_component,
            "thrust_model": vars(self.plan.thrust) if hasattr(self.plan.thrust, "__dict__") else {},
            "safety": self.plan.safety,
            "runtime": self.cfg.as_dict(),
            **self.plan.config,
        }

    def _poll_timeout(self, wall: float) -> float:
        if not self.streaming:
            return self.cfg.poll_period_s
        speed = self.link.telemetry.clock.speed
        due = self.last_sent_wall + 1.0 / (self.cfg.setpoint_rate_hz * max(speed, 1e-3))
        return max(0.0, min(self.cfg.poll_period_s, due - wall))

    def _tick(self) -> None:
        wall = self.clock()
        self.link.poll(self._poll_timeout(wall))
        sample = self.link.telemetry.take_state()
        try:
            if sample is not None:
                self._on_state(sample)
            self._supervise()
            self._sequence()
            self._stream()
        except SetpointRefused as exc:
            self._fault(Fault("setpoint", "hold", f"setpoint refused: {exc}"))
        except FlightError:
            raise
        except Exception as exc:  # any bug in the loop: stop streaming, command hold
            self._fault(Fault("exception", "hold", f"{type(exc).__name__} in the control loop: {exc}"))
        self._show_status()

    # ------------------------------------------------------------------ per state
    def _reference(self, t_s: float, lifted_off: bool = True,
                   ahead_s: float = 0.0) -> tuple[Reference, int, str, float]:
        # with delay compensation the reference is the one at the time the command acts
        tt = self.step.reference_time_s(t_s, lifted_off, self._takeoff_start) + ahead_s
        r = self.traj.sample(tt)
        idx, kind = self.traj.segment_at(tt)
        ref = Reference(
            t_s=t_s,
            pos_enu_m=np.asarray(r.pos_enu_m) + self.origin,
            vel_enu_m_s=r.vel_enu_m_s,
            acc_enu_m_s2=r.acc_enu_m_s2,
            yaw_rad=r.yaw_rad,
            yaw_rate_rad_s=r.yaw_rate_rad_s,
            yaw_acc_rad_s2=r.yaw_acc_rad_s2,
            jerk_enu_m_s3=r.jerk_enu_m_s3,
        )
        return ref, idx, kind, tt

    def _landing_height(self, tt: float) -> float | None:
        """The reference's height above the landing height in a land segment [m] (None
        elsewhere, or for a trajectory that cannot say: a plan's own ``make_trajectory`` may
        return any object with ``sample`` and ``segment_at``)."""
        fn = self._landing_height_fn
        return fn(tt) if fn is not None else None

    def _takeoff_start(self) -> float:
        """Where the mission's clock starts at lift-off: the take-off's time at the height the
        vehicle has risen to (the reference does not wait below it)."""
        st = self.link.telemetry.latest.state
        return self.traj.time_at_rise(float(st.pos_enu_m[2] - self.origin[2]))

    def _touched_down(self, st: VehicleState, above_ref_m: float) -> bool:
        """The landing vehicle stands on the ground (:class:`TouchdownDetector`: the ground
        stopped its descent, or it does not descend although it stands above its reference or
        its thrust fell under the descent's)."""
        if self._touchdown.update(st.t_s, float(st.vel_enu_m_s[2]), self._thrust_frac_sent, above_ref_m,
                                  float(st.pos_enu_m[2] - self.origin[2])):
            _log.info("touchdown at %.2f m (thrust %.2f hover)", st.pos_enu_m[2] - self.origin[2],
                      self._thrust_frac_sent)
            return True
        return False

    def _lifted_off(self) -> bool:
        """The vehicle is off the ground (read by a lift-off gate). With a gate the decision is
        physical (:class:`~offboard_fxt.control.robust.LiftoffDetector`: the thrust sent
        through the motor lag against the weight, then the accelerometer or the estimate beyond
        its ground drift); the autopilot's land detector is no proof (on PX4 it clears as soon
        as the thrust leaves idle). Without a gate: the autopilot's landed state."""
        tel = self.link.telemetry
        if self._liftoff is None or tel.latest is None:
            return tel.landed_state != LANDED_ON_GROUND
        if self._liftoff.lifted:
            return True
        sample = tel.latest
        st = sample.state
        if self._liftoff.update(st.t_s, float(st.pos_enu_m[2]), float(st.vel_enu_m_s[2]),
                                self._thrust_frac_sent, tel.accel_up(sample.wall_s)):
            self.t_liftoff_s = st.t_s
            _log.info("lift-off %.2f s after arming (%s)", st.t_s - self.t_track0, self._liftoff.reason)
        return self._liftoff.lifted

    def _on_state(self, sample: StateSample) -> None:
        st = sample.state
        row = {"t_s": st.t_s, "t_wall_s": sample.wall_s, "phase": self.sm.phase.value, "segment": ""}
        rel = st.pos_enu_m - self.origin
        tel = self.link.telemetry
        age = self.sup.state_age_s(st.t_s, tel.clock.last_vehicle_s, sample.wall_s, self.clock(),
                                   tel.clock.speed)
        if self.sm.flying and self.step is not None:
            lifted = self._lifted_off()
            delay = age + self._state_latency_s() + self._transport_delay_s()
            ahead = delay if self.step.predicts else 0.0
            ref, idx, kind, tt = self._reference(st.t_s, lifted, ahead)
            # the step gets the reference at the time its command acts; the tracking error (log,
            # metrics, abort limit) is the measured position against the reference of its own time
            ref_now = self._reference(st.t_s, lifted)[0] if ahead > 0.0 else ref
            if tt >= self.traj.duration_s:
                self._finish_mission()
            elif (kind == "land" and (self._liftoff is None or self._liftoff.lifted)
                  and (self.link.telemetry.landed_state == LANDED_ON_GROUND
                       or self._touched_down(st, float(st.pos_enu_m[2] - ref_now.pos_enu_m[2])))):
                # touchdown: the ground now holds the vehicle (wherever the drifting estimate
                # puts the reference); nothing that needs air any more: level at a thrust below
                # the land detectors' (enough for the rate loop to hold the attitude) while the
                # autopilot lands and disarms (the observer must not integrate the ground
                # reaction, a tilt would tip it over)
                _, _, yaw = frames.quat_to_euler_zyx(st.q_wxyz)
                self.sp = idle_setpoint(frames.yaw_enu_to_ned(yaw), self.cfg.touchdown_thrust)
                self.t_touchdown_s = st.t_s
                self._finish_mission()
            elif kind == "land" and self._touchdown is not None and self._touchdown.contact_suspected:
                # the ground may just have stopped the descent (confirmed once the vehicle keeps
                # standing): level on the thrust it descended with, and the loop does not see
                # the stop (on a ground that lets the attitude lean it answered with 35 deg)
                _, _, yaw = frames.quat_to_euler_zyx(st.q_wxyz)
                self.sp = idle_setpoint(frames.yaw_enu_to_ned(yaw), self.sp.thrust_norm)
                self._send(sample.wall_s)
                row.update(phase=self.sm.phase.value, segment=f"{idx}:{kind}")
            else:
                phase = phase_for_segment(kind)
                if phase != self.sm.phase:
                    self._go(segment_event(kind), f"segment {idx} {kind}")
                out = self.step.update(st, ref, delay_s=delay, lifted_off=lifted,
                                       landing_height_m=self._landing_height(tt))
                # read after the update: the lift-off tick latches the ground drift there (read
                # before, that tick's error carried the whole drift, 0.13 m on a PX4 SIH-like
                # estimate, and the take-off's peak error with it)
                shift = self.step.reference_offset_enu_m
                if not out.lifted_off:
                    self._ground_tilt_rad = max(self._ground_tilt_rad, out.tilt_rad())
                sp = encode_step_output(out, rate_feedforward=self.cfg.rate_feedforward)
                if shift.any():  # the mission as flown: from where the vehicle lifted off
                    ref_now = dataclasses.replace(ref_now, pos_enu_m=ref_now.pos_enu_m + shift)
                err = st.pos_enu_m - ref_now.pos_enu_m
                fault = self.sup.check_command(out.q_wxyz, out.thrust_norm) or self.sup.check_state(rel, err, landing=kind == "land")
                if fault is not None:
                    self._fault(fault)
                else:
                    self.sp = sp
                    self._thrust_frac_sent = out.thrust_n / self.plan.thrust.hover_force_n
                    self._send(sample.wall_s)
                    self.compute_s.append(self.clock() - sample.wall_s)
                row.update(phase=self.sm.phase.value, segment=f"{idx}:{kind}",
                           **step_row(out, ref_now, self.origin, err),
                           compute_ms=(self.compute_s[-1] * 1e3 if fault is None else math.nan))
                self.rec.step(st.t_s, float(np.linalg.norm(err)), self.sm.phase.value,
                              self.plan.thrust.implied_hover_thrust(float(out.diagnostics.dhat[2])),
                              kind, float(err[2]), label=row["segment"],
                              roll_cmd_rad=row["roll_cmd_rad"], pitch_cmd_rad=row["pitch_cmd_rad"])
                self.rec.observer(*self.step.observer_at_bound())
        # logging work comes after the setpoint has gone out
        row.update(x_m=rel[0], y_m=rel[1], z_m=rel[2], vx_m_s=st.vel_enu_m_s[0],
                   vy_m_s=st.vel_enu_m_s[1], vz_m_s=st.vel_enu_m_s[2])
        r, p, y = frames.quat_to_euler_zyx(st.q_wxyz)
        row.update(roll_rad=r, pitch_rad=p, yaw_rad=y)
        if st.t_s >= self.t_touchdown_s and tel.armed:  # False while no touchdown (NaN)
            self._tilt_after_touchdown_rad = max(self._tilt_after_touchdown_rad, tilt_of(st.q_wxyz))
        self.ages_s.append(age)
        rtt = self.link.stats.rtt_s
        row.update(state_age_ms=age * 1e3, rtt_ms=(rtt[-1] * 1e3 if rtt else math.nan),
                   mode=tel.mode_name())
        if self.log is not None:
            self.log.row(row)

    def _reference_at_start(self) -> Reference:
        r = self.traj.sample(0.0)
        return Reference(t_s=self.t_track0, pos_enu_m=np.asarray(r.pos_enu_m) + self.origin,
                         vel_enu_m_s=r.vel_enu_m_s, acc_enu_m_s2=r.acc_enu_m_s2, yaw_rad=r.yaw_rad,
                         yaw_rate_rad_s=r.yaw_rate_rad_s, yaw_acc_rad_s2=r.yaw_acc_rad_s2,
                         jerk_enu_m_s3=r.jerk_enu_m_s3)

    def _half_rtt_vehicle_s(self) -> float:
        """Half the last TIMESYNC round trip in vehicle seconds (0 when none is measured)."""
        rtt = self.link.stats.rtt_s
        if not (rtt and math.isfinite(rtt[-1])):
            return 0.0
        # the round trip is measured in wall time; the prediction runs in vehicle time
        tel = self.link.telemetry
        speed = tel.clock.speed if tel is not None and math.isfinite(tel.clock.speed) else 1.0
        return 0.5 * rtt[-1] * max(speed, 1.0)

    def _state_latency_s(self) -> float:
        """The state's link latency [vehicle s]: half the TIMESYNC round trip.

        The state age measured here (vehicle timestamps against the newest one, wall time since
        arrival) starts when the sample arrives; the sample was already this old then. Without a
        shared clock the two directions of a link cannot be told apart, so the downlink is taken
        as half the round trip, as the uplink is (a TIMESYNC clock offset would assume the same
        symmetry)."""
        return self._half_rtt_vehicle_s()

    def _transport_delay_s(self) -> float:
        """Setpoint transport delay [vehicle s]: the mission's, else half the last TIMESYNC round
        trip scaled to vehicle time (0 unknown)."""
        fixed = self.plan.step.transport_delay_s
        if fixed is not None:
            return fixed
        return self._half_rtt_vehicle_s()

    def _send(self, wall: float) -> None:
        self.link.send_setpoint(self.sp)
        self.last_sent_wall = wall
        _, veh = self._now()
        self.last_sent_vehicle = veh
        if self.sm.flying:
            self.rec.sent(veh)

    def _stream(self) -> None:
        if not self.streaming or self.sp is None:
            return
        wall, veh = self._now()
        period = 1.0 / self.cfg.setpoint_rate_hz
        due_vehicle = math.isfinite(veh) and veh - self.last_sent_vehicle >= period
        due_wall = wall - self.last_sent_wall >= period  # floor: never slower than real time
        if due_vehicle or due_wall:
            self._send(wall)

    # ------------------------------------------------------------------ supervision
    def _link_lost(self) -> str | None:
        """Why the link counts as dead (nothing at all from the vehicle, no heartbeat and no
        state, for ``link_lost_s`` wall seconds), in any phase after the first heartbeat; else None.
        Wall time, because no vehicle timestamp arrives over a dead link."""
        tel = self.link.telemetry
        if tel is None or self.sm.finished:
            return None
        closed = getattr(self.link, "closed_reason", None)
        seen = [w for w in (tel.last_heartbeat_wall_s, tel.latest.wall_s if tel.latest else math.nan)
                if math.isfinite(w)]
        silent_s = self.clock() - max(seen) if seen else 0.0
        if closed:
            # a closed connection carries nothing more: no reason to wait out link_lost_s
            why = closed
        elif silent_s <= self.cfg.link_lost_s:
            return None
        else:
            why = f"nothing from the vehicle for {silent_s:.1f} s"
        before = f"{self.fault.message}; " if self.fault is not None else ""
        return (f"{before}link lost in {self.sm.phase.value}: {why} "
                f"(last seen in {tel.mode_name()}, {'armed' if tel.armed else 'disarmed'}); "
                "stopped, the autopilot has control")

    def _note_log_lost(self) -> None:
        """Once the flight log has stopped (disk full, file too large, directory gone), the flight
        cannot succeed: the result names the log, whatever the flight did besides."""
        if self.log is None or self.log.error is None:
            return
        if self._log_lost is None:
            self._log_lost = self.log.error
        if self.error is not None and self._log_lost not in self.error:
            self.error = f"{self.error}; {self._log_lost}"
        elif self.error is None and self.sm.finished:
            self.error = self._log_lost

    def _check_log(self) -> bool:
        """End the flight when its log is lost: land if airborne, stop if not armed yet.

        Returns
        -------
        bool
            True when the loss was acted on in this tick.
        """
        if self.log is None or self.log.error is None or self._log_lost is not None:
            return False
        self._log_lost = self.log.error
        tel = self.link.telemetry
        if self.sm.flying or (self.sm.phase == Phase.ARMING and tel.armed):
            self._land(f"{self._log_lost}: landing")
            return True
        if self.sm.phase in (Phase.WAIT_READY, Phase.STREAMING, Phase.OFFBOARD, Phase.ARMING):
            self.streaming = False
            self._fail(f"{self._log_lost}; the vehicle was not armed")
            return True
        return False  # already holding or landing: that goes on, the result names the log

    def _check_crash(self) -> bool:
        """Feed the crash monitor what the vehicle reports (after the mission started); on a
        crash stop streaming, cut the motors and end the flight as crashed."""
        tel = self.link.telemetry
        if self.step is None or self.sm.finished or tel.latest is None:
            return False
        n = tel.statustexts_received
        new = list(tel.statustext)[-(n - self._texts_seen):] if n > self._texts_seen else []
        self._texts_seen = n
        st = tel.latest.state
        # a disarm while our controller flies is a crash; in the autopilot's landing it is the end
        crash = self.crash_monitor.update(st.t_s, tilt_of(st.q_wxyz), float(st.pos_enu_m[2] - self.origin[2]),
                                          tel.armed, new, flying=self.sm.flying)
        if crash is None:
            return False
        self.crash = crash
        self.streaming = False
        if tel.armed:
            self.link.arm(False, force=True)  # down on the ground: the motors must stop
        _log.warning("crash in %s (%s): %s", self.sm.phase.value, crash.source, crash.message)
        self._fail(crash.message)
        return True

    def _supervise(self) -> None:
        tel = self.link.telemetry
        lost = self._link_lost()
        if lost is not None:
            self.streaming = False
            self._fail(lost)
            return
        if self._check_log() or self._check_crash():
            return
        if self._hold_stop_requested and self.sm.phase not in (Phase.FAILED, Phase.DONE):
            if self.fault is None or self.fault.kind != "interrupt":
                self._fault(Fault("interrupt", "stop", "interrupted twice: commanded hold and stopped"))
            return
        if self._land_requested and self.sm.phase in (Phase.CONNECTING, Phase.WAIT_READY,
                                                      Phase.STREAMING, Phase.OFFBOARD, Phase.ARMING):
            if not tel.armed:
                self.streaming = False
                self._fail("interrupted before take-off; the vehicle was not armed")
                return
        if self._land_requested and self.sm.flying:
            self._land("interrupted: landing")
            return
        if self.sm.flying or self.sm.phase in (Phase.STREAMING, Phase.OFFBOARD, Phase.ARMING):
            latest = tel.latest
            if latest is None:
                return
            wall = self.clock()
            age = self.sup.state_age_s(latest.state.t_s, tel.clock.last_vehicle_s, latest.wall_s, wall,
                                       tel.clock.speed)
            fault = self.sup.check_age(age)
            if fault is not None:
                by_vehicle = tel.clock.last_vehicle_s - latest.state.t_s
                by_wall = wall - latest.wall_s
                _log.warning("state stale in %s: %.3f s by vehicle time, %.3f s by wall time (x%.2f), "
                             "limit %g s", self.sm.phase.value, by_vehicle, by_wall, tel.clock.speed,
                             self.plan.safety.telemetry_timeout_s)
                self._fault(fault)
                return
        if self.sm.flying and self._hb_at_ack and tel.heartbeats > self._hb_at_ack:
            if tel.custom_mode != self.link.dialect.offboard.custom_mode:
                self.streaming = False
                self._fail(f"the vehicle left {self.link.dialect.offboard.name} (now {tel.mode_name()}); "
                           "stopped streaming, the autopilot has control")

    def _fault(self, fault: Fault) -> None:
        if self.sm.finished:
            return
        first = self.fault is None
        self.fault = fault
        _log.warning("fault in %s (%s, action %s): %s", self.sm.phase.value, fault.kind, fault.action,
                     fault.message)
        self.streaming = False
        tel = self.link.telemetry
        if fault.action == "stop":
            self.link.set_mode(self.link.dialect.hold)
            self._fail(fault.message)
            return
        if not tel.armed and self.sm.phase not in (Phase.HOLD,):
            self._fail(f"{fault.message}; the vehicle was not armed")
            return
        if first or self.sm.phase != Phase.HOLD:
            self.cmd = self.link.set_mode(self.link.dialect.hold)
            self._go(Event.FAULT, fault.message)

    def _retry_due(self) -> bool:
        """At most one retry of a refused hold/land command per ``retry_period_s`` of wall time."""
        wall = self.clock()
        if wall - self._last_retry_wall < self.cfg.retry_period_s:
            return False
        self._last_retry_wall = wall
        return True

    def _land(self, reason: str) -> None:
        self.cmd = self.link.land()
        self._go(Event.LAND, reason)

    def _finish_mission(self) -> None:
        self._land("mission complete")

    # ------------------------------------------------------------------ sequence
    def _sequence(self) -> None:
        tel = self.link.telemetry
        ph = self.sm.phase
        d = self.link.dialect
        if ph == Phase.WAIT_READY:
            if tel.ready and tel.latest is not None:
                _, _, yaw_enu = frames.quat_to_euler_zyx(tel.latest.state.q_wxyz)
                self.sp = idle_setpoint(frames.yaw_enu_to_ned(yaw_enu), 0.0)
                self.streaming = True
                self._go(Event.ESTIMATE_VALID, "estimate valid")
            elif self._elapsed() > self.cfg.ready_timeout_s:
                self._fail(f"the vehicle did not report a valid estimate within {self.cfg.ready_timeout_s:g} s"
                           f"{self._last_text()}{self._link_hint()}")
        elif ph == Phase.STREAMING:
            if self._vehicle_elapsed() >= self.cfg.stream_before_offboard_s:
                self.cmd = self.link.set_mode(d.offboard)
                self._go(Event.STREAMED, f"requested {d.offboard.name}")
        elif ph == Phase.OFFBOARD:
            c = self.cmd
            if c.done and not c.accepted:
                self.streaming = False
                self._fail(f"{self._command_failed(d.offboard.name, c)}; not armed")
                return
            if c.accepted and not self._hb_at_ack:
                self._hb_at_ack = tel.heartbeats
            if c.accepted and tel.heartbeats > self._hb_at_ack and tel.custom_mode == d.offboard.custom_mode:
                self.cmd = self.link.arm(True)
                self._go(Event.OFFBOARD_CONFIRMED, f"{d.offboard.name} confirmed by heartbeat")
            elif self._elapsed() > self.cfg.offboard_timeout_s:
                self.streaming = False
                self._fail(f"{d.offboard.name} not confirmed within {self.cfg.offboard_timeout_s:g} s "
                           f"({c.describe()}, mode {tel.mode_name()}){self._last_text()}"
                           f"{self._link_hint()}; not armed")
        elif ph == Phase.ARMING:
            c = self.cmd
            if c.done and not c.accepted:
                self.streaming = False
                self._fail(self._command_failed("ARM", c) if c.result == RESULT_TIMEOUT
                           else f"arming refused ({c.describe()}){self._last_text()}")
                return
            if tel.armed and tel.latest is not None:
                self._start_mission()
            elif self._elapsed() > self.cfg.arm_timeout_s:
                self.streaming = False
                self._fail(f"not armed within {self.cfg.arm_timeout_s:g} s ({c.describe()}){self._last_text()}")
        elif ph == Phase.AUTOLAND:
            self._autoland()
        elif ph == Phase.HOLD:
            self._hold()

    def _start_mission(self) -> None:
        st = self.link.telemetry.latest.state
        self.origin = np.array(st.pos_enu_m, dtype=float)
        _, _, yaw = frames.quat_to_euler_zyx(st.q_wxyz)
        self.traj = self.plan.make_trajectory(yaw)
        self._landing_height_fn = getattr(self.traj, "landing_height_at", None)
        self.step = self.plan.make_step()
        self.t_track0 = st.t_s
        gate = self.plan.step.liftoff
        self._liftoff = gate.detector(self.plan.thrust.g_m_s2) if gate is not None else None
        self._thrust_frac_sent = 0.0
        self._touchdown = TouchdownDetector(g_m_s2=self.plan.thrust.g_m_s2)
        lifted = self._lifted_off()
        self.step.reset(st, self._reference_at_start(), lifted_off=lifted)
        ref, idx, kind, _ = self._reference(st.t_s, lifted)
        self._hb_at_ack = max(self._hb_at_ack, 1)
        self._go(segment_event(kind), f"armed at ({', '.join(f'{v:.2f}' for v in self.origin)}) m ENU")

    def _autoland(self) -> None:
        tel = self.link.telemetry
        d = self.link.dialect
        c = self.cmd
        if c is not None and c.done and not c.accepted and self._retry_due():
            # landing refused: keep trying, the vehicle must not be left without a plan
            _log.info("retrying the landing (%s)", c.describe())
            self.cmd = self.link.land()
        if self.streaming and tel.custom_mode == d.land.custom_mode:
            self.streaming = False  # the autopilot flies the landing (mavlink.md 8.1)
        if not tel.armed:
            if math.isnan(self.t_disarmed_s) and tel.latest is not None:
                self.t_disarmed_s = tel.latest.state.t_s
            if self.fault is not None:
                self._fail(f"{self.fault.message}; landed and disarmed")
            elif self._signum is not None:
                self._fail(f"interrupted by {signal.Signals(self._signum).name}: landed and disarmed")
            elif self._log_lost is not None:
                self._fail(f"{self._log_lost}; landed and disarmed")
            else:
                self._go(Event.DISARMED, "disarmed")
            return
        wall = self.clock()
        if tel.landed_state == LANDED_ON_GROUND:
            if math.isnan(self._on_ground_since):
                self._on_ground_since = wall
            on_ground_s = wall - self._on_ground_since
            if on_ground_s > self.cfg.disarm_after_landed_s / max(tel.clock.speed, 1.0) and not self._disarm_sent:
                _log.info("on the ground %.2f s and still armed: sending disarm", on_ground_s)
                self.link.arm(False)
                self._disarm_sent = True
        if self._elapsed() > self.cfg.land_timeout_s:
            self._fail(f"not disarmed within {self.cfg.land_timeout_s:g} s of the landing command "
                       f"(mode {tel.mode_name()})")

    def _hold(self) -> None:
        tel = self.link.telemetry
        d = self.link.dialect
        f = self.fault
        c = self.cmd
        held = tel.custom_mode == d.hold.custom_mode or (c is not None and c.accepted)
        wants_land = f is not None and (f.action == "hold_then_land" or self.plan.safety.fault_action == "land")
        if not tel.armed:
            self._fail(f"{f.message}; vehicle disarmed")
            return
        fresh = tel.latest is not None and (self.clock() - tel.latest.wall_s) < self.cfg.hold_fresh_s
        if wants_land and held and fresh and self._vehicle_elapsed() >= self.cfg.hold_confirm_s:
            self._land(f"{f.message}: landing")
            return
        if not wants_land and held and self._vehicle_elapsed() >= self.cfg.hold_confirm_s:
            self._fail(f"{f.message}; commanded {d.hold.name}, the vehicle holds")
            return
        if c is not None and c.done and not c.accepted and self._elapsed() < self.cfg.hold_retry_window_s and self._retry_due():
            _log.info("retrying %s (%s)", d.hold.name, c.describe())
            self.cmd = self.link.set_mode(d.hold)
        if self._elapsed() > self.cfg.hold_timeout_s:
            self._fail(f"{f.message}; {d.hold.name} not confirmed ({c.describe() if c else '-'})")

    # ------------------------------------------------------------------ output
    def _show_status(self) -> None:
        if self.status is None:
            return
        wall = self.clock()
        if wall - self._last_status < self.cfg.status_period_s:
            return
        self._last_status = wall
        self.status(self.status_line())

    def status_line(self) -> str:
        """Phase, position error, stream rates and state age."""
        tel = self.link.telemetry
        if tel is None:
            return f"{self.sm.phase.value:<10} waiting for heartbeat"
        wall = self.clock()
        src = tel.state_source or "LOCAL_POSITION_NED"
        st_hz = tel.rates[src].rate_hz(wall) if src in tel.rates else 0.0
        err = self.rec.last_error_m if self.sm.flying else math.nan
        age = self.ages_s[-1] * 1e3 if self.ages_s else math.nan
        t = (tel.latest.state.t_s - self.t_track0) if tel.latest and math.isfinite(self.t_track0) else math.nan
        return (f"{self.sm.phase.value:<10} mode {tel.mode_name():<12} armed {int(tel.armed)}  t {t:6.1f} s  "
                f"err {err:5.3f} m  state {st_hz:5.1f} Hz  age {age:5.1f} ms  x{tel.clock.speed:.1f}")

    def _ground_section(self) -> dict:
        """The first and last seconds: when the loop decided lift-off and touchdown (vehicle
        seconds after arming), the largest tilt it commanded before lift-off, and after the
        touchdown the vehicle's own largest tilt until the disarm (as it reports its attitude)
        and the time to the disarm as the heartbeat shows it (up to one heartbeat late: 1 s on
        PX4; None where there was no touchdown decision or no disarm)."""
        t0 = self.t_track0
        td = self.t_touchdown_s

        def since(t: float, start: float = t0) -> float | None:
            return float(t - start) if math.isfinite(t) and math.isfinite(start) else None

        return {"liftoff_after_arming_s": since(self.t_liftoff_s),
                "liftoff_reason": self._liftoff.reason if self._liftoff is not None else None,
                "max_tilt_before_liftoff_deg": (math.degrees(self._ground_tilt_rad)
                                                if math.isfinite(t0) else None),
                "touchdown_after_arming_s": since(td),
                "max_tilt_after_touchdown_deg": (math.degrees(self._tilt_after_touchdown_rad)
                                                 if math.isfinite(td) else None),
                "disarm_after_touchdown_s": since(self.t_disarmed_s, td)}

    def summary(self) -> dict:
        """Flight summary: result, phases, tracking metrics and link statistics."""
        tel = self.link.telemetry
        wall = self.clock()
        link = {"autopilot": self.link.dialect.name if self.link.dialect else None,
                **self.rec.link_section(tel, self.link.stats, wall - self.sm.history[0].t_wall_s),
                "saturated_ticks": self.step.saturated_ticks if self.step is not None else 0}
        out = {
            "ok": self.error is None and self._signum is None and self.crash is None,
            "result": ("interrupted" if self._signum is not None else "crashed" if self.crash is not None
                       else "ok" if self.error is None else "failed"),
            "crash": vars(self.crash) if self.crash is not None else None,
            "interrupted_by": signal.Signals(self._signum).name if self._signum is not None else None,
            "error": self.error,
            "mission": self.plan.name,
            "final_phase": self.sm.phase.value,
            "fault": vars(self.fault) if self.fault else None,
            "phases": [vars(h) for h in self.sm.history],
            **self.rec.measurements(self.plan.thrust.hover_thrust),
            "ground": self._ground_section(),
            "link": link,
        }
        return out
