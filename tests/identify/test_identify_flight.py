"""``offboard-fxt identify`` flies the identification over real UDP against ``sitl-plant`` and
recovers the vehicle, judged against the plant's own responses measured in process."""

from __future__ import annotations

import math

import pytest
import yaml

from offboard_fxt.cli import main
from offboard_fxt.mission.loader import parse_mission_text
from offboard_fxt.runtime.plant_process import PlantProcess, free_port
from tests.identify.plant_truth import motor_lag_truth, plant_truth

pytestmark = [pytest.mark.network, pytest.mark.timeout(120)]

SPEED = 2.0
"""Plant speed-up: at x4 on a loaded 2-core machine the plant reads its socket in bursts (setpoints
applied up to 0.5 s late, seen in its own log), which the fits then have to leave out."""


# x500 in CI (35 s of real-time flight each); sih_quadx with -m slow
@pytest.mark.parametrize("airframe", ["x500", pytest.param("sih_quadx", marks=pytest.mark.slow)])
def test_identify_flight_recovers_the_airframe(airframe, tmp_path):
    """GIVEN sitl-plant at x2 flying ``airframe`` (sih_quadx with PX4 SIH's reporting model:
    0.021 m/s velocity noise, 14 ms estimate delay, 1.4 m/s^2 accelerometer noise)
    WHEN ``offboard-fxt identify URL`` flies the identification flight and fits it
    THEN the flight under our controller lasts under 60 s; the plant honoured the fast echo and
    IMU streams, so the commands are timed by their onset on the vehicle and the lag comes from the
    accelerometer; the hover thrust is within 0.02 of the airframe file's; the thrust lag within
    20 % (the issue's target; measured within 8 %: x500 +1 %, sih_quadx -8 % and -1 %) of the true
    rotor thrust's lag behind the setpoints the plant received (its own logs); the thrust dead time
    left after the onsets within 5 ms of the estimate's delay plus half its refresh period
    (measured within 1.6 ms); the attitude time constant within 15 % (measured within 5 %, 7.4 %
    in an earlier run) of the plant's attitude loop measured in process with the same model; the
    link delay within 10 ms of the (zero) latency; and the written vehicle section loads as a
    mission's."""
    truth = plant_truth(airframe)
    port, plant_port = free_port(), free_port()
    out = tmp_path / "run"
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}",
                      ["--speed", str(SPEED), "--airframe", airframe, "--quiet", "--log", str(tmp_path / "plant")],
                      log_file=tmp_path / "plant.log"):
        rc = main(["identify", f"udpin://127.0.0.1:{port}", "--airframe", airframe, "--dir", str(out), "--quiet"])
    assert rc == 0
    import json

    got = json.loads((out / "identified.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    phases = {p["phase"]: p["t_vehicle_s"] for p in summary["phases"]}
    assert phases["autoland"] - phases["takeoff"] < 60.0
    assert got["thrust_timing"] == "onset" and got["attitude_timing"] == "onset"
    vert = got["vertical"]
    assert vert["lag_s"]["value"] == vert["lag_from_accelerometer_s"]["value"]
    assert abs(vert["hover_thrust"]["value"] - truth["hover_thrust"]) <= 0.02
    lag_true = motor_lag_truth(airframe, tmp_path / "plant")
    assert abs(vert["lag_s"]["value"] - lag_true) <= 0.2 * lag_true
    dead_true = truth["thrust_dead_time_s"] + truth["report_delay_s"] + truth["report_hold_s"]
    assert abs(vert["dead_time_s"]["value"] - dead_true) <= 0.005
    tau = 0.5 * (got["roll"]["tau_s"]["value"] + got["pitch"]["tau_s"]["value"])
    tau_true = 0.5 * (truth["roll_tau_s"] + truth["pitch_tau_s"])
    assert abs(tau - tau_true) <= 0.15 * tau_true
    assert abs(got["link_delay_s"]["value"]) <= 0.010
    doc = yaml.safe_load((out / "vehicle.yaml").read_text())
    mission = parse_mission_text(yaml.safe_dump({**doc, "segments": [{"type": "takeoff", "height_m": 1.0},
                                                                      {"type": "land"}]}), str(out / "m.yaml"))
    assert math.isclose(mission.vehicle.hover_thrust, vert["hover_thrust"]["value"], abs_tol=1e-4)
    assert (out / "figures" / "identify_vertical.png").exists()
    assert (out / "figures" / "identify_thrust_accel.png").exists()


def test_identify_interrupted_exits_130_and_hands_on_no_vehicle_section(tmp_path):
    """GIVEN ``offboard-fxt identify`` flying its excitation on a plant at x2
    WHEN it gets SIGINT in the air
    THEN it lands, exits 130 (the shell's code for SIGINT) with the interruption as its last line,
    keeps the log, and writes no ``vehicle.yaml`` from the flight cut short (its fits, if any,
    are marked incomplete). Before: exit 3, and a vehicle.yaml that did not say it was partial."""
    import json
    import os
    import signal
    import subprocess
    import sys

    from tests.runtime.conftest import wait_for_phase

    port, plant_port = free_port(), free_port()
    out = tmp_path / "run"
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1")
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", ["--speed", str(SPEED), "--quiet"],
                      log_file=tmp_path / "plant.log"):
        proc = subprocess.Popen([sys.executable, "-m", "offboard_fxt.cli", "identify", f"udpin://127.0.0.1:{port}",
                                 "--dir", str(out), "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, env=env)
        try:
            wait_for_phase(out / "flight.csv", "tracking", 90, proc)
            proc.send_signal(signal.SIGINT)
            stdout, stderr = proc.communicate(timeout=90)
        finally:
            if proc.poll() is None:
                proc.kill()
    assert "Traceback" not in stderr, stderr[-3000:]
    assert proc.returncode == 130, stderr[-2000:]
    assert stderr.strip().splitlines()[-1] == "offboard-fxt: error: interrupted by SIGINT: landed and disarmed"
    assert "no vehicle section written" in stderr
    assert (out / "flight.csv").exists() and not (out / "vehicle.yaml").exists()
    fits = out / "identified.json"
    if fits.exists():
        got = json.loads(fits.read_text())
        assert got["complete"] is False and "SIGINT" in got["flight_error"]
