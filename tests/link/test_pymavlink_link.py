"""pymavlink backend over real loopback UDP against a scripted pymavlink peer."""

import threading
import time

import numpy as np
import pytest

from offboard_fxt.errors import FlightError
from offboard_fxt.link.dialects import px4_custom_mode
from offboard_fxt.link.pymavlink_link import PymavlinkLink, load_signing_key
from offboard_fxt.link.setpoint import idle_setpoint

from .peer import Peer

pytestmark = pytest.mark.network


class Streamer:
    """Sends heartbeats and state at ~50 Hz from the peer until stopped."""

    def __init__(self, peer, autopilot=12, mav=None):
        self.peer, self.autopilot, self.mav = peer, autopilot, mav or peer.mav
        self.stop = threading.Event()
        self.t = threading.Thread(target=self.run, daemon=True)
        self.t.start()

    def run(self):
        k = 0
        while not self.stop.is_set():
            if k % 25 == 0:
                self.mav.heartbeat_send(2, self.autopilot, 29, px4_custom_mode(4, 3), 3)
            self.mav.attitude_quaternion_send(k * 20, 1, 0, 0, 0, 0, 0, 0)
            self.mav.local_position_ned_send(k * 20 + 1, 0.5, 0.25, -1.0, 0, 0, 0)
            k += 1
            time.sleep(0.02)

    def close(self):
        self.stop.set()
        self.t.join(1)


@pytest.fixture
def peer():
    p = Peer()
    yield p
    p.close()


def _link(peer, **kw):
    return PymavlinkLink(f"udpout://127.0.0.1:{peer.port}", **kw)


def test_locks_on_first_autopilot_heartbeat_and_ignores_gcs_and_other_systems(peer):
    # GIVEN a GCS heartbeat (sysid 7) and a vehicle heartbeat (sysid 3) on the same socket
    link = _link(peer)
    gcs = peer.as_other(7, 190)
    other = peer.as_other(9, 1)

    def talk():
        while peer.remote is None:
            time.sleep(0.005)
        for _ in range(30):
            gcs.heartbeat_send(6, 8, 0, 0, 4)
            peer.as_other(3, 1).heartbeat_send(2, 12, 29, 0, 3)
            time.sleep(0.02)
        for k in range(30):
            other.local_position_ned_send(k, 9, 9, 9, 0, 0, 0)
            time.sleep(0.005)

    th = threading.Thread(target=talk, daemon=True)
    th.start()
    # WHEN connecting
    link.connect(5.0)
    # THEN the target is the vehicle (3/1, PX4), not the GCS
    assert (link.target_system, link.target_component, link.dialect.name) == (3, 1, "px4")
    th.join(3)
    t_end = time.monotonic() + 0.5
    while time.monotonic() < t_end:
        link.poll(0.01)
    # AND messages from system 9 were counted and ignored
    assert link.stats.foreign_messages > 0 and link.telemetry.latest is None
    link.close()


def test_connect_without_heartbeat_times_out_with_clear_error(peer):
    # GIVEN a silent peer / WHEN connecting with a 0.3 s timeout / THEN a FlightError names the URL
    link = _link(peer)
    with pytest.raises(FlightError, match="no autopilot heartbeat"):
        link.connect(0.3)
    link.close()


def test_setpoints_go_out_as_mavlink2_attitude_targets_to_the_target(peer):
    # GIVEN a connected link
    s = Streamer(peer)
    link = _link(peer)
    link.connect(5.0)
    # WHEN a setpoint is sent
    link.send_setpoint(idle_setpoint(0.0, 0.3))
    got = peer.wait_for("SET_ATTITUDE_TARGET")
    s.close()
    # THEN the peer received a MAVLink 2 frame addressed to 1/1 with mask 7 and the thrust
    m = got[-1]
    assert m.get_msgbuf()[0] == 0xFD
    assert (m.target_system, m.target_component, m.type_mask) == (1, 1, 7)
    assert m.thrust == pytest.approx(0.3)
    link.close()


def test_px4_set_mode_waits_for_the_second_ack(peer):
    # GIVEN a peer that answers DO_SET_MODE like PX4 v1.16: ACCEPTED, then the real result DENIED
    def on_msg(p, m):
        if m.get_type() == "COMMAND_LONG" and m.command == 176:
            p.mav.command_ack_send(176, 0)
            time.sleep(0.01)
            p.mav.command_ack_send(176, 1)

    peer.on_message = on_msg
    s = Streamer(peer)
    link = _link(peer)
    link.connect(5.0)
    # WHEN OFFBOARD is requested and the link polled
    h = link.set_mode(link.dialect.offboard)
    t_end = time.monotonic() + 1.5
    while not h.done and time.monotonic() < t_end:
        link.poll(0.01)
    s.close()
    # THEN the final result is the second ACK (TEMPORARILY_REJECTED), not the first ACCEPTED
    assert h.done and h.acks == [0, 1] and h.result == 1 and not h.accepted
    link.close()


