"""Process faults: SIGINT and SIGTERM in each flight phase, the controller raising inside the loop,
the log directory becoming unwritable.

Signals are delivered to the flying process at the moment the proxy sees the phase's first
message on the wire (heartbeat out = waiting for the estimate, first setpoint = streaming, the
OFFBOARD request, the ARM request) or at a plant time after arming (take-off, hover, landing).
Most flights run the runtime in this process (its handlers are installed on the main thread, as
in the CLI); two run the real ``offboard-fxt fly`` to check exit codes and messages end to end.
"""

import dataclasses
import json
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from offboard_fxt.runtime.flightlog import read_log

from .harness import MISSIONS, assert_safe_outcome, fly_cli, fly_inprocess

pytestmark = [pytest.mark.faults, pytest.mark.network, pytest.mark.timeout(150)]

MAV_CMD_DO_SET_MODE, MAV_CMD_ARM = 176, 400


def _phase_trigger(phase: str):
    """Predicate on (uplink message or None, proxy) telling that ``phase`` has been reached."""
    def pred(m, proxy):
        if phase == "wait_ready":  # 1 s into the plant's 3 s estimator start-up
            return m is not None and m.get_type() == "HEARTBEAT" and proxy.t_vehicle_s >= 1.0
        if phase == "streaming":
            return m is not None and m.get_type() == "SET_ATTITUDE_TARGET"
        if phase == "offboard":
            return m is not None and m.get_type() == "COMMAND_LONG" and m.command == MAV_CMD_DO_SET_MODE
        if phase == "arming":
            return m is not None and m.get_type() == "COMMAND_LONG" and m.command == MAV_CMD_ARM
        after = {"takeoff": 0.8, "tracking": 4.0, "landing": 7.5}[phase]
        return proxy.armed and proxy.t_vehicle_s >= proxy.t_armed_s + after
    return pred


class _Signaller:
    """Uplink hook that fires ``send(signum)`` once per entry of ``signums`` when the phase is
    reached (later entries 1.5 plant seconds apart)."""

    def __init__(self, phase: str, signums, send):
        self.pred = _phase_trigger(phase)
        self.signums = list(signums)
        self.send = send
        self.proxy = None
        self.sent_at: list[float] = []

    def hook(self, tap):
        if self.proxy is None or not self.signums:
            return None
        if self.sent_at and tap.t_vehicle_s < self.sent_at[-1] + 1.5:
            return None
        if self.sent_at or self.pred(tap.msg, self.proxy):
            self.sent_at.append(tap.t_vehicle_s)
            self.send(self.signums.pop(0))
        return None


PRE_ARM = ("wait_ready", "streaming", "offboard")
FLYING = ("takeoff", "tracking", "landing")


def _fly_with_signals(tmp_path, phase, signums):
    stray = []
    old = signal.signal(signal.SIGINT, lambda *a: stray.append(a[0]))
    old_term = signal.signal(signal.SIGTERM, lambda *a: stray.append(a[0]))
    pid = os.getpid()
    sig = _Signaller(phase, signums, lambda s: os.kill(pid, s))
    # a later estimate (3 s) keeps the vehicle in wait_ready long enough to be interrupted there
    plant_args = ["--ready-after", "3.0"] if phase == "wait_ready" else []
    try:
        res = fly_inprocess(tmp_path, plant_args=plant_args, up=sig.hook,
                            during=lambda ctx: setattr(sig, "proxy", ctx["proxy"]))
    finally:
        signal.signal(signal.SIGINT, old)
        signal.signal(signal.SIGTERM, old_term)
    assert sig.sent_at, (f"the phase was never reached: the flight ended with {res.error!r} "
                         f"in phase {res.summary.get('final_phase') if res.summary else None!r}")
    return res, stray


def _fly_cli_with_signal(tmp_path, phase, signum):
    """Fly the real CLI and send ``signum`` to its process when ``phase`` is reached; return
    the result and the signaller (its ``sent_at`` says whether the phase was reached)."""
    holder = {}
    sig = _Signaller(phase, [signum], lambda s: holder["proc"].send_signal(s))

    def on_proc(proc, proxy):
        holder["proc"] = proc
        sig.proxy = proxy

    return fly_cli(tmp_path, up=sig.hook, on_proc=on_proc), sig


# SIGINT in every phase; SIGTERM (the same handler) in one phase of each group in the CI set and
# in the others behind the slow marker, to keep the suite short
_SLOW = pytest.mark.slow


