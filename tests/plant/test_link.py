"""The plant over real loopback sockets with pymavlink as the client (subprocess plant)."""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time

import pytest
from pymavlink import mavutil

from sitl_plant.params import float_bits_of_int

from .conftest import free_tcp_port, free_udp_port

pytestmark = pytest.mark.network

RATES_HZ = {
    "HEARTBEAT": 1.0, "ATTITUDE": 100.0, "ATTITUDE_QUATERNION": 50.0, "LOCAL_POSITION_NED": 30.0,
    "ODOMETRY": 30.0, "GLOBAL_POSITION_INT": 50.0, "SYS_STATUS": 5.0, "EXTENDED_SYS_STATE": 5.0,
    "ALTITUDE": 10.0, "BATTERY_STATUS": 0.5, "HOME_POSITION": 0.5, "TIMESYNC": 10.0,
}


def measure_rates(plant, wall_s: float):
    """Per-type rates in plant time and the achieved speed.

    Arrival times (wall) are converted to plant time with the speed the plant actually achieved
    over the window, measured from ATTITUDE ``time_boot_ms``; rate = (N - 1) / span, so there is
    no window-edge quantisation even for 0.5 Hz messages.
    """
    arrivals: dict[str, list[float]] = {}
    att = []  # (plant_s, wall_s)
    end = time.monotonic() + wall_s
    while time.monotonic() < end:
        m = plant.conn.recv_match(blocking=True, timeout=0.1)
        if m is None:
            continue
        w = time.monotonic()
        typ = m.get_type()
        if typ == "ATTITUDE":
            att.append((m.time_boot_ms / 1000.0, w))
        arrivals.setdefault(typ, []).append(w)
    achieved = (att[-1][0] - att[0][0]) / (att[-1][1] - att[0][1])
    rates = {k: (len(v) - 1) / ((v[-1] - v[0]) * achieved) for k, v in arrivals.items() if len(v) >= 3}
    return rates, achieved


@pytest.mark.parametrize(("speed", "wall_s"), [(1.0, 4.6), (5.0, 1.9)])
def test_stream_rates_are_px4_onboard_defaults_within_5_percent(plant_factory, speed, wall_s):
    # GIVEN a plant at --speed (home set at boot so HOME_POSITION streams from the start)
    plant = plant_factory(speed=speed)
    plant.wait_heartbeat()
    # WHEN the streams are measured over >= 4.6 s of plant time (>= 3 BATTERY/HOME messages)
    rates, achieved = measure_rates(plant, wall_s)
    # THEN every rate of the table is within 5 % in plant time, and plant time runs at
    # the requested speed (5 %: scheduling on a shared 2-core machine)
    bad = {k: round(rates.get(k, 0.0), 2) for k, hz in RATES_HZ.items()
           if not (abs(rates.get(k, 0.0) - hz) <= 0.05 * hz)}
    assert not bad, f"rates off by more than 5 %: {bad} (all: {rates})"
    assert achieved == pytest.approx(speed, rel=0.05)


def test_heartbeat_carries_px4_identity_and_mode_encoding(plant_factory):
    plant = plant_factory()
    hb = plant.wait_heartbeat()
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb.autopilot == 12 and hb.type == 2 and hb.mavlink_version == 3
    assert hb.custom_mode == 3 << 16  # POSCTL
    assert hb.base_mode & 1 and not hb.base_mode & 128
    # WHEN switching to Hold THEN custom_mode = (3 << 24) | (4 << 16)
    plant.command(176, 1, 4, 3)
    assert [a.result for a in plant.acks(176, 2)] == [0, 0]
    hb = plant.recv("HEARTBEAT", 2.0, lambda m: m.custom_mode != 3 << 16)
    assert hb.custom_mode == 50593792


