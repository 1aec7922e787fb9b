"""Ctrl-C as a terminal sends it, a link that dies in any phase, and what an interrupted flight
reports (result, exit code).

A terminal's ^C signals the whole foreground process group. These tests run ``offboard-fxt demo``
under a real pseudo-terminal (``pty.fork``: the child is a session leader with the pty as its
controlling terminal, so writing ``\\x03`` to the master makes the line discipline send SIGINT to
the foreground group, exactly as a keyboard does), not with a signal to one PID.
"""

from __future__ import annotations

import json
import os
import pty
import select
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from offboard_fxt.errors import FlightError, FlightInterrupted
from offboard_fxt.link.pymavlink_link import PymavlinkLink
from offboard_fxt.mission.loader import load_mission
from offboard_fxt.runtime.config import RuntimeConfig
from offboard_fxt.runtime.flight import Flight
from offboard_fxt.runtime.plan import plan_from_mission
from offboard_fxt.runtime.plant_process import PlantProcess, free_port

MISSIONS = Path(__file__).parent / "missions"


def processes_tagged(tag: str) -> list[int]:
    """PIDs of live processes whose environment holds ``OFFBOARD_TEST_TAG=tag`` (Linux /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == os.getpid():
            continue
        try:
            env = (d / "environ").read_bytes()
            state = (d / "stat").read_text().split(") ")[-1][:1]
        except OSError:
            continue
        if f"OFFBOARD_TEST_TAG={tag}".encode() in env.split(b"\0") and state != "Z":
            out.append(int(d.name))
    return out


class PtyRun:
    """A command under a real pseudo-terminal; collects its output, can type into it."""

    def __init__(self, argv: list[str], env: dict, cwd: Path | None = None) -> None:
        self.t0 = time.monotonic()
        self.pid, self.fd = pty.fork()
        if self.pid == 0:  # child: session leader, the pty is its controlling terminal
            if cwd is not None:
                os.chdir(cwd)
            os.execvpe(argv[0], argv, env)
        self.out = b""
        self.returncode: int | None = None

    @property
    def text(self) -> str:
        return self.out.decode(errors="replace").replace("\r", "\n")

    def read_until(self, pred, timeout_s: float) -> bool:
        """Read output until ``pred(text)`` holds (True) or the timeout / end of output (False)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if pred(self.text):
                return True
            r, _, _ = select.select([self.fd], [], [], 0.1)
            if r:
                try:
                    data = os.read(self.fd, 65536)
                except OSError:  # EIO: the child closed the terminal
                    return pred(self.text)
                if not data:
                    return pred(self.text)
                self.out += data
        return pred(self.text)

    def type(self, data: bytes) -> None:
        os.write(self.fd, data)

    def wait(self, timeout_s: float) -> int | None:
        """Drain the output until the child exits; its exit code (128+n for a signal), or None."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.read_until(lambda _t: False, 0.2)
            pid, status = os.waitpid(self.pid, os.WNOHANG)
            if pid:
                self.read_until(lambda _t: False, 0.2)
                self.returncode = os.waitstatus_to_exitcode(status)
                if self.returncode < 0:
                    self.returncode = 128 - self.returncode
                return self.returncode
        return None

    def ctrl_c(self, timeout_s: float) -> tuple[int | None, float]:
        """Press Ctrl-C; return the exit code (None if still running after ``timeout_s`` [s])
        and the wall time from the key press to the exit [s]."""
        self.type(b"\x03")
        t_c = time.monotonic()
        rc = self.wait(timeout_s)
        return rc, time.monotonic() - t_c

    def kill(self) -> None:
        try:
            os.killpg(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        try:
            os.waitpid(self.pid, 0)
        except ChildProcessError:
            pass
        os.close(self.fd)


def demo_env(tag: str) -> dict:
    env = dict(os.environ, MPLBACKEND="Agg", OFFBOARD_TEST_TAG=tag, COLUMNS="200")
    return env


@pytest.mark.network
@pytest.mark.timeout(150)
def test_ctrl_c_in_a_terminal_during_demo_lands_on_the_live_plant_and_exits_130(tmp_path):
    """GIVEN ``offboard-fxt demo`` in a real terminal (pty) flying the hop mission at x3
    WHEN the user presses Ctrl-C during the hover (the terminal signals the whole foreground group)
    THEN the bundled plant is not in that group and keeps flying, so the runtime lands it and sees
    it disarm; the run reports INTERRUPTED (table, summary, exit code 130) well before the 60 s
    landing timeout; and the plant is stopped afterwards (no process left with the test's tag).

    Before the fix the plant died with the ^C, the autoland never saw a disarm and the demo ended
    ``FAILED: not disarmed within 60 s of the landing command`` with exit code 3.
    """
    tag = uuid.uuid4().hex
    out = tmp_path / "demo"
    run = PtyRun([sys.executable, "-m", "offboard_fxt.cli", "demo", "--speed", "3", "--mission",
                  str(MISSIONS / "hop.yaml"), "--out", str(out)], demo_env(tag))
    try:
        # the live status line shows the phase; wait for the hover (hop: 0.6 m, hold 1 s)
        assert run.read_until(lambda t: "tracking " in t, 90), run.text[-3000:]
        rc, took_s = run.ctrl_c(60)
    finally:
        if run.returncode is None:
            run.kill()
    text = run.text
    assert rc == 130, text[-3000:]
    assert took_s < 30, f"{took_s:.1f} s from ^C to exit"
    assert "INTERRUPTED (SIGINT): landed and disarmed" in " ".join(text.split()), text[-3000:]
    assert "offboard-fxt: error: interrupted by SIGINT: landed and disarmed" in text
    # the table's final phase says how far it got (the autopilot's landing), not a bare "failed"
    assert "failed (from autoland)" in text, text[-3000:]
    assert "Traceback" not in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["result"] == "interrupted" and summary["interrupted_by"] == "SIGINT"
    assert summary["ok"] is False
    reasons = [p["reason"] for p in summary["phases"]]
    assert "interrupted: landing" in reasons  # the runtime handed over to the autopilot's landing
    assert summary["phases"][-1]["reason"] == "interrupted by SIGINT: landed and disarmed"
    # the plant ran until the runtime was done with it, then was stopped
    assert "Traceback" not in (out / "plant.log").read_text()
    assert processes_tagged(tag) == []


@pytest.mark.network
@pytest.mark.timeout(120)
def test_ctrl_c_while_waiting_for_the_heartbeat_stops_at_once(tmp_path):
    """GIVEN ``offboard-fxt fly`` to a UDP port where nothing answers, in a real terminal
    WHEN the user presses Ctrl-C while it waits for the heartbeat
    THEN it stops within 2 s (not after the 15 s connect timeout) with exit code 130 and one line.
    """
    port = free_port()
    run = PtyRun([sys.executable, "-m", "offboard_fxt.cli", "fly", f"udpin://127.0.0.1:{port}",
                  "--mission", str(MISSIONS / "hop.yaml"), "--log", str(tmp_path / "log")],
                 demo_env(uuid.uuid4().hex))
    try:
        assert run.read_until(lambda t: "waiting for" in t, 30), run.text
        time.sleep(0.5)
        rc, took_s = run.ctrl_c(10)
    finally:
        if run.returncode is None:
            run.kill()
    assert rc == 130, run.text
    assert took_s < 2.0, f"{took_s:.1f} s"
    assert "interrupted while waiting for the vehicle's heartbeat" in run.text
    assert "Traceback" not in run.text


def _fly_and_kill_plant_in(tmp_path, phase: str, plant_args=()):
    """Fly hop.yaml in-process against a plant at x3; SIGKILL the plant the first time the
    runtime's status callback sees ``phase``. Return (error, seconds from kill to the end)."""
    plan = plan_from_mission(load_mission(str(MISSIONS / "hop.yaml")))
    port, plant_port = free_port(), free_port()
    plant = PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", ["--speed", "3", "--quiet", *plant_args],
                         log_file=tmp_path / "plant.log")
    killed = {}
    with plant:
        flight = Flight(PymavlinkLink(f"udpin://127.0.0.1:{port}"), plan, tmp_path / "log")

        def status(_line):
            if "t" not in killed and flight.sm.phase.value == phase:
                plant.proc.kill()
                killed["t"] = time.monotonic()

        flight.status = status
        err = None
        try:
            flight.run()
        except FlightError as exc:
            err = str(exc)
    assert "t" in killed, f"phase {phase} never reached: {err}"
    return err, time.monotonic() - killed["t"], flight


