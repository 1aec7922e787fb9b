"""One port, one owner: the runtime and the plant take their listening ports alone and name the
holder when they cannot. Real processes on real loopback sockets."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time

import pytest

from offboard_fxt.ports import PortInUse, bind_udp, holder_of
from offboard_fxt.runtime.flightlog import read_log
from offboard_fxt.runtime.plant_process import PlantProcess, free_port

from .conftest import MISSIONS, wait_for_phase

ENV = dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1")
CLI = [sys.executable, "-m", "offboard_fxt.cli"]


def _run(args, timeout=60, cwd=None):
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout, env=ENV, cwd=cwd)


def _one_line(stderr: str) -> str:
    lines = [ln for ln in stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr[-2000:]
    return lines[0]


def test_an_exclusive_bind_refuses_a_second_socket_and_names_this_process():
    # GIVEN a UDP port bound alone by this process
    with bind_udp("127.0.0.1", 0) as first:
        port = first.getsockname()[1]
        # WHEN it is bound a second time / THEN PortInUse names the holder (this test's process)
        with pytest.raises(PortInUse) as exc:
            bind_udp("127.0.0.1", port, f"udpin://127.0.0.1:{port}")
        assert f"UDP port {port} on 127.0.0.1 is in use by this process" in str(exc.value)
        assert holder_of("udp", port).startswith("this process")
    assert holder_of("udp", port) is None


def test_holder_of_names_another_process_by_its_command_line(tmp_path):
    # GIVEN a child process holding a UDP port (bound with SO_REUSEADDR, as pymavlink and MAVSDK do)
    code = ("import socket,sys,time; s=socket.socket(socket.AF_INET,socket.SOCK_DGRAM); "
            "s.setsockopt(socket.SOL_SOCKET,socket.SO_REUSEADDR,1); s.bind(('127.0.0.1',0)); "
            "print(s.getsockname()[1],flush=True); time.sleep(30)")
    p = subprocess.Popen([sys.executable, "-c", code, "holder-marker"], stdout=subprocess.PIPE, text=True)
    try:
        port = int(p.stdout.readline())
        # THEN its pid and command line are named, and an exclusive bind is refused
        who = holder_of("udp", port)
        assert who.startswith(f"process {p.pid} (") and "holder-marker" in who, who
        with pytest.raises(PortInUse):
            bind_udp("127.0.0.1", port)
    finally:
        p.kill()
        p.wait(5)


@pytest.mark.network
@pytest.mark.parametrize("backend", ["pymavlink", "mavsdk"])
def test_fly_on_a_port_another_program_holds_is_refused_at_once_naming_it(tmp_path, backend):
    """GIVEN a UDP port held by a socket with SO_REUSEADDR (what pymavlink's udpin and MAVSDK set,
    so a second such socket used to bind beside it and share the datagrams)
    WHEN ``fly`` listens on it
    THEN one line, exit 2, naming the holding process, no run folder; before the fix pymavlink
    bound beside it and waited 15 s for a heartbeat (exit 3)."""
    holder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    holder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    holder.bind(("127.0.0.1", 0))
    port = holder.getsockname()[1]
    try:
        r = _run(["fly", f"udpin://127.0.0.1:{port}", "--mission", str(MISSIONS / "hop.yaml"),
                  "--backend", backend, "--log", str(tmp_path / "log"), "--quiet"], timeout=30)
    finally:
        holder.close()
    assert r.returncode == 2, r.stderr[-2000:]
    line = _one_line(r.stderr)
    assert f"UDP port {port} on 127.0.0.1 is in use by process {os.getpid()}" in line, line
    assert not (tmp_path / "log").exists()


# ``fly`` run in a fresh interpreter that records, at each socket bind (an audit hook: the bind
# itself, not a patched function), whether numpy had been imported by then, and what was
# imported when ``main`` returned
_CLAIM_PROBE = """
import json, sys
binds = []
def _hook(event, args):
    if event == "socket.bind" and isinstance(args[1], tuple):
        binds.append({"port": args[1][1], "numpy": "numpy" in sys.modules})