def test_offboard_gating_and_failsafe_over_the_wire(plant_factory):
    # GIVEN a plant that becomes ready 2 s (plant) after boot, at speed 4
    plant = plant_factory(speed=4.0, ready_after=2.0)
    plant.wait_heartbeat()
    st = plant.recv("SYS_STATUS", 1.0)
    assert not st.onboard_control_sensors_health & 0x10000000  # PREARM_CHECK not yet
    # WHEN arming before ready THEN TEMPORARILY_REJECTED
    plant.command(400, 1)
    assert plant.acks(400)[0].result == 1
    plant.recv("SYS_STATUS", 2.0, lambda m: m.onboard_control_sensors_health & 0x10000000)
    # WHEN OFFBOARD disarmed without stream THEN two ACKs, both ACCEPTED
    plant.command(176, 1, 6, 0)
    assert [a.result for a in plant.acks(176, 2)] == [0, 0]
    # WHEN arming in OFFBOARD without stream THEN TEMPORARILY_REJECTED
    plant.command(400, 1)
    assert plant.acks(400)[0].result == 1

    def stream(wall_s, thrust):
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            plant.conn.mav.set_attitude_target_send(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, thrust)
            time.sleep(0.02)

    # WHEN streaming, then arming THEN ACCEPTED and it climbs with thrust 0.75 (at x4 the plant's
    # COM_OF_LOSS_T of 1 s is 0.25 s of wall time: a stall of this process that long is, to the
    # plant, a real offboard loss; the speed keeps the test short, hence its rerun)
    stream(0.1, 0.0)
    plant.command(400, 1)
    assert plant.acks(400)[0].result == 0
    stream(0.6, 0.75)
    plant.drain()
    lp = plant.recv("LOCAL_POSITION_NED", 1.0)
    assert lp.z < -0.5 and lp.vz < -0.5
    # WHEN the stream stops THEN the HEARTBEAT shows POSCTL (failsafe) within COM_OF_LOSS_T + 1 s
    t0 = time.monotonic()
    hb = plant.recv("HEARTBEAT", 3.0, lambda m: m.custom_mode == 3 << 16)
    assert hb is not None and (time.monotonic() - t0) * plant.speed <= 2.2
    assert hb.system_status == 5  # CRITICAL: failsafe active
    # AND armed in POSCTL without stream, OFFBOARD is refused (second ACK)
    plant.command(176, 129, 6, 0)
    assert [a.result for a in plant.acks(176, 2)] == [0, 1]


def test_commands_other_sysid_ignored_unknown_unsupported_bad_param_denied(plant_factory):
    plant = plant_factory()
    plant.wait_heartbeat()
    plant.command(400, 1, target_system=7)
    assert plant.acks(400, timeout=0.5) == []
    plant.command(31337)
    assert plant.acks(31337)[0].result == 3  # UNSUPPORTED
    plant.command(400, 3)
    assert plant.acks(400)[0].result == 2  # DENIED: param1 must be 0 or 1


def test_set_message_interval_and_request_message(plant_factory):
    plant = plant_factory()
    plant.wait_heartbeat()
    # REQUEST_MESSAGE(AUTOPILOT_VERSION): ACK then PX4 capability bits 0xE8FF
    plant.command(512, 148)
    assert plant.acks(512)[0].result == 0
    av = plant.recv("AUTOPILOT_VERSION", 1.0)
    assert av.capabilities == 59647
    # HEARTBEAT interval cannot be changed (PX4 v1.16: FAILED)
    plant.command(511, 0, 500000)
    assert plant.acks(511)[0].result == 4
    # LOCAL_POSITION_NED to 10 Hz
    plant.command(511, 32, 100000)
    assert plant.acks(511)[0].result == 0
    plant.recv("LOCAL_POSITION_NED", 1.0)
    ts = [plant.recv("LOCAL_POSITION_NED", 1.0).time_boot_ms for _ in range(11)]
    assert (ts[-1] - ts[0]) / 10 == pytest.approx(100.0, abs=2.0)  # ms, 1 ms physics grid
    # (11 consecutive messages: a stall of this process beyond ~0.2 s at x5 fills the socket's
    # receive buffer, 256 datagrams here, and the kernel drops one, which this spacing would show)
    # disable it
    plant.command(511, 32, -1)
    assert plant.acks(511)[0].result == 0
    plant.drain()
    assert plant.recv("LOCAL_POSITION_NED", 0.5) is None


