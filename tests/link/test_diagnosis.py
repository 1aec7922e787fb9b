"""A vehicle that is silent or does not answer is explained by what the link saw: messages
dropped for their signature, a vehicle that signs while the runtime does not, TIMESYNC requests
left unanswered (a long round trip); never just "no heartbeat" or "refused".

Against the scripted peer over real loopback UDP, and one flight against ``sitl-plant`` with a
3 s one-way latency.
"""

import time
from pathlib import Path

import pytest

from offboard_fxt.errors import FlightError
from offboard_fxt.link.pymavlink_link import UNANSWERED_TIMESYNC_S, PymavlinkLink
from offboard_fxt.mission.loader import load_mission
from offboard_fxt.runtime.config import RuntimeConfig
from offboard_fxt.runtime.flight import Flight
from offboard_fxt.runtime.plan import plan_from_mission
from offboard_fxt.runtime.plant_process import PlantProcess, free_port

from .peer import Peer
from .test_pymavlink_link import Streamer

pytestmark = pytest.mark.network

KEY_A, KEY_B = bytes(range(32)), bytes(range(1, 33))
HOP = Path(__file__).parents[1] / "runtime" / "missions" / "hop.yaml"


def _signing_peer(key: bytes) -> Peer:
    p = Peer()
    p.mav.signing.secret_key = key
    p.mav.signing.sign_outgoing = True
    p.mav.signing.link_id = 1
    p.mav.signing.timestamp = int(time.time() * 1e5)
    return p


def test_a_vehicle_signing_with_another_key_is_named_as_the_cause():
    # GIVEN a vehicle that signs with key A and a runtime holding key B
    peer = _signing_peer(KEY_A)
    streamer = Streamer(peer)
    link = PymavlinkLink(f"udpout://127.0.0.1:{peer.port}", signing_key=KEY_B)
    try:
        # WHEN it waits for a heartbeat THEN none is taken, and the error says why
        with pytest.raises(FlightError) as exc:
            link.connect(timeout_s=1.5)
    finally:
        streamer.close()
        link.close()
        peer.close()
    msg = str(exc.value)
    assert msg.startswith("no autopilot heartbeat")
    assert "signed with another key" in msg and "--signing-key" in msg


def test_a_vehicle_that_signs_while_the_runtime_does_not_is_named():
    # GIVEN a signing vehicle and a runtime without a key: heartbeats are read (unsigned
    # readers accept signed messages), but the vehicle drops everything the runtime sends
    peer = _signing_peer(KEY_A)
    streamer = Streamer(peer)
    link = PymavlinkLink(f"udpout://127.0.0.1:{peer.port}")
    try:
        link.connect(timeout_s=3.0)
        # THEN its diagnosis names signing and the option to give
        assert "the vehicle signs its messages" in link.diagnosis()
        assert "--signing-key" in link.diagnosis()
    finally:
        streamer.close()
        link.close()
        peer.close()


def test_unanswered_timesync_is_named_after_its_age_and_a_healthy_link_says_nothing():
    # GIVEN a vehicle that streams state but answers no TIMESYNC (as a link with a round trip
    # of seconds looks while the answers are under way)
    peer = Peer()
    streamer = Streamer(peer)
    link = PymavlinkLink(f"udpout://127.0.0.1:{peer.port}")
    try:
        link.connect(timeout_s=3.0)
        link.poll(0.05)
        # THEN nothing is claimed before the threshold, and the age is named after it
        assert link.diagnosis() == ""
        end = time.monotonic() + UNANSWERED_TIMESYNC_S + 0.5
        while time.monotonic() < end:
            link.poll(0.05)
        assert "no TIMESYNC answer in" in link.diagnosis()
        assert "round trip is at least that long" in link.diagnosis()
    finally:
        streamer.close()
        link.close()
        peer.close()


def test_a_3_s_latency_reads_as_no_answer_with_the_round_trip_not_as_a_refusal(tmp_path):
    # GIVEN sitl-plant 3 s behind the runtime in both directions (estimate ready after 0.5 s)
    port = free_port()
    plant = PlantProcess(f"udp:{free_port()}:127.0.0.1:{port}",
                         ["--latency-ms", "3000", "--ready-after", "0.5", "--quiet"],
                         log_file=tmp_path / "plant.log")
    plan = plan_from_mission(load_mission(str(HOP)), RuntimeConfig())
    link = PymavlinkLink(f"udpin://127.0.0.1:{port}")  # the runtime's port, before the plant
    try:
        with plant:
            flight = Flight(link, plan, tmp_path / "log")
            # WHEN flown THEN the OFFBOARD request is unanswered, and the error says the vehicle
            # did not answer (not that it refused) and why: no TIMESYNC answer for seconds
            with pytest.raises(FlightError) as exc:
                flight.run()
    finally:
        link.close()
    msg = str(exc.value)
    assert "did not answer OFFBOARD" in msg and "refused" not in msg, msg
    assert "no TIMESYNC answer in" in msg and "not armed" in msg, msg
