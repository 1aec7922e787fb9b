"""Diagnostics of the link and mission modules go through stdlib ``logging`` (``offboard_fxt.*``
loggers); the CLI installs one stderr handler at ``--log-level``. MAVLink ids come from
pymavlink's enums."""

from __future__ import annotations

import logging
import math
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from offboard_fxt.cli import build_parser, main
from offboard_fxt.link.base import RESULT_NAMES, RESULT_TIMEOUT, CommandHandle

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _restore_offboard_logger():
    logger = logging.getLogger("offboard_fxt")
    handlers, level = list(logger.handlers), logger.level
    yield
    logger.handlers[:] = handlers
    logger.setLevel(level)


def test_result_names_are_pymavlinks_mav_result_plus_timeout():
    for value, entry in mavlink.enums["MAV_RESULT"].items():
        if not entry.name.endswith("ENUM_END"):
            assert RESULT_NAMES[value] == entry.name.removeprefix("MAV_RESULT_")
    assert RESULT_NAMES[mavlink.MAV_RESULT_TEMPORARILY_REJECTED] == "TEMPORARILY_REJECTED"
    assert RESULT_NAMES[RESULT_TIMEOUT] == "TIMEOUT" and RESULT_TIMEOUT == -1


def test_an_unanswered_command_logs_its_retries_and_timeout(caplog):
    # GIVEN an ARM command (4 tries, 0.5 s apart) that is never acknowledged
    h = CommandHandle("ARM", mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,))
    caplog.set_level(logging.DEBUG, logger="offboard_fxt")
    # WHEN its timers run past the last try (wall clock given, no sockets)
    sends = [t for t in (0.0, 0.5, 1.0, 1.5, 2.0) if h.on_time(t)]
    # THEN it was sent 4 times and timed out, and the link logger says so, once per event
    assert sends == [0.0, 0.5, 1.0, 1.5] and h.done and h.result == RESULT_TIMEOUT
    msgs = [(r.name, r.levelname, r.getMessage()) for r in caplog.records]
    assert msgs == [
        ("offboard_fxt.link.base", "DEBUG", "ARM: no ACK yet, try 2 of 4"),
        ("offboard_fxt.link.base", "DEBUG", "ARM: no ACK yet, try 3 of 4"),
        ("offboard_fxt.link.base", "DEBUG", "ARM: no ACK yet, try 4 of 4"),
        ("offboard_fxt.link.base", "INFO", "ARM: no ACK after 4 tries 0.5 s apart"),
    ]


def test_a_refusal_is_logged_with_pymavlinks_result_name(caplog):
    h = CommandHandle("SET_MODE OFFBOARD", mavlink.MAV_CMD_DO_SET_MODE, (1.0, 6.0, 0.0), expect_acks=2)
    caplog.set_level(logging.INFO, logger="offboard_fxt")
    h.on_time(0.0)
    h.on_ack(mavlink.MAV_RESULT_TEMPORARILY_REJECTED, 0.1)
    assert h.done and not h.accepted and math.isclose(h.first_ack_wall_s, 0.1)
    assert [r.getMessage() for r in caplog.records] == [
        "SET_MODE OFFBOARD: TEMPORARILY_REJECTED after 1 tries"]


def test_cli_log_level_debug_prints_mission_diagnostics_and_the_default_does_not(
        capfd, monkeypatch):
    # GIVEN the shipped QGroundControl plan, checked from the repository root
    monkeypatch.chdir(ROOT)
    assert build_parser().parse_args(["mission", "check", "x"]).log_level == "warning"
    # WHEN checked with --log-level debug
    assert main(["--log-level", "debug", "mission", "check", "missions/survey_box.plan"]) == 0
    err = capfd.readouterr().err
    # THEN the QGC importer's diagnostic line is on stderr, in the CLI's one-line format
    lines = [ln for ln in err.splitlines() if ln.startswith("offboard-fxt: DEBUG: mission.loader: ")]
    assert len(lines) == 1 and "segments from the QGC items" in lines[0], err
    # AND at the default level (warning) no debug or info line is printed
    assert main(["mission", "check", "missions/survey_box.plan"]) == 0
    err = capfd.readouterr().err
    assert "DEBUG:" not in err and "INFO:" not in err, err


def test_an_unknown_log_level_is_a_one_line_usage_error(capfd):
    with pytest.raises(SystemExit) as e:
        main(["--log-level", "chatty", "mission", "check", "x"])
    assert e.value.code == 2
    err = capfd.readouterr().err
    assert "invalid choice: 'chatty'" in err and len(err.strip().splitlines()) == 1