def test_params_use_px4_bytewise_encoding(plant_factory):
    plant = plant_factory()
    plant.wait_heartbeat()
    plant.conn.mav.param_request_read_send(1, 1, b"MAV_SYS_ID", -1)
    pv = plant.recv("PARAM_VALUE", 1.0, lambda m: m.param_id == "MAV_SYS_ID")
    assert pv.param_type == 6 and pv.param_value == pytest.approx(float_bits_of_int(1), abs=0, rel=0)
    plant.conn.mav.param_set_send(1, 1, b"COM_OF_LOSS_T", 2.5, 9)
    pv = plant.recv("PARAM_VALUE", 1.0, lambda m: m.param_id == "COM_OF_LOSS_T")
    assert pv.param_value == 2.5
    plant.conn.mav.param_request_list_send(1, 1)
    first = plant.recv("PARAM_VALUE", 1.0)
    n = first.param_count
    seen = {first.param_index: first.param_id}
    while len(seen) < n:
        m = plant.recv("PARAM_VALUE", 1.0)
        assert m is not None
        seen[m.param_index] = m.param_id
    assert sorted(seen) == list(range(n))
    assert {"MPC_THR_HOVER", "COM_OF_LOSS_T", "MC_ROLL_P", "COM_DISARM_LAND"} <= set(seen.values())
    plant.conn.mav.param_request_read_send(1, 1, b"MPC_THR_HOVER", -1)
    assert plant.recv("PARAM_VALUE", 1.0, lambda m: m.param_id == "MPC_THR_HOVER").param_value == pytest.approx(0.6)


def test_ping_and_timesync_are_answered(plant_factory):
    plant = plant_factory()
    plant.wait_heartbeat()
    plant.conn.mav.ping_send(123456, 7, 0, 0)
    pong = plant.recv("PING", 1.0, lambda m: m.seq == 7 and m.target_system == 255)
    assert pong.time_usec == 123456 and pong.target_component == 190
    plant.conn.mav.timesync_send(0, 987654321)
    ts = plant.recv("TIMESYNC", 1.0, lambda m: m.ts1 == 987654321)
    assert ts.tc1 > 0


def _ping_rtts(plant, n: int) -> list[float]:
    out = []
    for i in range(n):
        t0 = time.perf_counter()
        plant.conn.mav.ping_send(i, i % 256, 0, 0)
        m = plant.recv("PING", 1.0, lambda m, i=i: m.seq == i % 256 and m.target_system == 255)
        if m is not None:
            out.append(time.perf_counter() - t0)
    return out


def test_round_trip_time_grows_by_twice_the_latency(plant_factory):
    # GIVEN two plants at speed 1, one with 20 ms one-way latency (plant time = wall time here)
    base = plant_factory(speed=1.0)
    slow = plant_factory("--latency-ms", "20", speed=1.0)
    base.wait_heartbeat()
    slow.wait_heartbeat()
    rtt0 = statistics.median(_ping_rtts(base, 25))
    rtt1 = statistics.median(_ping_rtts(slow, 25))
    # THEN the median RTT grows by 40 ms; tolerance +-3 ms: packets are released on the 1 ms
    # physics grid (up to +1 ms per direction) plus scheduler noise
    assert rtt1 - rtt0 == pytest.approx(0.040, abs=0.003), (rtt0, rtt1)


def test_jitter_spreads_the_delay_within_its_bound(plant_factory):
    plant = plant_factory("--latency-ms", "10", "--jitter-ms", "20", speed=1.0)
    plant.wait_heartbeat()
    rtts = _ping_rtts(plant, 40)
    # two directions of 10 + U(0, 20) ms: RTT in [20, 60] ms. The minimum is a hard bound (delays
    # only add); the top is checked on the 90th percentile (+2 ms release grid) because the
    # client's own scheduling on a busy machine can add to single samples.
    rtts.sort()
    assert rtts[0] >= 0.020
    assert rtts[int(0.9 * len(rtts))] <= 0.062
    assert statistics.pstdev(rtts) > 0.004  # the uniform sum has std 8 ms; none would be ~0


