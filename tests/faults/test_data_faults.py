"""Data faults: NaN, infinite and absurd telemetry, timestamps that jump back or freeze, a
quaternion that is not unit length, injected by a man-in-the-middle that rewrites the plant's
messages. The plant's own state is untouched, so its truth log shows what really happened."""

import math

import pytest

from .harness import (
    FAULT_AFTER_ARM_S,
    assert_safe_outcome,
    fly_inprocess,
    hold_time_after,
    in_fault_window,
)

pytestmark = [pytest.mark.faults, pytest.mark.network, pytest.mark.timeout(120)]

def _fly_rewritten(tmp_path, kinds, fn, duration_s=1.0):
    """Fly the hover with ``fn(msg)`` applied to downlink messages of ``kinds`` for
    ``duration_s`` from the fault time; the result's ``extra["t_fault"]`` is that time."""
    holder = {}

    def hook(tap):
        if tap.msg.get_type() in kinds and in_fault_window(tap, duration_s):
            holder.setdefault("t_fault", tap.t_armed_s + FAULT_AFTER_ARM_S)
            fn(tap.msg)
            return [holder["proxy"].encode(tap.msg)]
        return None

    res = fly_inprocess(tmp_path, down=hook, during=lambda ctx: holder.update(proxy=ctx["proxy"]))
    assert "t_fault" in holder, "the fault window was never reached"
    res.extra["t_fault"] = holder["t_fault"]
    return res


POSITION_MSGS = {"LOCAL_POSITION_NED", "ODOMETRY"}
"""The position telemetry to rewrite: both messages (same field names), since the runtime's
states come from whichever of the two it saw first, and the plant streams both at 30 Hz."""


def _set(**fields):
    def fn(m):
        for k, v in fields.items():
            setattr(m, k, v)
    return fn


@pytest.mark.parametrize(
    "fields",
    [
        pytest.param({"x": math.nan}, id="nan-position"),
        pytest.param({"vz": math.inf}, id="inf-velocity"),
    ],
)
def test_non_finite_position_telemetry_is_dropped_and_leads_to_hold(tmp_path, fields):
    # GIVEN 1 s of position telemetry with a non-finite field (attitude stays valid)
    res = _fly_rewritten(tmp_path, POSITION_MSGS, _set(**fields))
    # THEN no such sample reaches the controller: the state goes stale and the runtime holds
    assert res.error is not None and "telemetry" in res.error, res.error
    assert hold_time_after(res, res.extra["t_fault"]) <= 0.75  # 0.5 s timeout + a tick + the HOLD command
    assert_safe_outcome(res)


def test_one_nan_sample_is_dropped_and_the_flight_goes_on(tmp_path):
    # GIVEN a single NaN position (a 40 ms window holds one or two 30 Hz samples)
    res = _fly_rewritten(tmp_path, POSITION_MSGS, _set(x=math.nan), duration_s=0.04)
    # THEN it is dropped and the mission completes
    assert res.error is None, res.error
    assert res.summary["final_phase"] == "done"
    assert_safe_outcome(res)


def test_absurd_position_trips_the_geofence_and_lands(tmp_path):
    # GIVEN 1 s of finite but absurd positions (1 km north)
    res = _fly_rewritten(tmp_path, POSITION_MSGS, _set(x=1000.0))
    # THEN the supervisor sees a geofence breach, holds, then lands (hold_then_land)
    assert res.error is not None and "geofence" in res.error, res.error
    assert "LAND" in res.modes_after(res.extra["t_fault"])
    assert res.truth["armed"][-1] == 0 and res.truth["on_ground"][-1] == 1
    assert_safe_outcome(res)


@pytest.mark.parametrize(
    ("scale", "duration_s"),
    [pytest.param(1.7, 1.0, id="norm-1.7"), pytest.param(0.0, 0.5, id="zero")],
)
def test_non_unit_quaternion_is_normalised_or_dropped_and_the_flight_goes_on(tmp_path, scale, duration_s):
    # GIVEN ATTITUDE_QUATERNION scaled (norm 1.7: normalised; zero: cannot be, dropped, the last
    # valid attitude is kept for 0.5 s of hover)
    def fn(m):
        m.q1, m.q2, m.q3, m.q4 = (scale * m.q1, scale * m.q2, scale * m.q3, scale * m.q4)

    res = _fly_rewritten(tmp_path, {"ATTITUDE_QUATERNION"}, fn, duration_s=duration_s)
    # THEN nothing non-finite is computed and the mission completes
    assert res.error is None, res.error
    assert res.summary["final_phase"] == "done"
    assert_safe_outcome(res)


def _shift_time(delta_ms=0, freeze_first=False):
    """Shift vehicle timestamps by ``delta_ms``, or freeze them at the first one in the window."""
    frozen = {}

    def fn(m):
        if hasattr(m, "time_boot_ms"):
            frozen.setdefault("ms", m.time_boot_ms)
            m.time_boot_ms = frozen["ms"] if freeze_first else max(0, m.time_boot_ms + delta_ms)
        if hasattr(m, "time_usec"):
            frozen.setdefault("us", m.time_usec)
            m.time_usec = frozen["us"] if freeze_first else max(0, m.time_usec + delta_ms * 1000)
    return fn


TIMED = {"ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "ODOMETRY", "ESTIMATOR_STATUS",
         "GLOBAL_POSITION_INT"}


@pytest.mark.parametrize(
    "fn",
    [pytest.param(_shift_time(delta_ms=-3000), id="jump-back-3s"),
     pytest.param(_shift_time(freeze_first=True), id="frozen")],
)
def test_timestamps_jumping_back_or_frozen_are_not_used_and_lead_to_hold(tmp_path, fn):
    # GIVEN 1 s of telemetry whose vehicle timestamps went back 3 s, or stopped
    res = _fly_rewritten(tmp_path, TIMED, fn)
    # THEN those samples are not new states (the controller needs increasing time): the state
    # goes stale and the runtime holds
    assert res.error is not None and "telemetry" in res.error, res.error
    assert hold_time_after(res, res.extra["t_fault"]) <= 0.75
    assert_safe_outcome(res)
