"""Plant diagnostics go through stdlib logging (sitl_plant.* loggers), and the stream table
names one encoder per message with pymavlink's ids."""

from __future__ import annotations

import logging

import pytest
from pymavlink.dialects.v20 import ardupilotmega as M

from sitl_plant import streams
from sitl_plant.cli import build_parser, setup_logging
from sitl_plant.commander import TEMPORARILY_REJECTED, Commander
from sitl_plant.vehicle import SimVehicle


def test_commander_events_are_logged_at_the_level_of_their_severity(caplog):
    # GIVEN a PX4 commander before its estimator is ready WHEN arming is refused THEN the
    # STATUSTEXT event is also a WARNING record of sitl_plant.commander.px4
    c = Commander(SimVehicle("x500"), ready_after_s=4.5)
    with caplog.at_level(logging.DEBUG, logger="sitl_plant"):
        assert c.cmd_arm(True) == TEMPORARILY_REJECTED
    rec = [r for r in caplog.records if r.name == "sitl_plant.commander.px4"]
    assert [r.levelno for r in rec] == [logging.WARNING]
    assert "Arming denied" in rec[0].getMessage()


def test_cli_log_level_installs_one_stderr_handler(capsys):
    # GIVEN --log-level info WHEN set up twice THEN one handler, INFO passes and DEBUG does not
    assert build_parser().parse_args(["--log-level", "info"]).log_level == "info"
    setup_logging("info")
    h = setup_logging("info")
    lg = logging.getLogger("sitl_plant")
    try:
        assert [x for x in lg.handlers if getattr(x, "_sitl_plant_cli", False)] == [h]
        logging.getLogger("sitl_plant.server").info("hello")
        logging.getLogger("sitl_plant.server").debug("hidden")
        err = capsys.readouterr().err
        assert "sitl-plant: INFO sitl_plant.server: hello" in err and "hidden" not in err
    finally:
        lg.removeHandler(h)
        lg.setLevel(logging.NOTSET)
        lg.propagate = True
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--log-level", "loud"])


def test_stream_table_uses_pymavlink_ids_and_px4_rates():
    # GIVEN the table THEN every id is the message's own, and the default rates are PX4 v1.16's
    # onboard-mode rates (mavlink.md section 8.1)
    for name, (mid, _, enc) in streams.STREAMS.items():
        assert mid == getattr(M, f"MAVLINK_MSG_ID_{name}")
        assert enc.__name__ == name.lower()
    assert streams.PX4_STREAMS["ATTITUDE"] == (30, 100.0)
    assert streams.PX4_STREAMS["HEARTBEAT"] == (0, 1.0)
    assert streams.PX4_STREAMS["HIGHRES_IMU"] == (105, 50.0)
    assert set(streams.OPTIONAL_STREAMS) == {"AUTOPILOT_VERSION"}
    assert streams.PX4_CAPABILITIES == 0xE8FF