def _attitude_boot_times_ms(plant, wall_s: float) -> list[int]:
    """``time_boot_ms`` of every ATTITUDE received over ``wall_s`` of wall time."""
    ts = []
    end = time.monotonic() + wall_s
    while time.monotonic() < end:
        m = plant.recv("ATTITUDE", 0.5)
        if m is not None:
            ts.append(m.time_boot_ms)
    return ts


def test_loss_rate_matches_the_setting(plant_factory):
    # GIVEN 20 % loss in each direction at speed 5
    plant = plant_factory("--loss", "0.2", "--seed", "3", speed=5.0)
    plant.wait_heartbeat()
    # WHEN counting ATTITUDE (100 Hz plant) over ~10 s of plant time
    ts = _attitude_boot_times_ms(plant, 2.0)
    expected = (ts[-1] - ts[0]) / 10.0 + 1
    received = len(ts) / expected
    # THEN 80 % arrive; 3 sigma of a binomial with n ~ 1000 is 3.8 % (a stall of this process
    # beyond ~0.2 s at x5 overflows the 256-datagram receive buffer: kernel loss on top of the plant's)
    assert received == pytest.approx(0.8, abs=0.04)


def test_outage_blacks_out_the_link(plant_factory):
    plant = plant_factory("--outage", "2:3", speed=5.0)
    plant.wait_heartbeat()
    ts = _attitude_boot_times_ms(plant, 2.0)
    gaps = [b - a for a, b in zip(ts, ts[1:], strict=False)]
    # the largest gap is the 3 s blackout (+ one 10 ms period); a client stall beyond ~0.2 s at x5
    # would add one (kernel drops on a full receive buffer)
    assert max(gaps) == pytest.approx(3010, abs=15)
    assert sorted(gaps)[-2] <= 20


def test_tcpin_link(plant_factory):
    port = free_tcp_port()
    plant_factory(f"--mavlink=tcpin:127.0.0.1:{port}", client=False)
    conn = None
    for _ in range(50):
        try:
            conn = mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=255, retries=0)
            break
        except OSError:
            time.sleep(0.1)
    assert conn is not None
    try:
        assert conn.wait_heartbeat(timeout=20) is not None
        assert conn.recv_match(type="ATTITUDE", blocking=True, timeout=20) is not None  # booted
        conn.mav.command_long_send(1, 1, 176, 0, 1, 4, 3, 0, 0, 0, 0)
        ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=2)
        assert ack is not None and ack.command == 176
    finally:
        conn.close()


def test_udpout_link(plant_factory):
    port = free_udp_port()
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
    try:
        plant_factory(f"--mavlink=udpout:127.0.0.1:{port}", client=False)
        assert conn.wait_heartbeat(timeout=20) is not None
    finally:
        conn.close()


def test_serial_link_over_a_pseudo_terminal(plant_factory):
    from pymavlink.dialects.v20 import common as mav2

    master, slave = os.openpty()
    try:
        plant_factory(f"--mavlink={os.ttyname(slave)}:921600", client=False)
        parser = mav2.MAVLink(None)
        os.set_blocking(master, False)
        hb = None
        end = time.monotonic() + 20
        while hb is None and time.monotonic() < end:
            try:
                data = os.read(master, 4096)
            except BlockingIOError:
                time.sleep(0.02)
                continue
            for m in parser.parse_buffer(data) or []:
                if m.get_type() == "HEARTBEAT":
                    hb = m
        assert hb is not None and hb.autopilot == 12
    finally:
        os.close(master)
        os.close(slave)


