"""What a new user reads: --help texts, one controller name set, the TCP refusal, the state-age
rows of the flight table."""

from __future__ import annotations

import pytest

from offboard_fxt.cli import build_parser


def _help(capsys, *argv) -> str:
    with pytest.raises(SystemExit) as e:
        build_parser().parse_args([*argv, "--help"])
    assert e.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("argv", [(), ("fly",), ("demo",), ("plot",), ("sim",), ("mission", "check")])
def test_help_has_no_documentation_markup(capsys, argv):
    """GIVEN any --help page THEN no RST ``double backquotes`` (before: the top-level page said
    "Command line: ``offboard-fxt <command> ...``")."""
    assert "``" not in _help(capsys, *argv)


@pytest.mark.parametrize("cmd, words", [("fly", "Fly a mission on a PX4 or ArduPilot vehicle"),
                                        ("demo", "Start the bundled sitl-plant")])
def test_fly_and_demo_describe_themselves(capsys, cmd, words):
    """GIVEN ``fly --help`` / ``demo --help`` THEN a description says what the command does
    (before: only the usage and the options)."""
    assert words in " ".join(_help(capsys, cmd).split())


def test_demo_help_names_every_default_and_explains_autopilot_and_rate(capsys):
    """GIVEN ``demo --help`` THEN every option with a value shows its default, --autopilot says
    what it chooses, and --rate says it is the lowest rate (the rate flown is the larger of it
    and the state rate: --rate 20 with 30 Hz telemetry gave 30 Hz, unexplained)."""
    text = " ".join(_help(capsys, "demo").split())
    for frag in ("one-way link latency [ms] (default: 0.0)", "packet loss probability (default: 0.0)",
                 "which autopilot the plant imitates", "(default: px4)", "lowest setpoint rate",
                 "the rate flown is the larger of this and the state rate"):
        assert frag in text, frag


def test_sim_accepts_every_controller_campaign_accepts():
    """GIVEN the campaign's controller labels (geometric-obs included) THEN ``sim --controller``
    accepts each, and both resolve them through the same table (before: sim refused
    geometric-obs, which campaign accepted)."""
    from offboard_fxt.sim.campaign import check_controllers, controller_labels, resolve_label

    labels = controller_labels()
    assert "geometric-obs" in labels
    assert check_controllers(labels) == list(labels)
    for name in labels:
        args = build_parser().parse_args(["sim", "--controller", name, "--out", "x"])
        assert args.controller == name
    assert resolve_label("geometric-obs") == ("geometric", {"use_observer": True})
    assert resolve_label("fxt") == ("fxt", None)


def test_tcp_connection_refused_is_one_error_without_retry_chatter(monkeypatch, capfd):
    """GIVEN a TCP URL where nothing listens (retry window shortened to 1 s for the test)
    THEN opening the link fails with one clear error naming the retry, and nothing else is
    printed (before: pymavlink printed ``[Errno 111] Connection refused sleeping`` ten times)."""
    import socket

    from offboard_fxt.errors import UserError
    from offboard_fxt.link import pymavlink_link
    from offboard_fxt.runtime.plant_process import free_port

    assert pymavlink_link.TCP_CONNECT_RETRY_S == 10.0
    monkeypatch.setattr(pymavlink_link, "TCP_CONNECT_RETRY_S", 1.0)
    port = free_port(socket.SOCK_STREAM)
    with pytest.raises(UserError) as e:
        pymavlink_link.PymavlinkLink(f"tcp://127.0.0.1:{port}")
    assert str(e.value) == (f"cannot open tcp://127.0.0.1:{port}: Connection refused (retried for 1 s; "
                            "is the autopilot or SITL running and listening there?)")
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def _summary() -> dict:
    """A flight summary with the sections the table reads (state ages 1.0 / 3.0 ms since
    arrival, a 4 ms TIMESYNC round trip)."""
    return {"ok": True, "error": None, "mission": "m", "final_phase": "done",
            "tracking": {"rmse_m": 0.01, "peak_m": 0.02, "settle_s": 0.0, "settle_band_m": 0.1,
                         "duration_s": 5.0},
            "hover_thrust": {"configured": 0.6, "implied_by_observer": 0.59},
            "link": {"state_age_ms": {"p50": 1.0, "p99": 3.0}, "compute_ms": {"p50": 0.5, "p99": 1.0},
                     "setpoint_rate_hz_vehicle_time": 50.0, "rtt_ms_p50": 4.0, "speed_factor": 1.0,
                     "saturated_ticks": 0}}


def test_flight_table_shows_state_age_since_arrival_with_link_and_rtt(capsys):
    """GIVEN a summary with state ages 1.0 / 3.0 ms (since arrival) and a 4 ms TIMESYNC round trip
    THEN the table shows the age since arrival, the age including the link (+ RTT/2 = 3 / 5 ms)
    and the RTT (before: one "state age" row that left the link out)."""
    from offboard_fxt.runtime.cli import print_summary

    summary = _summary()
    print_summary(summary)
    text = " ".join(capsys.readouterr().out.split())
    assert "state age at use, since arrival p50 / p99 │ 1 ms / 3 ms" in text
    assert "state age at use, incl. link (+ RTT/2) p50 / p99 │ 3 ms / 5 ms" in text
    assert "link RTT p50 (TIMESYNC) │ 4 ms" in text


def test_flight_table_shows_the_hold_activity_and_the_touchdown(capsys, monkeypatch):
    """GIVEN a summary with two holds' roll / pitch command std 2.1 / 1.95 deg over 6 s and a
    touchdown 47.8 s after arming, the vehicle at most 1.2 deg from there to the disarm 3.1 s
    later THEN the table shows both rows; a flight without a hold or a touchdown shows '-'."""
    from offboard_fxt.runtime.cli import print_summary

    monkeypatch.setenv("COLUMNS", "200")  # one line per row (a narrow terminal wraps the labels)
    summary = dict(_summary(),
                   activity={"hold_roll_std_deg": 2.1, "hold_pitch_std_deg": 1.95, "holds": 2, "hold_s": 6.0},
                   ground={"touchdown_after_arming_s": 47.8, "max_tilt_after_touchdown_deg": 1.2,
                           "disarm_after_touchdown_s": 3.1})
    print_summary(summary)
    text = " ".join(capsys.readouterr().out.split())
    assert "roll / pitch command std in holds │ 2.10 / 1.95 deg (2 holds, 6 s)" in text
    assert "touchdown after arming / max tilt / disarm after │ 47.8 s / 1.2 deg / 3.1 s" in text
    summary.update(activity=None, ground={"touchdown_after_arming_s": None})
    print_summary(summary)
    text = " ".join(capsys.readouterr().out.split())
    assert "roll / pitch command std in holds │ -" in text
    assert "disarm after │ - / - / -" in text


def test_each_command_is_registered_by_the_module_the_dispatcher_imports_for_it():
    # GIVEN the dispatcher's table (a command line naming a command imports only its module)
    import argparse

    from offboard_fxt.cli import _COMMAND_MODULES, _command_of

    for module, names in _COMMAND_MODULES.items():
        # THEN that module registers exactly those commands, and a parser built for each of them
        # knows it
        sub = argparse.ArgumentParser().add_subparsers()
        __import__(module, fromlist=["register"]).register(sub)
        assert tuple(sub.choices) == names, module
        for name in names:
            assert name in build_parser(name)._subparsers._group_actions[0].choices
    # AND the command is found after the global option and its value
    assert _command_of(["--log-level", "info", "fly", "udpin://x:1"]) == "fly"
    assert _command_of(["--version"]) is None