def test_unanswered_command_is_retried_then_times_out(peer):
    # GIVEN a peer that never ACKs
    s = Streamer(peer)
    link = _link(peer)
    link.connect(5.0)
    # WHEN arming / THEN after 4 tries 0.5 s apart the handle reports TIMEOUT (MAVSDK's policy)
    h = link.arm(True)
    t0 = time.monotonic()
    while not h.done and time.monotonic() - t0 < 4.0:
        link.poll(0.01)
    s.close()
    assert h.done and h.result == -1 and h.tries == 4
    assert len(peer.of_type("COMMAND_LONG")) == 4
    # the 4th try goes out 1.5 s after the first; poll granularity adds at most ~20 ms (the 0.3 s
    # above it is what a scheduling stall of this process can exceed: hence its rerun)
    assert 1.9 < time.monotonic() - t0 < 2.3
    link.close()


def test_ardupilot_prepare_sets_guid_options_bit3(peer):
    # GIVEN an ArduPilot peer whose GUID_OPTIONS is 0
    params = {"GUID_OPTIONS": 0.0}

    def on_msg(p, m):
        t = m.get_type()
        if t == "PARAM_REQUEST_READ":
            p.mav.param_value_send(b"GUID_OPTIONS", params["GUID_OPTIONS"], 6, 1, 0)
        elif t == "PARAM_SET":
            params["GUID_OPTIONS"] = m.param_value
            p.mav.param_value_send(b"GUID_OPTIONS", m.param_value, 6, 1, 0)
        elif t == "COMMAND_LONG":
            p.mav.command_ack_send(m.command, 0)

    peer.on_message = on_msg
    s = Streamer(peer, autopilot=3)
    link = _link(peer)
    link.connect(5.0)
    assert link.dialect.name == "ardupilot"
    # WHEN preparing / THEN bit 3 (value 8) is set so thrust means thrust
    link.prepare(3.0)
    s.close()
    assert params["GUID_OPTIONS"] == 8.0 and link.guid_options == 8
    # AND the streams ArduPilot needs were requested by SET_MESSAGE_INTERVAL
    assert {m.param1 for m in peer.of_type("COMMAND_LONG") if m.command == 511} >= {31.0, 32.0}
    link.close()


def test_signed_link_signs_outgoing_and_drops_unsigned_input(peer, tmp_path):
    # GIVEN a 32-byte key file and a peer that signs with the same key
    key = bytes(range(32))
    (tmp_path / "k").write_bytes(key)
    (tmp_path / "k").chmod(0o600)  # a key readable by others is refused
    assert load_signing_key(str(tmp_path / "k")) == key
    peer.mav.signing.secret_key = key
    peer.mav.signing.sign_outgoing = True
    peer.mav.signing.link_id = 1
    peer.mav.signing.timestamp = int(time.time() * 1e5)
    peer.rx.signing.secret_key = key
    s = Streamer(peer)
    link = _link(peer, signing_key=key)
    link.connect(5.0)
    link.send_setpoint(idle_setpoint(0.0))
    got = peer.wait_for("SET_ATTITUDE_TARGET")
    # THEN our frames carry a valid signature
    assert got and got[-1]._signed
    # AND the peer's signed telemetry is accepted: more than 5 of its 50 Hz samples counted (waited
    # for, not a fixed window: a scheduling stall must not read as a rejection; rejected, it stays 0)

    def n_local():
        rc = link.telemetry.rates.get("LOCAL_POSITION_NED")
        return 0 if rc is None else rc.count

    t_end = time.monotonic() + 3.0
    while n_local() <= 5 and time.monotonic() < t_end:
        link.poll(0.01)
    assert n_local() > 5
    # WHEN the peer stops signing, THEN its messages no longer reach the telemetry
    s.close()
    while link.poll(0.05):  # drain what it sent signed (a poll stops at each state message)
        pass
    n_before = link.telemetry.rates["LOCAL_POSITION_NED"].count
    unsigned = peer.as_other(1, 1)
    for k in range(20):
        unsigned.local_position_ned_send(10_000 + k, 0, 0, 0, 0, 0, 0)
        link.poll(0.005)
    assert link.telemetry.rates["LOCAL_POSITION_NED"].count == n_before
    link.close()


def test_timesync_round_trip_is_measured(peer):
    # GIVEN a peer that answers TIMESYNC requests
    def on_msg(p, m):
        if m.get_type() == "TIMESYNC" and m.tc1 == 0:
            p.mav.timesync_send(int(time.monotonic_ns()), m.ts1)

    peer.on_message = on_msg
    s = Streamer(peer)
    link = _link(peer)
    link.connect(5.0)
    t_end = time.monotonic() + 2.2
    while time.monotonic() < t_end:
        link.poll(0.01)
    s.close()
    # THEN RTT samples exist and are loopback-sized (< 50 ms even on a loaded 2-core machine)
    assert link.stats.rtt_s and 0 < np.median(link.stats.rtt_s) < 0.05
    link.close()