def test_signing_drops_unsigned_commands_and_accepts_signed_ones(plant_factory, tmp_path):
    key = bytes(range(32))
    kf = tmp_path / "key.bin"
    kf.write_bytes(key)
    kf.chmod(0o600)  # a key readable by others is refused
    plant = plant_factory("--signing-key", str(kf))
    plant.wait_heartbeat()
    # unsigned COMMAND_LONG: dropped, no ACK
    plant.command(176, 1, 4, 3)
    assert plant.acks(176, timeout=0.6) == []
    # wrongly signed: dropped
    plant.conn.setup_signing(bytes(32), sign_outgoing=True)
    plant.command(176, 1, 4, 3)
    assert plant.acks(176, timeout=0.6) == []
    # correctly signed: answered, and the answer is signed
    plant.conn.setup_signing(key, sign_outgoing=True)
    plant.command(176, 1, 4, 3)
    acks = plant.acks(176, 2)
    assert [a.result for a in acks] == [0, 0]
    assert acks[0]._signed


def test_truth_log_survives_a_kill(plant_factory, tmp_path):
    plant = plant_factory("--log", str(tmp_path), speed=5.0)
    plant.wait_heartbeat()
    for _ in range(20):
        plant.conn.mav.set_attitude_target_send(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.3)
        time.sleep(0.01)
    time.sleep(0.3)  # the plant's time to read and log them: a stall of the plant beyond it loses rows
    plant.proc.kill()
    plant.proc.wait()
    truth = (tmp_path / "truth.csv").read_text().splitlines()
    sps = (tmp_path / "setpoints.csv").read_text().splitlines()
    assert truth[0].startswith("t_s,x_ned_m")
    assert len(truth) > 100 and all(len(r.split(",")) == len(truth[0].split(",")) for r in truth[1:])
    assert len(sps) - 1 >= 18  # a few may still be in flight when killed
    assert sps[1].split(",")[1] == "SET_ATTITUDE_TARGET"


def test_z_offset_shifts_the_reported_local_z_only(plant_factory, tmp_path):
    # GIVEN --z-offset 0.4 (PX4's local z at rest is not 0) WHEN at rest THEN LOCAL_POSITION_NED
    # and ODOMETRY say z = 0.4, ALTITUDE local -0.4, while the truth log keeps z = 0
    plant = plant_factory("--z-offset", "0.4", "--log", str(tmp_path))
    plant.wait_heartbeat()
    assert plant.recv("LOCAL_POSITION_NED", 1.0).z == pytest.approx(0.4, abs=1e-6)
    assert plant.recv("ODOMETRY", 1.0).z == pytest.approx(0.4, abs=1e-6)
    alt = plant.recv("ALTITUDE", 1.0)
    assert alt.altitude_local == pytest.approx(-0.4, abs=1e-6) and alt.altitude_relative == 0.0
    plant.close()
    row = (tmp_path / "truth.csv").read_text().splitlines()[-1].split(",")
    assert float(row[3]) == 0.0


def test_ardupilot_dialect_heartbeat_and_modes(plant_factory):
    plant = plant_factory("--autopilot", "ardupilot")
    hb = plant.wait_heartbeat()
    assert hb.autopilot == 3 and hb.custom_mode == 0  # STABILIZE
    plant.command(176, 1, 20)
    acks = plant.acks(176, 2, timeout=1.0)
    assert [a.result for a in acks] == [0]  # one ACK, not PX4's two
    hb = plant.recv("HEARTBEAT", 2.0, lambda m: m.custom_mode == 20)
    assert hb is not None


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--speed", "-1"], "--speed"),
        (["--airframe", "/nonexistent/x.yaml"], "x.yaml"),
        (["--mavlink", "bogus:1"], "bogus"),
        (["--disturbance", "wind:1"], "wind"),
        (["--loss", "1.5"], "--loss"),
        (["--outage", "3"], "--outage"),
        (["--z-offset", "nan"], "--z-offset"),
    ],
)
def test_bad_flag_or_file_is_one_line_and_exit_2(args, needle):
    r = subprocess.run([sys.executable, "-m", "sitl_plant.cli", *args], capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in r.stderr
