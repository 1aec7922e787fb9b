"""Suite-wide configuration: which real-time tests get one rerun, and why.

Tests marked ``network`` use real loopback sockets, subprocesses and the wall clock, on a machine
whose two cores are shared with everything else that runs. A test gets one rerun only when a
loaded machine (a scheduling stall of a few hundred milliseconds, a slower process start) can
fail it although the behaviour is right; a second failure fails the suite, and every rerun is
reported in the summary ("R", list them with ``-rR``), so a real regression still shows. The
reruns are the explicit list below, for every directory: 58 test functions.

* tests/runtime (21) and tests/faults (25): each arms the vehicle and flies in real time, so a
  stall in flight is stale telemetry to the runtime and turns into a HOLD the test did not ask for
  (two demos flown at once, on two cores shared with the rest, are the most exposed).
* tests/identify (2): the identification flight arms and flies at x2 and fits what it flew (or is
  interrupted in the air).
* tests/plant (9): MAVSDK's flight (its own 0.5 s wall-clock ACK timeout); the offboard gating
  test, whose own 50 Hz setpoint stream meets a COM_OF_LOSS_T of 0.25 s wall at x4; the stream
  rates and plant speed within 5 %; the RTT within 3 ms and the jitter's 90th percentile within
  2 ms of their bounds (wall clock); the kill test's 0.3 s for the plant to log 20 setpoints; and
  three that need every datagram of a stream at x5 (the SET_MESSAGE_INTERVAL spacing, the loss
  fraction, the outage's gaps), where a client stall beyond ~0.2 s fills the socket's receive
  buffer (256 datagrams) and the kernel drops some.
* tests/link (1): the unanswered command's TIMEOUT within 0.3 s of the 2 s policy (wall clock).

The other network tests get no rerun, since a slow machine neither produces nor hides their
failure: in tests/runtime and tests/faults they end before arming (a refusal, a bad input, a
silent port, a key permission, a socket binding); elsewhere they check an encoding, an identity,
a refusal or a dropped unsigned/foreign message, a one-shot reply (ACK, PING, PARAM, TIMESYNC)
that is queued at once and waited for with a timeout of 1 s or more, a heartbeat within 20 s, a
value in plant time, a plant started for 1 plant second, a SIGINT exit within 2 s of a loop
that takes 50 ms, or a campaign subprocess with a 240 s timeout. Pure-math and fake-clock tests
(tests/runtime/test_flight_timing.py) are deterministic and get none. tests/test_conftest_reruns.py
checks that every entry names an existing network test function.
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
    "runtime/test_port_owner.py": {"test_a_second_fly_on_a_live_flights_url_is_refused_and_the_first_flight_goes_on"},
    "runtime/test_run_folders.py": {
        "test_two_demos_started_together_fly_into_their_own_folders",
        "test_two_demos_given_one_out_folder_fly_once_and_refuse_once",
    },
    "runtime/test_tcp_link_lost.py": {
        "test_plant_killed_in_the_air_over_tcp_ends_as_a_lost_link_with_the_table",
        "test_plant_killed_while_arming_over_tcp_ends_as_a_lost_link_with_the_table",
    },
    "runtime/test_one_step.py": {"test_mavlink_flight_sends_exactly_what_control_step_computes"},
    "runtime/test_live_and_mcap.py": {
        "test_demo_writes_an_mcap_with_every_channel_in_vehicle_time_equal_to_the_csv",
        "test_a_client_connected_to_demo_foxglove_receives_every_channel",
    },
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
        "test_flight_log_cut_by_the_file_size_limit_lands_and_fails_with_the_summary_kept",
        "test_full_disk_in_flight_lands_fails_and_keeps_the_summary_where_it_says",
        "test_full_disk_in_a_demo_skips_the_figures_and_keeps_the_summary",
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
    "identify/test_identify_flight.py": {
        "test_identify_flight_recovers_the_airframe",
        "test_identify_interrupted_exits_130_and_hands_on_no_vehicle_section",
    },
    "plant/test_mavsdk.py": {
        "test_mavsdk_connects_arms_takes_off_flies_offboard_attitude_holds_lands_disarms",
    },
    "plant/test_link.py": {
        "test_stream_rates_are_px4_onboard_defaults_within_5_percent",
        "test_offboard_gating_and_failsafe_over_the_wire",
        "test_set_message_interval_and_request_message",
        "test_round_trip_time_grows_by_twice_the_latency",
        "test_jitter_spreads_the_delay_within_its_bound",
        "test_loss_rate_matches_the_setting",
        "test_outage_blacks_out_the_link",
        "test_truth_log_survives_a_kill",
    },
    "link/test_pymavlink_link.py": {"test_unanswered_command_is_retried_then_times_out"},
}
"""Network test functions (file relative to tests/) that a loaded machine can fail: one rerun each."""


def _rerun(item) -> bool:
    if item.get_closest_marker("network") is None or item.get_closest_marker("flaky") is not None:
        return False
    rel = Path(str(item.path)).resolve().relative_to(_HERE).as_posix()
    return getattr(item, "originalname", item.name) in LOAD_SENSITIVE.get(rel, set())


LONG_IN_CI: dict[str, set[str]] = {
    "baselines/test_closed_loop.py": {"test_pid_integrator_removes_a_constant_horizontal_disturbance",
                                      "test_pid_flies_a_step_without_overshooting_the_speed_limits"},
    "identify/test_identify_flight.py": {"test_identify_flight_recovers_the_airframe"},
    "plant/test_mavsdk.py": {"test_mavsdk_connects_arms_takes_off_flies_offboard_attitude_holds_lands_disarms"},
    "faults/test_bad_input.py": {"test_hostile_bytes_to_the_runtime_during_a_flight_change_nothing",
                                 "test_hostile_bytes_to_the_plant_change_nothing"},
    "faults/test_process_faults.py": {"test_flight_log_cut_by_the_file_size_limit_lands_and_fails_with_the_summary_kept",
                                      "test_full_disk_in_a_demo_skips_the_figures_and_keeps_the_summary",
                                      "test_signal_in_flight_lands_and_disarms"},
    "runtime/test_cli.py": {"test_fly_to_a_silent_port_says_what_it_waits_for_and_prints_only_what_exists"},
    "runtime/test_run_folders.py": {"test_two_demos_given_one_out_folder_fly_once_and_refuse_once"},
    "runtime/test_newuser.py": {"test_ctrl_c_typed_into_the_terminal_during_the_demo"},
    "runtime/test_interrupts.py": {"test_sigterm_mid_mission_reports_interrupted_and_exits_143"},
    "campaign/test_campaign.py": {"test_cli_campaign_subprocess_prints_table_and_writes_files"},
    "faults/test_vehicle_faults.py": {"test_plant_restarted_mid_flight_runtime_stops_and_new_vehicle_is_never_armed",
                                      "test_late_command_acks_still_fly_the_mission"},
    "faults/test_link_faults.py": {"test_moderate_link_impairments_are_flown_through_to_landing[latency20ms-jitter5ms]",
                                   "test_moderate_link_impairments_are_flown_through_to_landing[reordered-jitter10ms]",
                                   "test_duplicated_packets_both_ways_are_harmless"},
    "faults/test_data_faults.py": {"test_non_unit_quaternion_is_normalised_or_dropped_and_the_flight_goes_on[zero]"},
    "faults/test_security.py": {"test_signed_flight_end_to_end_completes"},
}
"""Real-time flights of 10 s or more whose behaviour a shorter test in the default selection also
covers (a sibling case, another signal, another backend's flight): marked ``slow`` so the default
selection stays inside CI's 20 minutes on 2 cores; ``python -m pytest -m slow`` runs them."""


def _long(item) -> bool:
    rel = Path(str(item.path)).resolve().relative_to(_HERE).as_posix()
    names = LONG_IN_CI.get(rel, set())
    return item.name in names or getattr(item, "originalname", item.name) in names


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    for item in items:
        if _long(item):
            item.add_marker(pytest.mark.slow)
        if _rerun(item):
            item.add_marker(pytest.mark.flaky(reruns=1, reruns_delay=1))