@pytest.mark.network
@pytest.mark.timeout(120)
@pytest.mark.parametrize("phase", ["wait_ready", "autoland"])
def test_a_dead_link_is_detected_in_every_phase(tmp_path, phase):
    """GIVEN a flight whose plant dies (SIGKILL) while the runtime waits for the estimate, or
    during the autopilot's landing (where the runtime only watches and streams nothing)
    THEN the runtime reports the lost link within ``link_lost_s`` (3 s of silence) plus a tick,
    naming the phase, instead of waiting for the 60 s ready or landing timeout.
    """
    args = ["--ready-after", "3.0"] if phase == "wait_ready" else []
    err, took_s, flight = _fly_and_kill_plant_in(tmp_path, phase, args)
    limit = RuntimeConfig().link_lost_s
    assert err is not None and f"link lost in {phase}: nothing from the vehicle for" in err, err
    # silence counts from the last message, which came up to one status period (0.25 s) before
    # the kill; the end comes at the first tick after the limit
    assert limit - 0.5 <= took_s <= limit + 1.0, f"{took_s:.2f} s"
    assert flight.summary()["final_phase"] == "failed"


def test_link_lost_limit_is_3_s():
    """The dead-link limit's value (configuration, asserted exactly)."""
    assert RuntimeConfig().link_lost_s == 3.0
    with pytest.raises(ValueError, match="link_lost_s"):
        RuntimeConfig(link_lost_s=0.0)


