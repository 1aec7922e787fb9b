"""The plant flown by the real MAVSDK 4.x library (not a mock) over loopback UDP."""

from __future__ import annotations

import math
import time

import pytest

mavsdk = pytest.importorskip("mavsdk")

from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.offboard import Attitude, Offboard  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, Telemetry  # noqa: E402

pytestmark = [pytest.mark.mavsdk, pytest.mark.network]


def _wait(pred, timeout_s: float, what: str, poll_s: float = 0.05):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(poll_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def test_mavsdk_connects_arms_takes_off_flies_offboard_attitude_holds_lands_disarms(plant_factory):
    # GIVEN the plant at speed 2 (MAVSDK's own timers are wall time: 0.5 s ACK timeout, 20 Hz
    # resend, 3 s offboard watchdog; at x2 all plant-time rules still have margin)
    plant = plant_factory(speed=2.0, ready_after=2.0, client=False)
    mav = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        mav.add_any_connection(f"udpin://127.0.0.1:{plant.remote_port}")
        system = mav.first_autopilot(10.0)
        assert system is not None, "MAVSDK found no autopilot"
        tel, act, off = Telemetry(system), Action(system), Offboard(system)
        latest = {}
        tel.subscribe_position_velocity_ned(lambda pv, *_: latest.__setitem__("pv", pv))
        tel.subscribe_attitude_euler(lambda a, *_: latest.__setitem__("att", a))
        tel.subscribe_flight_mode(lambda m, *_: latest.__setitem__("mode", m))
        tel.subscribe_in_air(lambda v, *_: latest.__setitem__("in_air", v))
        tel.subscribe_armed(lambda v, *_: latest.__setitem__("armed", v))
        tel.subscribe_health(lambda h, *_: latest.__setitem__("health", h))

        # WHEN ready (PREARM_CHECK -> is_armable) THEN telemetry is there and arming works
        _wait(lambda: "health" in latest and latest["health"].is_armable, 10, "is_armable")
        _wait(lambda: "pv" in latest and "att" in latest, 5, "position and attitude telemetry")
        assert latest["mode"] == FlightMode.POSCTL
        act.arm()
        _wait(lambda: latest.get("armed") is True, 3, "armed in telemetry")

        # takeoff: AUTO.TAKEOFF to MIS_TAKEOFF_ALT (2.5 m), then Hold
        act.takeoff()
        _wait(lambda: latest.get("in_air") is True, 5, "in_air")
        _wait(lambda: latest["pv"].position.down_m < -2.2, 10, "takeoff altitude")
        _wait(lambda: latest.get("mode") == FlightMode.HOLD, 5, "Hold after takeoff")

        # offboard attitude at 50 Hz: climb with thrust 0.7
        off.set_attitude(Attitude(0.0, 0.0, 0.0, 0.6))
        off.start()
        z0 = latest["pv"].position.down_m
        t_end = time.monotonic() + 1.5
        while time.monotonic() < t_end:
            off.set_attitude(Attitude(0.0, 0.0, 0.0, 0.7))
            time.sleep(0.02)
        assert latest["mode"] == FlightMode.OFFBOARD
        assert latest["pv"].position.down_m < z0 - 0.5  # climbed
        assert latest["pv"].velocity.down_m_s < -0.5
        # then pitch 8 deg nose down with the thrust that keeps the vertical share at hover:
        # it accelerates north (positive pitch is nose up in FRD, so nose down is negative)
        pitch_deg = -8.0
        thrust = 0.6 / math.cos(math.radians(pitch_deg))
        t_end = time.monotonic() + 1.5
        while time.monotonic() < t_end:
            off.set_attitude(Attitude(0.0, pitch_deg, 0.0, thrust))
            time.sleep(0.02)
        assert latest["att"].pitch_deg == pytest.approx(pitch_deg, abs=1.0)
        assert latest["pv"].velocity.north_m_s > 1.0  # ~ g tan(8 deg) = 1.4 m/s^2 for 3 s plant

        # offboard stop -> Hold (MAVSDK sends DO_SET_MODE AUTO.LOITER)
        off.stop()
        _wait(lambda: latest.get("mode") == FlightMode.HOLD, 3, "Hold after offboard stop")

        # land -> landed -> auto-disarm (COM_DISARM_LAND 2 s plant)
        act.land()
        _wait(lambda: latest.get("mode") == FlightMode.LAND, 3, "Land mode")
        _wait(lambda: latest.get("in_air") is False, 15, "landed")
        _wait(lambda: latest.get("armed") is False, 5, "auto-disarm")
        assert latest["pv"].position.down_m == pytest.approx(0.0, abs=0.05)
    finally:
        mav.destroy()