sys.addaudithook(_hook)
from offboard_fxt.cli import main
rc = main(sys.argv[1:])
print(json.dumps({"rc": rc, "binds": binds, "numpy_at_exit": "numpy" in sys.modules}))
"""


def _probe_fly(args, timeout=60):
    r = subprocess.run([sys.executable, "-c", _CLAIM_PROBE, "fly", *args], capture_output=True,
                       text=True, timeout=timeout, env=ENV)
    return r, json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.network
@pytest.mark.parametrize("backend", ["pymavlink", "mavsdk"])
def test_fly_claims_its_port_before_it_loads_numpy(tmp_path, backend):
    """GIVEN a UDP port another process holds
    WHEN ``fly`` is started on it with every option it takes that is bounded by a file's range
    THEN it is refused at the bind of that port (exit 2, the holder named) and numpy was not
    imported by then, nor at the exit: the refusal costs the interpreter's start-up, not the
    mission's and the link's imports (~0.3 s before, and up to 1.1 s with a flight on the cores).
    The control case below shows the probe sees numpy once ``fly`` goes past the claim."""
    holder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    holder.bind(("127.0.0.1", 0))
    port = holder.getsockname()[1]
    try:
        r, seen = _probe_fly([f"udpin://127.0.0.1:{port}", "--mission", str(MISSIONS / "hop.yaml"),
                              "--backend", backend, "--rate", "30", "--hover-thrust", "0.6",
                              "--rate-feedforward", "--foxglove", "8765", "--log", str(tmp_path / "log"),
                              "--quiet"])
    finally:
        holder.close()
    assert seen["rc"] == 2, r.stderr[-2000:]
    line = _one_line(r.stderr)
    assert f"UDP port {port} on 127.0.0.1 is in use by process {os.getpid()}" in line, line
    claims = [b for b in seen["binds"] if b["port"] == port]
    assert claims and not claims[0]["numpy"], seen
    assert not seen["numpy_at_exit"], seen
    assert not (tmp_path / "log").exists()


@pytest.mark.network
def test_fly_loads_numpy_only_after_its_port_is_claimed(tmp_path):
    """GIVEN a free UDP port and a mission the loader refuses (an unknown field)
    WHEN ``fly`` is started on it through the same probe
    THEN the port is bound with numpy not yet imported, the mission is then loaded (numpy
    imported) and refused (exit 2, one line naming the file): a bad mission is still reported,
    after the claim."""
    bad = tmp_path / "bad.yaml"
    bad.write_text((MISSIONS / "hop.yaml").read_text().replace("name: hop", "name: hop\nbogus_field: 1"))
    port = free_port()
    r, seen = _probe_fly([f"udpin://127.0.0.1:{port}", "--mission", str(bad),
                          "--log", str(tmp_path / "log"), "--quiet"])
    assert seen["rc"] == 2, r.stderr[-2000:]
    line = _one_line(r.stderr)
    assert "bad.yaml" in line and "bogus_field" in line, line
    claims = [b for b in seen["binds"] if b["port"] == port]
    assert claims and not claims[0]["numpy"], seen
    assert seen["numpy_at_exit"], seen


@pytest.mark.network
def test_fly_listening_on_tcp_where_another_program_listens_is_refused_naming_it(tmp_path):
    # GIVEN a TCP port another process listens on
    lsock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    lsock.bind(("127.0.0.1", 0))
    lsock.listen(1)
    port = lsock.getsockname()[1]
    try:
        r = _run(["fly", f"tcpin://127.0.0.1:{port}", "--mission", str(MISSIONS / "hop.yaml"),
                  "--log", str(tmp_path / "log"), "--quiet"], timeout=30)
    finally:
        lsock.close()
    # THEN one line, exit 2, naming the listener
    assert r.returncode == 2, r.stderr[-2000:]
    line = _one_line(r.stderr)
    assert f"TCP port {port} on 127.0.0.1 is in use by process {os.getpid()}" in line, line


@pytest.mark.network
def test_a_second_plant_on_a_port_a_plant_holds_exits_2_naming_the_first(tmp_path):
    """GIVEN a running sitl-plant on UDP port P
    WHEN a second plant is started on P
    THEN it exits 2 with one line naming the first plant's process (before: it started silently
    and the two plants shared the port)."""
    plant_port, remote = free_port(), free_port()
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{remote}", ["--quiet"], log_file=tmp_path / "p1.log") as p1:
        r = subprocess.run([sys.executable, "-m", "sitl_plant.cli", "--port", str(plant_port),
                            "--remote-port", str(remote), "--quiet", "--duration", "5"],
                           capture_output=True, text=True, timeout=60, env=ENV)
        assert p1.exited_early() is None
    assert r.returncode == 2, r.stderr[-2000:]
    line = _one_line(r.stderr)
    assert f"UDP port {plant_port} on 127.0.0.1 is in use by process {p1.proc.pid} (" in line, line
    assert "sitl_plant.cli" in line or "sitl-plant" in line


@pytest.mark.network
@pytest.mark.timeout(180)
def test_a_second_fly_on_a_live_flights_url_is_refused_and_the_first_flight_goes_on(tmp_path):
    """GIVEN ``fly`` flying the short helix on a plant (the issue's reproduction, at x2)
    WHEN a second ``fly`` is started on the same URL while the first tracks
    THEN the second is refused before it opens the link (exit 2, one line naming the first's
    process, no run folder), and the first flight completes and lands (exit 0, result OK). Before:
    the second bound the port beside the first and took part of the telemetry, and the first
    lost its link in the air (or the second waited 15 s for a heartbeat and failed, exit 3)."""
    plant_port, port = free_port(), free_port()
    url = f"udpin://127.0.0.1:{port}"
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", ["--speed", "2", "--quiet"],
                      log_file=tmp_path / "plant.log"):
        first = subprocess.Popen([*CLI, "fly", url, "--mission", str(MISSIONS / "short_helix.yaml"),
                                  "--log", str(tmp_path / "f1"), "--quiet"],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
        try:
            wait_for_phase(tmp_path / "f1" / "flight.csv", "tracking", 90, first)
            t0 = time.monotonic()
            second = _run(["fly", url, "--mission", str(MISSIONS / "short_helix.yaml"),
                           "--log", str(tmp_path / "f2"), "--quiet"], timeout=30)
            second_s = time.monotonic() - t0
            out, err = first.communicate(timeout=120)
        finally:
            if first.poll() is None:
                first.kill()
    assert second.returncode == 2, second.stderr[-2000:]
    line = _one_line(second.stderr)
    assert f"UDP port {port} on 127.0.0.1 is in use by process {first.pid} (" in line, line
    assert not (tmp_path / "f2").exists()
    # the refusal comes before the mission loads; far from the 15 s connect timeout of the old
    # behaviour even on a loaded machine (the bound is the process start-up, measured ~0.5-1 s)
    assert second_s < 8.0, second_s
    assert first.returncode == 0, err[-2000:]
    summary = json.loads((tmp_path / "f1" / "summary.json").read_text())
    assert summary["ok"] and summary["final_phase"] == "done"
    _, cols = read_log(tmp_path / "f1")
    assert set(cols["phase"]) >= {"takeoff", "tracking", "landing"}


@pytest.fixture
def pty_device():
    """A pseudo-terminal's device path (what a USB serial autopilot is to the runtime)."""
    import pty

    master, slave = pty.openpty()
    try:
        yield os.ttyname(slave)
    finally:
        os.close(master)
        os.close(slave)


def test_a_serial_device_is_taken_alone_and_left_as_its_holder_set_it(pty_device):
    """GIVEN a serial device opened by the runtime's serial link at 57600 baud
    WHEN it is opened a second time (at another baud rate)
    THEN the second is refused naming the holder, before it changes the device's settings (the
    speed stays 57600); closed, the device is free again. Before: both opened it and read it,
    each taking part of the vehicle's bytes."""
    import termios

    from offboard_fxt.link.pymavlink_link import TermiosSerial
    from offboard_fxt.ports import device_holder

    first = TermiosSerial(pty_device, 57600)
    try:
        with pytest.raises(PortInUse) as exc:
            TermiosSerial(pty_device, 115200)
        assert f"serial device {pty_device} is in use by this process" in str(exc.value)
        assert device_holder(pty_device).startswith("this process")
        assert termios.tcgetattr(first.fd)[4] == termios.B57600
    finally:
        first.close()
    assert device_holder(pty_device) is None
    TermiosSerial(pty_device, 115200).close()


def test_fly_on_a_serial_device_another_fly_holds_is_refused_naming_it(tmp_path, pty_device):
    """GIVEN a process holding a serial device through the runtime's serial link
    WHEN ``fly`` is started on that device
    THEN one line, exit 2, naming the holding process, no run folder, and no wait for a heartbeat
    (before: it opened the device beside the first and waited 15 s for a heartbeat, exit 3)."""
    code = ("import sys, time; from offboard_fxt.link.pymavlink_link import TermiosSerial; "
            "s = TermiosSerial(sys.argv[1], 57600); print('open', flush=True); time.sleep(60)")
    holder = subprocess.Popen([sys.executable, "-c", code, pty_device], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "open"
        r = _run(["fly", f"serial://{pty_device}:57600", "--mission", str(MISSIONS / "hop.yaml"),
                  "--log", str(tmp_path / "log"), "--quiet"], timeout=30)
    finally:
        holder.kill()
        holder.wait(5)
    assert r.returncode == 2, r.stderr[-2000:]
    line = _one_line(r.stderr)
    assert f"serial device {pty_device} is in use by process {holder.pid} (" in line, line
    assert not (tmp_path / "log").exists()