def _cases(phases, term_phase):
    out = []
    for ph in phases:
        out.append(pytest.param(ph, signal.SIGINT, id=f"SIGINT-{ph}"))
        marks = () if ph == term_phase else (_SLOW,)
        out.append(pytest.param(ph, signal.SIGTERM, id=f"SIGTERM-{ph}", marks=marks))
    return out


@pytest.mark.parametrize(("phase", "signum"), _cases(PRE_ARM, "streaming"))
def test_signal_before_takeoff_stops_without_arming(tmp_path, phase, signum):
    # GIVEN a signal while the runtime waits for the estimate, streams, or asks for OFFBOARD
    res, stray = _fly_with_signals(tmp_path, phase, [signum])
    # THEN it stops in one line, the vehicle never armed, and the log is complete
    assert not stray, "a signal arrived after the flight had restored the handlers"
    assert res.error == "interrupted before take-off; the vehicle was not armed"
    assert res.truth["armed"].max() == 0
    assert_safe_outcome(res)


@pytest.mark.parametrize(("phase", "signum"), _cases(FLYING, "tracking"))
def test_signal_in_flight_lands_and_disarms(tmp_path, phase, signum):
    # GIVEN one signal during take-off, hover or the landing segment
    res, stray = _fly_with_signals(tmp_path, phase, [signum])
    # THEN the runtime hands over to the autopilot's landing, waits for the disarm, and reports
    # the flight as interrupted (not as a completed mission)
    assert not stray
    assert res.error == f"interrupted by {signal.Signals(signum).name}: landed and disarmed", res.error
    assert res.summary["result"] == "interrupted"
    reasons = [p["reason"] for p in res.summary["phases"]]
    assert "interrupted: landing" in reasons
    assert res.truth["armed"][-1] == 0 and res.truth["on_ground"][-1] == 1
    assert "LAND" in res.modes_after(0.0)
    assert_safe_outcome(res)


def test_signal_while_arming_ends_disarmed_or_held_on_the_ground(tmp_path):
    # GIVEN SIGINT the moment the ARM request goes out (the vehicle may arm just after)
    res, stray = _fly_with_signals(tmp_path, "arming", [signal.SIGINT])
    # THEN either the runtime stopped before arming was reported (it then never streams again and
    # PX4's offboard-loss failsafe or its pre-flight auto-disarm takes over on the ground), or
    # arming was reported first and the runtime landed
    assert not stray
    assert res.error in ("interrupted by SIGINT: landed and disarmed",
                         "interrupted before take-off; the vehicle was not armed"), res.error
    up = -(res.truth["z_ned_m"] - res.truth["z_ned_m"][0])
    if res.error.startswith("interrupted before"):
        assert float(up.max()) < 0.2  # never took off
    assert_safe_outcome(res)


def test_second_signal_commands_hold_and_stops(tmp_path):
    # GIVEN SIGINT in the hover (landing starts) and a second one 1.5 s later
    res, stray = _fly_with_signals(tmp_path, "tracking", [signal.SIGINT, signal.SIGINT])
    # THEN the runtime commands HOLD and stops at once (no waiting for the landing)
    assert not stray
    assert res.error == "interrupted twice: commanded hold and stopped"
    assert res.truth["mode"][-1] in ("HOLD", "LAND") or res.truth["armed"][-1] == 0
    assert_safe_outcome(res)


def test_cli_sigint_in_flight_exits_130_after_landing(tmp_path):
    # GIVEN the real CLI and SIGINT in the hover
    res, sig = _fly_cli_with_signal(tmp_path, "tracking", signal.SIGINT)
    # THEN exit code 130 (interrupted, as shells report SIGINT), no traceback, landed and
    # disarmed, log and summary readable
    assert sig.sent_at
    assert res.extra["returncode"] == 130, res.extra["stderr"][-2000:]
    assert "Traceback" not in res.extra["stderr"]
    assert res.truth["armed"][-1] == 0 and res.truth["on_ground"][-1] == 1
    assert_safe_outcome(res)


def test_cli_sigterm_before_takeoff_exits_143_with_one_line(tmp_path):
    # GIVEN the real CLI and SIGTERM while it streams before OFFBOARD
    res, sig = _fly_cli_with_signal(tmp_path, "streaming", signal.SIGTERM)
    # THEN exit code 143 (interrupted by SIGTERM) with one error line, and the vehicle never armed
    assert sig.sent_at
    err_lines = [ln for ln in res.extra["stderr"].splitlines() if "error" in ln.lower()]
    assert res.extra["returncode"] == 143, res.extra["stderr"][-2000:]
    assert "Traceback" not in res.extra["stderr"]
    assert err_lines == ["offboard-fxt: error: interrupted before take-off; the vehicle was not armed"]
    assert res.truth["armed"].max() == 0
    assert_safe_outcome(res)


