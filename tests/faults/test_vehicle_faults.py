"""Vehicle faults: the plant restarted mid-flight, the mode changed by another node, arming and
offboard refused, command ACKs lost or late. Expected outcomes are checked on the truth log."""

import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from offboard_fxt.runtime.plant_process import PlantProcess

from .harness import (
    FAULT_AFTER_ARM_S,
    assert_safe_outcome,
    fly_inprocess,
    plant_urls,
    read_setpoints,
    read_truth,
    setpoint_violations,
)

pytestmark = [pytest.mark.faults, pytest.mark.network, pytest.mark.timeout(120)]

MAV_CMD_DO_SET_MODE, MAV_CMD_ARM = 176, 400
DENIED = 2


def _wait_for(proxy, timeout_s: float = 30.0) -> bool:
    """Wait until the vehicle hovers: FAULT_AFTER_ARM_S after arming."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proxy.armed and proxy.t_vehicle_s >= proxy.t_armed_s + FAULT_AFTER_ARM_S:
            return True
        time.sleep(0.005)
    return False


def _ack(command: int, result: int):
    return mavlink2.MAVLink_command_ack_message(command, result, 0, 0, 255, 191)


def _fly_with_command_denied(tmp_path, command: int, is_request):
    """Fly with the proxy answering DENIED to every COMMAND_LONG ``command`` for which
    ``is_request(msg)`` holds, and dropping the request (the vehicle never sees it)."""
    proxy_ref = []

    def up(tap):
        m = tap.msg
        if m.get_type() == "COMMAND_LONG" and m.command == command and is_request(m):
            proxy_ref[0].inject_down(_ack(command, DENIED))
            return []
        return None

    return fly_inprocess(tmp_path, up=up, during=lambda ctx: proxy_ref.append(ctx["proxy"]))


def test_plant_restarted_mid_flight_runtime_stops_and_new_vehicle_is_never_armed(tmp_path):
    # GIVEN the plant process killed in the hover and a fresh one started on the same ports
    # (new boot time, disarmed, on the ground)
    def restart(ctx):
        assert _wait_for(ctx["proxy"])
        ctx["plant"].stop()
        args = [a if a != str(ctx["tmp_path"] / "plant") else str(ctx["tmp_path"] / "plant2")
                for a in ctx["args"]]
        ctx["plant"] = PlantProcess(plant_urls(ctx["plant_port"], ctx["proxy"].port), args,
                                    log_file=ctx["tmp_path"] / "plant2.out").start()
        # keep the new plant up until it has logged 1 s of its own state
        truth2 = ctx["tmp_path"] / "plant2" / "truth.csv"
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            if truth2.exists() and len(truth2.read_text().splitlines()) > 100:
                break
            time.sleep(0.1)

    res = fly_inprocess(tmp_path, during=restart)
    # THEN the runtime reports the loss (stale telemetry, then a disarmed vehicle) in one line
    assert res.error is not None and "\n" not in res.error
    assert res.summary["fault"]["kind"] == "stale"
    # AND the new vehicle never armed and never got a bad setpoint
    truth2 = read_truth(tmp_path / "plant2")
    assert truth2["armed"].max() == 0
    assert not setpoint_violations(read_setpoints(tmp_path / "plant2"))
    # AND nothing bad reached the first plant before it was killed
    assert not setpoint_violations(res.setpoints)


def test_mode_changed_by_another_node_runtime_stops_without_fighting(tmp_path):
    # GIVEN a ground station (sysid 42) switching the vehicle to POSCTL during the hover
    t_change = {}

    def gcs(ctx):
        p = ctx["proxy"]
        assert _wait_for(p)
        t_change["t"] = p.t_vehicle_s
        p.inject_up(mavlink2.MAVLink_command_long_message(1, 1, MAV_CMD_DO_SET_MODE, 0, 1, 3, 0, 0, 0, 0, 0), 42, 190)

    res = fly_inprocess(tmp_path, during=gcs)
    # THEN the runtime stops and says why
    assert res.error is not None and "left OFFBOARD" in res.error and "POSCTL" in res.error, res.error
    # AND it does not fight: no new OFFBOARD request, setpoints stop within one heartbeat period
    # (1 s: the mode is read from the 1 Hz HEARTBEAT) plus a 0.2 s margin for the link
    t0 = t_change["t"]
    later = [(t, m) for t, m in res.proxy.uplink if t > t0]
    assert not any(m.get_type() == "COMMAND_LONG" and m.command == MAV_CMD_DO_SET_MODE and m.param2 == 6
                   for _, m in later)
    last_sp = max((t for t, m in later if m.get_type() == "SET_ATTITUDE_TARGET"), default=t0)
    assert last_sp - t0 <= 1.2
    assert res.truth["mode"][-1] == "POSCTL" and "OFFBOARD" not in res.modes_after(t0 + 0.1)
    assert_safe_outcome(res)


def test_arming_refused_stops_cleanly_and_vehicle_stays_disarmed(tmp_path):
    # GIVEN the vehicle refuses arming (the proxy answers DENIED to ARM with param1 = 1 and drops
    # the request)
    res = _fly_with_command_denied(tmp_path, MAV_CMD_ARM, lambda m: m.param1 == 1)
    # THEN the runtime fails with "arming refused" and the vehicle never armed
    assert res.error is not None and "arming refused" in res.error, res.error
    assert res.truth["armed"].max() == 0
    assert_safe_outcome(res)


def test_offboard_refused_never_arms(tmp_path):
    # GIVEN the vehicle refuses OFFBOARD (DO_SET_MODE to PX4 custom main mode 6)
    res = _fly_with_command_denied(tmp_path, MAV_CMD_DO_SET_MODE, lambda m: m.param2 == 6)
    # THEN the runtime reports the refusal and never asks to arm
    assert res.error is not None and "refused OFFBOARD" in res.error, res.error
    assert not any(m.get_type() == "COMMAND_LONG" and m.command == MAV_CMD_ARM for _, m in res.proxy.uplink)
    assert res.truth["armed"].max() == 0
    assert_safe_outcome(res)


def test_all_command_acks_lost_times_out_before_arming(tmp_path):
    # GIVEN every COMMAND_ACK is lost on the downlink
    res = fly_inprocess(tmp_path, down=lambda tap: [] if tap.msg.get_type() == "COMMAND_ACK" else None)
    # THEN OFFBOARD is never confirmed by an ACK: after 4 tries 0.5 s apart the request times out
    # and the runtime stops without arming (it never arms on a mode it could not confirm)
    assert res.error == ("the vehicle did not answer OFFBOARD (SET_MODE OFFBOARD: no ACK to 4 tries 0.5 s "
                         "apart); not armed"), res.error
    assert res.truth["armed"].max() == 0
    assert_safe_outcome(res)


def test_late_command_acks_still_fly_the_mission(tmp_path):
    # GIVEN every COMMAND_ACK delayed by 0.7 s wall, longer than the 0.5 s retry period (the
    # command is re-sent and answered twice)
    proxy_ref = []

    def down(tap):
        if tap.msg.get_type() == "COMMAND_ACK" and proxy_ref:
            proxy_ref[0].delay("down", tap.raw, 0.7)
            return []
        return None

    res = fly_inprocess(tmp_path, down=down, during=lambda ctx: proxy_ref.append(ctx["proxy"]))
    # THEN the flight completes and lands
    assert res.error is None, res.error
    assert res.summary["final_phase"] == "done"
    assert_safe_outcome(res)