def test_interrupted_exit_codes_are_the_shells():
    """SIGINT -> 130 and SIGTERM -> 143 (128 + signal number), as shells report them; and the
    error survives pickling with its signal."""
    import pickle

    assert FlightInterrupted("x", signal.SIGINT).exit_code == 130
    assert FlightInterrupted("x", signal.SIGTERM).exit_code == 143
    e = pickle.loads(pickle.dumps(FlightInterrupted("landed", signal.SIGTERM)))
    assert e.exit_code == 143 and str(e) == "landed"


@pytest.mark.network
@pytest.mark.timeout(120)
def test_sigterm_mid_mission_reports_interrupted_and_exits_143(tmp_path):
    """GIVEN ``offboard-fxt demo`` flying the hop mission
    WHEN it gets one SIGTERM during the hover (as ``timeout`` sends it)
    THEN it lands, and reports the flight as interrupted: exit code 143, ``INTERRUPTED`` in the
    table, ``result: interrupted`` in summary.json (not "OK", final phase ``done``, exit 0).
    """
    out = tmp_path / "demo"
    proc = subprocess.Popen([sys.executable, "-m", "offboard_fxt.cli", "demo", "--speed", "3", "--mission",
                             str(MISSIONS / "hop.yaml"), "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, MPLBACKEND="Agg", COLUMNS="200"))
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            csv = out / "flight.csv"
            if csv.exists() and ",tracking," in csv.read_text():
                break
            time.sleep(0.2)
        proc.send_signal(signal.SIGTERM)
        text, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, text[-3000:]
    assert "INTERRUPTED (SIGTERM): landed and disarmed" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["result"] == "interrupted" and summary["interrupted_by"] == "SIGTERM"
    assert summary["final_phase"] != "done"
    # the table says how far the interrupted flight got: it landed in the autopilot's landing
    assert "failed (from autoland)" in text, text[-3000:]