class _RaisingController:
    """Wraps a real controller and raises on its ``fail_at``-th update (a bug in the loop)."""

    def __init__(self, inner, fail_at: int):
        self._inner, self._n, self._fail_at = inner, 0, fail_at
        self.name = inner.name

    def reset(self, state, ref):
        self._inner.reset(state, ref)

    def update(self, t_s, state, ref):
        self._n += 1
        if self._n >= self._fail_at:
            raise ZeroDivisionError("injected fault")
        return self._inner.update(t_s, state, ref)

    @property
    def diagnostics(self):
        return self._inner.diagnostics


def test_controller_raising_inside_the_loop_holds(tmp_path):
    # GIVEN a controller that raises on its 150th update (~5 s after arming at 30 Hz)
    def edit(plan):
        make = plan.make_controller
        return dataclasses.replace(plan, make_controller=lambda: _RaisingController(make(), 150))

    res = fly_inprocess(tmp_path, plan_edit=edit)
    # THEN the loop stops streaming, commands HOLD and reports the exception in one line
    assert res.error is not None and "ZeroDivisionError in the control loop: injected fault" in res.error
    assert res.summary["fault"]["kind"] == "exception"
    assert res.truth["mode"][-1] == "HOLD" and res.truth["armed"][-1] == 1
    assert_safe_outcome(res)


def _assert_log_loss_landed(res, cause: str, summary: dict) -> list[str]:
    """The flight ended on its lost log: one warning, one error line naming the log and the
    landing, exit 3, the table printed, landed and disarmed inside the fence; the error lines."""
    err = res.extra["stderr"]
    assert "Traceback" not in err, err[-3000:]
    assert res.extra["returncode"] == 3, err[-2000:]
    lines = [ln for ln in err.splitlines() if ln.strip()]
    warnings = [ln for ln in lines if "WARNING" in ln and "logging stopped" in ln]
    assert len(warnings) == 1 and cause in warnings[0], err[-2000:]
    final = lines[-1]
    assert final.startswith("offboard-fxt: error: flight log ") and cause in final, final
    assert final.endswith("logging stopped; landed and disarmed"), final
    assert "tracking RMSE after takeoff" in res.extra["stdout"] and "FAILED" in res.extra["stdout"]
    assert res.truth["armed"][-1] == 0 and res.truth["on_ground"][-1] == 1
    # landed at once: the landing was commanded in the air, before the mission's own landing,
    # and the plant was in LAND within 1 s (vehicle time) of it
    phases = summary["phases"]
    assert [p["phase"] for p in phases[-2:]] == ["autoland", "failed"], phases
    assert phases[-3]["phase"] in ("takeoff", "tracking") and "logging stopped: landing" in phases[-2]["reason"]
    t_land = res.truth["t_s"][np.argmax(res.truth["mode"] == "LAND")]
    assert 0.0 <= t_land - phases[-2]["t_vehicle_s"] < 1.0
    return lines


def test_flight_log_cut_by_the_file_size_limit_lands_and_fails_with_the_summary_kept(tmp_path):
    # GIVEN the runtime's files capped at 60 kB (RLIMIT_FSIZE; the flight log reaches that about
    # 3 s after arming, in the hover): every later write of the log fails with EFBIG
    def cap():
        resource.setrlimit(resource.RLIMIT_FSIZE, (60_000, 60_000))

    # WHEN it flies the hover at x1 plant speed: the fault under test is the log, not the
    # machine's load, and at x2 a 0.26 s scheduling stall (seen in full-suite runs) is already
    # the 0.5 s telemetry limit in vehicle time
    res = fly_cli(tmp_path, preexec_fn=cap, speed=1.0)
    # THEN the runtime lands at once (the flight cannot be recorded) and fails with exit 3: one
    # warning, one error line, the table; before, the flight went on and exited 0
    _assert_log_loss_landed(res, "File too large", res.summary)
    assert not res.summary["ok"] and "File too large" in res.summary["error"]
    assert_safe_outcome(res, expect_log=False)
    # AND what was written before the failure is still readable, up to the air
    cfg, cols = read_log(res.log_dir)
    assert cfg.get("mission") and cols["phase"][-1] in ("takeoff", "tracking")


