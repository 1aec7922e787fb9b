"""Security: MAVLink 2 signing end to end, foreign system ids, loopback binding, key files."""

import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from offboard_fxt.errors import FlightError
from offboard_fxt.link.pymavlink_link import PymavlinkLink
from offboard_fxt.runtime.plant_process import PlantProcess, free_port

from .harness import assert_safe_outcome, fly_inprocess, in_fault_window
from .plantpeer import PlantPeer, wait_ready

pytestmark = [pytest.mark.faults, pytest.mark.network, pytest.mark.timeout(120)]

KEY = bytes(range(100, 132))


@pytest.fixture
def keyfile(tmp_path):
    p = tmp_path / "signing.key"
    p.write_bytes(KEY)
    p.chmod(0o600)
    return p


def _rows_with_thrust(peer, thrust):
    return [r for r in peer.setpoints() if r["msg"] == "SET_ATTITUDE_TARGET" and abs(r["thrust"] - thrust) < 1e-4]


def test_signed_plant_drops_unsigned_wrongly_signed_and_replayed_setpoints_and_commands(tmp_path, keyfile):
    with PlantPeer(tmp_path, ["--signing-key", str(keyfile)]) as peer:
        wait_ready(peer)
        # GIVEN unsigned setpoints and an unsigned ARM
        for _ in range(5):
            peer.send_packed(peer.setpoint_msg(0.111))
        peer.send_packed(peer.arm_cmd())
        # AND the same signed with a wrong key
        peer.conn.setup_signing(bytes(32), sign_outgoing=True)
        for _ in range(5):
            peer.send_packed(peer.setpoint_msg(0.222))
        peer.send_packed(peer.arm_cmd())
        # AND one correctly signed setpoint, then the very same bytes replayed 5 times
        peer.conn.setup_signing(KEY, sign_outgoing=True)
        buf = peer.send_packed(peer.setpoint_msg(0.333))
        time.sleep(0.3)
        for _ in range(5):
            peer.conn.write(buf)
        time.sleep(0.5)
        # THEN none of the unsigned or wrongly signed ones reached the vehicle, and the replayed
        # setpoint counted once
        assert _rows_with_thrust(peer, 0.111) == []
        assert _rows_with_thrust(peer, 0.222) == []
        assert len(_rows_with_thrust(peer, 0.333)) == 1
        assert not peer.armed()
        # AND a correctly signed ARM works (so the refusals above were the signing's doing)
        peer.send_packed(peer.arm_cmd())
        time.sleep(0.3)
        assert peer.armed()
        assert peer.alive()


def test_signed_flight_end_to_end_completes(tmp_path, keyfile):
    # GIVEN plant and runtime sharing a key
    res = fly_inprocess(tmp_path, plant_args=["--signing-key", str(keyfile)],
                        link_kwargs={"signing_key": KEY}, during=lambda ctx: None)
    # THEN the flight completes through the (forwarding) proxy
    assert res.error is None, res.error
    assert res.summary["final_phase"] == "done"
    assert_safe_outcome(res)


def test_runtime_with_a_key_ignores_unsigned_telemetry(tmp_path):
    # GIVEN an unsigned plant and a runtime told to require signing
    port, plant_port = free_port(), free_port()
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", ["--speed", "2", "--quiet"],
                      log_file=tmp_path / "plant.out"):
        link = PymavlinkLink(f"udpin://127.0.0.1:{port}", signing_key=KEY)
        # THEN not even its heartbeat is accepted
        with pytest.raises(FlightError, match="no autopilot heartbeat"):
            link.connect(2.0)
        link.close()
        # (control: without a key the same plant is found at once)
        link = PymavlinkLink(f"udpin://127.0.0.1:{port}")
        link.connect(5.0)
        assert link.target_system == 1
        link.close()


def test_unsigned_telemetry_injected_into_a_signed_flight_is_ignored(tmp_path, keyfile):
    # GIVEN a signed flight and an attacker injecting unsigned LOCAL_POSITION_NED (1 km north,
    # the plant's own sysid/compid) for 1 s in the hover; unsigned, this trips the geofence
    # (test_data_faults.test_absurd_position_trips_the_geofence_and_lands)
    holder = {}

    def down(tap):
        if tap.msg.get_type() == "LOCAL_POSITION_NED" and in_fault_window(tap, 1.0):
            holder["n"] = holder.get("n", 0) + 1
            fake = mavlink2.MAVLink_local_position_ned_message(tap.msg.time_boot_ms + 5, 1000.0, 0, -1, 0, 0, 0)
            holder["proxy"].inject_down(fake, 1, 1)
        return None

    res = fly_inprocess(tmp_path, plant_args=["--signing-key", str(keyfile)], link_kwargs={"signing_key": KEY},
                        down=down, during=lambda ctx: holder.update(proxy=ctx["proxy"]))
    # THEN the runtime ignores every one and the flight completes
    assert holder.get("n", 0) >= 20
    assert res.error is None, res.error
    assert res.summary["final_phase"] == "done"
    assert_safe_outcome(res)


