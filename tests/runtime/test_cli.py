"""The fly / demo / plot commands as a user runs them (subprocesses, headless)."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from offboard_fxt.runtime.flightlog import FlightLog

MISSIONS = Path(__file__).parent / "missions"
ENV = dict(os.environ, MPLBACKEND="Agg")


def _run(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "offboard_fxt.cli", *args], capture_output=True,
                          text=True, timeout=timeout, env=ENV)


@pytest.mark.parametrize(
    "args, words",
    [
        (["fly", "quic://1.2.3.4:5", "--mission", str(MISSIONS / "hop.yaml")], "unknown scheme"),
        (["fly", "udpin://127.0.0.1:14999", "--mission", "no/such/file.yaml"], "no/such/file.yaml"),
        (["fly", "udpin://127.0.0.1:14999", "--mission", str(MISSIONS / "hop.yaml"), "--rate", "5"],
         "at least 10"),
        (["fly", "udpin://127.0.0.1:14999"], "the following arguments are required: --mission"),
        (["demo", "--loss", "1.5"], "probability"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(args, words):
    # GIVEN a bad URL, missing mission, too slow a stream or an impossible loss
    r = _run(*args)
    # THEN one clear line on stderr, exit code 2, no traceback
    assert r.returncode == 2, r.stderr
    assert words in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_plot_writes_the_figures_of_a_log(tmp_path):
    # GIVEN a flight log with a takeoff and a tracking phase
    log = FlightLog(tmp_path / "log", {"mission": "m"})
    for k in range(200):
        t = 0.02 * k
        ph = "takeoff" if k < 80 else "tracking"
        log.row({"t_s": t, "phase": ph, "x_m": np.cos(t), "y_m": np.sin(t), "z_m": 0.1 * t,
                 "xd_m": np.cos(t), "yd_m": np.sin(t), "zd_m": 0.1 * t, "ex_m": 0.01, "ey_m": 0.0,
                 "ez_m": 0.0, "dhat_z_m_s2": 0.2, "thrust_cmd_n": 19.6, "thrust_sent_n": 19.6,
                 "thrust_norm": 0.6})
    log.close()
    # WHEN plotted / THEN the tracking, error, observer, command, attitude, link and phase PNGs exist
    r = _run("plot", str(tmp_path / "log"), "--out", str(tmp_path / "fig"))
    assert r.returncode == 0, r.stderr
    names = {p.name for p in (tmp_path / "fig").glob("*.png")}
    assert names == {"tracking.png", "errors.png", "observer.png", "commands.png", "attitude.png",
                     "link.png", "phases.png"}
    assert all((tmp_path / "fig" / n).stat().st_size > 10_000 for n in names)


@pytest.mark.network
@pytest.mark.timeout(150)
def test_demo_flies_lands_prints_the_table_and_writes_figures_headless(tmp_path):
    # GIVEN no display (Agg) / WHEN the demo flies the short mission on a plant at 5x
    r = _run("demo", "--speed", "5", "--mission", str(MISSIONS / "hop.yaml"), "--out",
             str(tmp_path / "demo"), "--quiet")
    # THEN it exits 0 with the metrics table, a log, a summary and the figures
    assert r.returncode == 0, r.stderr[-2000:]
    assert "tracking RMSE after takeoff" in r.stdout and "OK" in r.stdout
    out = tmp_path / "demo"
    assert (out / "flight.csv").exists() and (out / "summary.json").exists()
    assert len(list((out / "figures").glob("*.png"))) == 7


@pytest.mark.parametrize(
    "args, plant_says",
    [
        (["--outage", "abc"], "--outage 'abc': expected START:DURATION"),
        (["--disturbance", "case3"], "--disturbance 'case3': expected none, case1, case2"),
    ],
)
def test_demo_shows_the_plants_own_error_at_once(tmp_path, args, plant_says):
    """GIVEN a demo option the bundled plant refuses (it exits at once with a clear message)
    WHEN the demo starts it
    THEN the demo shows the plant's own message and exits 2 within a few seconds, instead of
    waiting 15 s for a heartbeat and blaming the link (``no autopilot heartbeat``).
    (The plant needs about 0.6 s to import and parse its arguments; 10 s covers a loaded machine.)
    """
    import time

    t0 = time.monotonic()
    r = _run("demo", *args, "--out", str(tmp_path / "demo"), timeout=60)
    took_s = time.monotonic() - t0
    assert r.returncode == 2, r.stderr
    assert plant_says in r.stderr and "sitl-plant exited at start (code 2)" in r.stderr, r.stderr
    assert "heartbeat" not in r.stderr and "Traceback" not in r.stderr
    assert took_s < 10.0, f"{took_s:.1f} s"


def test_plant_process_returns_once_the_plant_has_bound_its_port(tmp_path):
    """GIVEN a plant started through PlantProcess on a free UDP port
    THEN when ``start`` returns the plant's socket is already bound (read from /proc/net/udp), so
    the runtime never talks to a plant that is still importing."""
    from offboard_fxt.runtime.plant_process import PlantProcess, _port_is_bound, free_port

    plant_port, port = free_port(), free_port()
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", ["--quiet"], log_file=tmp_path / "p.log") as p:
        assert _port_is_bound("udp", plant_port) is True
        assert p.exited_early() is None
    assert _port_is_bound("udp", plant_port) is False
