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
         "argument --rate: expected a number 10 <= value <= 250 [Hz], found '5'"),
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
    """GIVEN a demo option the bundled plant refuses
    WHEN the demo starts
    THEN the demo shows the plant's own message (its own parser, run before the plant is
    started) in one line and exits 2 within a few seconds, instead of waiting 15 s for a
    heartbeat and blaming the link (``no autopilot heartbeat``); no run folder is left.
    """
    import time

    t0 = time.monotonic()
    r = _run("demo", *args, "--out", str(tmp_path / "demo"), timeout=60)
    took_s = time.monotonic() - t0
    assert r.returncode == 2, r.stderr
    assert plant_says in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "heartbeat" not in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "demo").exists()
    assert took_s < 10.0, f"{took_s:.1f} s"


def test_plant_process_returns_once_the_plant_has_bound_its_port(tmp_path):
    """GIVEN a plant started through PlantProcess on a free UDP port
    THEN when ``start`` returns the plant's socket is already bound (read from /proc/net/udp), so
    the runtime never talks to a plant that is still importing."""
    from offboard_fxt.ports import port_is_bound
    from offboard_fxt.runtime.plant_process import PlantProcess, free_port

    plant_port, port = free_port(), free_port()
    with PlantProcess(f"udp:{plant_port}:127.0.0.1:{port}", ["--quiet"], log_file=tmp_path / "p.log") as p:
        assert port_is_bound("udp", plant_port) is True
        assert p.exited_early() is None
    assert port_is_bound("udp", plant_port) is False


def test_a_demo_that_flew_nothing_leaves_no_run_folder_and_prints_no_paths(tmp_path):
    """GIVEN a demo whose plant refuses its options (nothing is flown), run from a fresh directory
    THEN no ``runs/demo-*`` folder is left behind and no log/summary/figures path is printed
    (before: a folder holding only plant.log, and ``log: .../flight.csv ... figures: 0``)."""
    r = subprocess.run([sys.executable, "-m", "offboard_fxt.cli", "demo", "--outage", "abc"],
                       capture_output=True, text=True, timeout=60, env=ENV, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert not (tmp_path / "runs").exists() or not list((tmp_path / "runs").iterdir())
    assert "log:" not in r.stdout and "figures:" not in r.stdout


@pytest.mark.network
def test_fly_to_a_silent_port_says_what_it_waits_for_and_prints_only_what_exists(tmp_path):
    """GIVEN ``fly`` to a UDP port where nothing answers
    THEN it says at once what it is waiting for (and for how long), fails after the 15 s connect
    timeout with one line and exit code 3, and prints no path of a log that was never written
    (before: silence for 15 s, then ``log: .../flight.csv  summary: .../summary.json``) and no
    metrics table (before: twenty rows of dashes under the error it repeats)."""
    from offboard_fxt.runtime.plant_process import free_port

    port = free_port()
    log = tmp_path / "log"
    r = _run("fly", f"udpin://127.0.0.1:{port}", "--mission", str(MISSIONS / "hop.yaml"), "--log", str(log),
             timeout=60)
    assert r.returncode == 3, r.stderr
    first = r.stderr.splitlines()[0]
    assert first == f"waiting for an autopilot heartbeat on udpin://127.0.0.1:{port} (up to 15 s)", r.stderr
    assert "no autopilot heartbeat" in r.stderr.splitlines()[-1]
    assert "log:" not in r.stdout and "summary:" not in r.stdout
    assert r.stdout.strip() == "", r.stdout
    assert not log.exists()
