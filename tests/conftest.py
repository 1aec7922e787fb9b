"""Suite-wide configuration: which real-time tests get one rerun, and why.

Tests marked ``network`` fly real plants over real loopback sockets in real time, on a machine
whose two cores are shared with everything else that runs. A scheduling stall of a few hundred
milliseconds there is indistinguishable, to the runtime, from stale telemetry (and is handled as
such: HOLD), so a test that arms and flies can fail for a reason that is not the behaviour it
checks. Only such tests get one rerun; a second failure fails the suite, and every rerun is
reported in the summary ("R", list them with ``-rR``), so a real regression still shows.

In tests/runtime and tests/faults the reruns are the explicit list below: 37 test functions
(14 in tests/runtime, 23 in tests/faults), each one that arms the vehicle and flies in real time,
so that a stall in flight turns into a HOLD the test did not ask for. The other network tests
there get no rerun: they end before arming on a refusal, a bad input, a silent port, a key
permission or a socket binding, none of which a slow machine produces or hides, so a failure is
the behaviour. Pure-math and fake-clock tests (tests/runtime/test_flight_timing.py) are
deterministic and get none. Network tests in the other directories keep the former rule (one
rerun each) until they are reviewed the same way.
"""

from pathlib import Path

import pytest

_HERE = Path(__file__).parent

LOAD_SENSITIVE: dict[str, set[str]] = {
    "runtime/test_flights.py": {
        "test_px4_loopback_flight_takes_off_tracks_lands_and_disarms",
        "test_px4_flight_with_latency_jitter_and_loss_still_completes",
        "test_ardupilot_dialect_flies_guided_nogps_with_thrust_as_thrust",
        "test_tcp_link_flies",
        "test_serial_link_over_a_pseudo_terminal_pair_flies",
        "test_mavsdk_backend_flies_the_same_mission",
        "test_signed_link_flies_and_an_unsigned_runtime_cannot_take_control",
    },
    "runtime/test_failsafes.py": {
        "test_plant_outage_of_2s_stops_the_stream_and_commands_hold",
        "test_geofence_breach_holds_then_lands",
        "test_ctrl_c_in_flight_lands_the_vehicle",
    },
    "runtime/test_interrupts.py": {
        "test_ctrl_c_in_a_terminal_during_demo_lands_on_the_live_plant_and_exits_130",
        "test_sigterm_mid_mission_reports_interrupted_and_exits_143",
    },
    "runtime/test_cli.py": {"test_demo_flies_lands_prints_the_table_and_writes_figures_headless"},
    "runtime/test_one_step.py": {"test_mavlink_flight_sends_exactly_what_control_step_computes"},
    "faults/test_data_faults.py": {
        "test_non_finite_position_telemetry_is_dropped_and_leads_to_hold",
        "test_one_nan_sample_is_dropped_and_the_flight_goes_on",
        "test_absurd_position_trips_the_geofence_and_lands",
        "test_non_unit_quaternion_is_normalised_or_dropped_and_the_flight_goes_on",
        "test_timestamps_jumping_back_or_frozen_are_not_used_and_lead_to_hold",
    },
    "faults/test_link_faults.py": {
        "test_moderate_link_impairments_are_flown_through_to_landing",
        "test_duplicated_packets_both_ways_are_harmless",
        "test_telemetry_blackout_ends_in_hold_without_flyaway",
        "test_setpoints_lost_telemetry_fine_hands_over_to_px4_failsafe",
        "test_telemetry_lost_setpoints_fine_holds",
        "test_blackout_in_the_spiral_keeps_the_vehicle_within_1m_of_where_it_was",
    },
    "faults/test_process_faults.py": {
        "test_signal_in_flight_lands_and_disarms",
        "test_signal_while_arming_ends_disarmed_or_held_on_the_ground",
        "test_second_signal_commands_hold_and_stops",
        "test_cli_sigint_in_flight_exits_130_after_landing",
        "test_controller_raising_inside_the_loop_holds",
        "test_log_directory_becoming_unwritable_does_not_crash_the_flight",
    },
    "faults/test_security.py": {
        "test_signed_flight_end_to_end_completes",
        "test_unsigned_telemetry_injected_into_a_signed_flight_is_ignored",
        "test_another_system_on_the_link_cannot_move_the_controller",
    },
    "faults/test_vehicle_faults.py": {
        "test_plant_restarted_mid_flight_runtime_stops_and_new_vehicle_is_never_armed",
        "test_mode_changed_by_another_node_runtime_stops_without_fighting",
        "test_late_command_acks_still_fly_the_mission",
    },
}
"""Network tests of tests/runtime and tests/faults that arm and fly in real time (one rerun each)."""

_REVIEWED = ("runtime", "faults")


def _rerun(item) -> bool:
    if item.get_closest_marker("network") is None or item.get_closest_marker("flaky") is not None:
        return False
    rel = Path(str(item.path)).resolve().relative_to(_HERE).as_posix()
    if rel.split("/", 1)[0] not in _REVIEWED:
        return True
    return getattr(item, "originalname", item.name) in LOAD_SENSITIVE.get(rel, set())


def pytest_collection_modifyitems(config, items):
    for item in items:
        if _rerun(item):
            item.add_marker(pytest.mark.flaky(reruns=1, reruns_delay=1))