def _tmpfs_wrap(mount_at, size_kb: int, copy_to) -> tuple[str, ...]:
    """A command prefix running the rest in a private mount namespace with a ``size_kb`` tmpfs at
    ``mount_at`` (a real full disk), copying what was written there to ``copy_to`` at the end."""
    script = ('mount -t tmpfs -o size="$1"k tmpfs "$2" || exit 99; shift 2; "$@"; rc=$?; '
              f'cp -a "{mount_at}/." "{copy_to}/" 2>/dev/null; exit $rc')
    return ("unshare", "-rm", "sh", "-c", script, "sh", str(size_kb), str(mount_at))


def _can_mount_tmpfs(tmp_path) -> bool:
    d = tmp_path / "probe"
    d.mkdir()
    try:
        r = subprocess.run(list(_tmpfs_wrap(d, 64, tmp_path)) + ["true"], capture_output=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return r.returncode == 0


def test_full_disk_in_flight_lands_fails_and_keeps_the_summary_where_it_says(tmp_path):
    """GIVEN ``fly`` writing its run folder on a 96 kB tmpfs (a real full disk: the log fills it
    a few seconds after take-off, in the hover)
    THEN the runtime lands at once and fails (exit 3) with one warning and one error line naming
    the log, prints the table, and, the summary not fitting on the disk, writes it to the
    system's temporary folder and says where; the log up to the full disk is intact. Before: the
    flight went on, exited 0, and printed no table and no summary."""
    if not _can_mount_tmpfs(tmp_path):
        pytest.skip("no unprivileged mount namespace here (unshare -rm) to make a tiny tmpfs")
    disk, copy = tmp_path / "log", tmp_path / "copied"
    disk.mkdir()
    copy.mkdir()
    res = fly_cli(tmp_path, speed=1.0, wrap=_tmpfs_wrap(disk, 96, copy))
    note = [ln for ln in res.extra["stderr"].splitlines() if "summary not written to" in ln]
    assert len(note) == 1, res.extra["stderr"][-2000:]
    alt = Path(note[0].split("written to ")[-1].removesuffix(" instead"))
    try:
        kept = json.loads(alt.read_text())
    finally:
        alt.unlink(missing_ok=True)
    assert not kept["ok"] and "No space left on device" in kept["error"]
    assert kept["final_phase"] == "failed" and kept["tracking"]["n"] > 0
    _assert_log_loss_landed(res, "No space left on device", kept)
    assert not (copy / "summary.json").exists()
    cfg, cols = read_log(copy)
    assert cfg.get("mission") and cols["phase"][-1] in ("takeoff", "tracking")


def test_full_disk_in_a_demo_skips_the_figures_and_keeps_the_summary(tmp_path):
    """GIVEN ``demo`` with its ``--out`` on a 200 kB tmpfs (the log fills it in the flight)
    THEN exit 3 with the log's error last, "figures skipped: No space left on device" and no
    half-written figure, the summary in the temporary folder; before, the demo crashed saving
    the figures (a traceback)."""
    if not _can_mount_tmpfs(tmp_path):
        pytest.skip("no unprivileged mount namespace here (unshare -rm) to make a tiny tmpfs")
    disk, copy = tmp_path / "disk", tmp_path / "copied"
    disk.mkdir()
    copy.mkdir()
    cmd = [*_tmpfs_wrap(disk, 200, copy), sys.executable, "-m", "offboard_fxt.cli", "demo", "--quiet",
           "--speed", "2", "--mission", str(MISSIONS / "hover.yaml"), "--out", str(disk / "demo")]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=150,
                       env=dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1"))
    assert "Traceback" not in r.stderr, r.stderr[-3000:]
    assert r.returncode == 3, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert lines[-1].endswith("No space left on device); logging stopped; landed and disarmed"), lines[-1]
    assert "offboard-fxt: figures skipped: No space left on device" in lines
    note = [ln for ln in lines if "summary not written to" in ln]
    assert len(note) == 1, lines
    alt = Path(note[0].split("written to ")[-1].removesuffix(" instead"))
    try:
        assert json.loads(alt.read_text())["final_phase"] == "failed"
    finally:
        alt.unlink(missing_ok=True)
    assert "tracking RMSE after takeoff" in r.stdout
    assert (copy / "demo" / "flight.csv").exists() and not (copy / "demo" / "figures").exists()