def test_another_system_on_the_link_cannot_move_the_controller(tmp_path):
    # GIVEN a second vehicle (sysid 2) on the same port during the hover: heartbeats in POSCTL,
    # absurd positions, a DENIED ACK
    holder = {}

    def down(tap):
        if in_fault_window(tap, 2.0) and tap.msg.get_type() == "LOCAL_POSITION_NED":
            p = holder["proxy"]
            p.inject_down(mavlink2.MAVLink_local_position_ned_message(tap.msg.time_boot_ms + 5, 1000.0, 0, -50, 0, 0, 9), 2, 1)
            p.inject_down(mavlink2.MAVLink_heartbeat_message(2, 12, 1, 3 << 16, 3, 3), 2, 1)
            p.inject_down(mavlink2.MAVLink_command_ack_message(176, 2, 0, 0, 255, 191), 2, 1)
            holder["n"] = holder.get("n", 0) + 1
        return None

    res = fly_inprocess(tmp_path, down=down, during=lambda ctx: holder.update(proxy=ctx["proxy"]))
    # THEN all of it is counted and ignored; the flight completes
    assert holder.get("n", 0) >= 40
    assert res.error is None, res.error
    assert res.summary["link"]["foreign_messages_ignored"] >= 3 * 40
    assert res.summary["final_phase"] == "done"
    assert_safe_outcome(res)


def test_plant_ignores_setpoints_and_commands_for_another_system(tmp_path):
    with PlantPeer(tmp_path) as peer:
        wait_ready(peer)
        # GIVEN setpoints and an ARM addressed to system 2
        for _ in range(5):
            peer.send_packed(peer.setpoint_msg(0.444, target_system=2))
        peer.send_packed(peer.arm_cmd(target_system=2))
        time.sleep(0.5)
        # THEN system 1 neither logs the setpoints nor arms
        assert _rows_with_thrust(peer, 0.444) == []
        assert not peer.armed()
        # (control: addressed to system 1 the setpoint is received)
        peer.send_packed(peer.setpoint_msg(0.445))
        time.sleep(0.3)
        assert len(_rows_with_thrust(peer, 0.445)) == 1


def _udp_bound(port: int) -> list[str]:
    out = []
    for line in open("/proc/net/udp").read().splitlines()[1:]:
        local = line.split()[1]
        ip_hex, port_hex = local.split(":")
        if int(port_hex, 16) == port:
            ip = ".".join(str(int(ip_hex[i:i + 2], 16)) for i in (6, 4, 2, 0))
            out.append(ip)
    return out


def test_plant_binds_loopback_by_default(tmp_path):
    # GIVEN sitl-plant with its default PX4-style link (only ports given)
    port, remote = free_port(), free_port()
    import subprocess
    import sys
    proc = subprocess.Popen([sys.executable, "-m", "sitl_plant.cli", "--port", str(port), "--remote-port",
                             str(remote), "--quiet", "--speed", "1"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not _udp_bound(port):
            time.sleep(0.1)
        # THEN its socket is bound to 127.0.0.1 only
        assert _udp_bound(port) == ["127.0.0.1"]
    finally:
        proc.terminate()
        proc.wait(10)


def test_runtime_binds_the_address_it_is_given(tmp_path):
    # GIVEN the runtime on udpin://127.0.0.1:PORT
    port = free_port()
    link = PymavlinkLink(f"udpin://127.0.0.1:{port}")
    try:
        # THEN it listens on loopback only
        assert _udp_bound(port) == ["127.0.0.1"]
    finally:
        link.close()


@pytest.mark.parametrize("prog", ["runtime", "plant"])
def test_signing_key_readable_by_others_is_refused(tmp_path, prog):
    # GIVEN a key file readable by everyone
    kf = tmp_path / "k"
    kf.write_bytes(KEY)
    kf.chmod(0o644)
    from offboard_fxt.errors import UserError
    from offboard_fxt.link.pymavlink_link import load_signing_key
    from sitl_plant.cli import read_signing_key

    # THEN loading it is a one-line UserError naming the file and its mode
    with pytest.raises(UserError, match="permission"):
        (load_signing_key if prog == "runtime" else read_signing_key)(str(kf))


