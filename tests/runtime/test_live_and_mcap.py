"""``flight.mcap`` beside ``flight.csv``, and the Foxglove live view of ``fly``/``demo --foxglove``.

The MCAP file is read back with the ``mcap`` reader itself (not this project's reader), so what
is checked is what Foxglove and PlotJuggler see; values are compared with the CSV as the CSV
prints them (10 significant digits), which is what "the same log" means for a reader.
"""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from offboard_fxt.runtime import channels as ch
from offboard_fxt.runtime.flightlog import COLUMNS, FlightLog, read_log
from offboard_fxt.runtime.plant_process import free_port
from tests.runtime.foxglove_client import LiveClient

MISSIONS = Path(__file__).parent / "missions"
ENV = dict(os.environ, MPLBACKEND="Agg")
ALL_TOPICS = {topic for topic, _, _ in ch.channel_table()}


def _printed(v) -> str:
    """A value as ``flight.csv`` prints it (empty = no value)."""
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)


def _mcap_rows(path: Path):
    """Messages of ``path`` by the mcap reader: ``{sequence: {topic: message}}``, schemas, log times."""
    rows: dict[int, dict] = {}
    schemas, times = {}, {}
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            schemas[channel.topic] = (schema.name, schema.encoding, channel.message_encoding)
            rows.setdefault(message.sequence, {})[channel.topic] = json.loads(message.data)
            times.setdefault(message.sequence, set()).add(message.log_time)
    return rows, schemas, times


def _assert_mcap_equals_csv(out: Path) -> int:
    with (out / "flight.csv").open(newline="") as f:
        csv_rows = list(csv.DictReader(f))
    rows, schemas, times = _mcap_rows(out / "flight.mcap")
    # every channel is present, with its schema (well-known Foxglove types where one fits)
    assert set(schemas) == ALL_TOPICS
    assert schemas["/vehicle/pose"][0] == "foxglove.PoseInFrame"
    assert schemas["/scene/vehicle"][0] == "foxglove.SceneUpdate"
    assert {s[1:] for s in schemas.values()} == {("jsonschema", "json")}
    # one row per CSV row (the reference path is the extra, last sequence)
    seqs = sorted(k for k in rows if "/flight/phase" in rows[k])
    assert len(seqs) == len(csv_rows) > 50
    for seq, crow in zip(seqs, csv_rows, strict=True):
        merged = {}
        for topic, _, cols in ch.TIME_SERIES:
            merged.update({c: rows[seq][topic][c] for c in cols})
        if ch.OTHER_COLUMNS:
            merged.update(rows[seq][ch.OTHER_TOPIC])
        # every column, equal to the CSV's to the printed digit
        assert {c: _printed(merged[c]) for c in COLUMNS} == {c: crow[c] for c in COLUMNS}
        # stamped with the vehicle's time: the row's t_s, in ns, on every message of the row (the
        # CSV prints 10 digits: equal within half a unit of the last)
        (ns,) = times[seq]
        t = float(crow["t_s"])
        assert abs(ns * 1e-9 - t) <= 0.5 * 10 ** (math.floor(math.log10(t)) - 9) + 1e-9
    return len(csv_rows)


def _synthetic_log(directory: Path, n: int = 120) -> FlightLog:
    log = FlightLog(directory, {"mission": "synthetic"})
    for k in range(n):
        t = 100.0 + 0.02 * k
        flying = k >= 20
        log.row({"t_s": t, "t_wall_s": 5.0 + 0.02 * k, "phase": "tracking" if flying else "arming",
                 "segment": "1:helix" if flying else "", "x_m": math.cos(t), "y_m": math.sin(t),
                 "z_m": 1.0 + 1e-7 * k, "vx_m_s": -math.sin(t), "roll_rad": 0.01, "pitch_rad": -0.02,
                 "yaw_rad": 0.3, "xd_m": math.cos(t) if flying else math.nan, "yd_m": 0.0 if flying else math.nan,
                 "zd_m": 1.0 if flying else math.nan, "yawd_rad": 0.3 if flying else math.nan,
                 "ex_m": 1.23456789012e-5, "thrust_norm": np.float64(0.61), "thrust_sent_n": 19.6,
                 "roll_cmd_rad": 0.05, "pitch_cmd_rad": 0.0, "yaw_cmd_rad": 0.3,
                 "saturated": bool(k % 7 == 0), "khat_x": np.float64(1.5), "mode": "OFFBOARD"})
    return log


def test_mcap_read_back_by_the_mcap_reader_holds_every_channel_equal_to_the_csv(tmp_path):
    # GIVEN a log written row by row (NaN references before take-off, numpy scalars, booleans)
    _synthetic_log(tmp_path / "log").close()
    # THEN flight.mcap beside flight.csv holds every channel, in vehicle time, the CSV's values
    assert _assert_mcap_equals_csv(tmp_path / "log") == 120
    # AND the reference flown is drawn once, as a line strip of the finite reference points
    rows, _, _ = _mcap_rows(tmp_path / "log" / "flight.mcap")
    paths = [r[ch.SCENE_PATH] for r in rows.values() if ch.SCENE_PATH in r]
    assert len(paths) == 1 and len(paths[0]["entities"][0]["lines"][0]["points"]) == 100
    # AND the configuration is in the file's metadata
    with (tmp_path / "log" / "flight.mcap").open("rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert json.loads(meta["flight.meta"]["json"])["config"] == {"mission": "synthetic"}


def test_a_log_closed_without_waiting_writes_its_mcap_in_the_background(tmp_path):
    # GIVEN a log closed the way a flight closes it (the end of the flight is not held up)
    log = _synthetic_log(tmp_path / "log", n=2000)
    t0 = time.perf_counter()
    log.close(wait_mcap=False)
    returned_s = time.perf_counter() - t0
    # THEN the CSV is complete at once, and the MCAP follows, equal to it
    assert sum(1 for _ in (tmp_path / "log" / "flight.csv").open()) == 2001
    assert log.wait_mcap(timeout_s=60) is True
    assert _assert_mcap_equals_csv(tmp_path / "log") == 2000
    # (closing the CSV is a flush; the MCAP of 2000 rows takes about a second on 2 cores)
    assert returned_s < 0.5


def test_read_log_gives_the_same_columns_from_the_mcap_as_from_the_csv(tmp_path):
    # GIVEN a log / WHEN read from either file THEN the same configuration and columns
    _synthetic_log(tmp_path / "log").close()
    cfg_csv, a = read_log(tmp_path / "log" / "flight.csv")
    cfg_mcap, b = read_log(tmp_path / "log" / "flight.mcap")
    assert cfg_csv == cfg_mcap
    for c in COLUMNS:
        if a[c].dtype == object:
            assert list(a[c]) == list(b[c]), c
        else:
            # the CSV keeps 10 digits, the MCAP the float itself
            np.testing.assert_allclose(b[c], a[c], rtol=1e-9, atol=0, equal_nan=True, err_msg=c)
    assert set(b["mode"]) == {"OFFBOARD"}


def test_a_log_whose_flight_was_killed_gets_its_mcap_written_afterwards(tmp_path):
    # GIVEN a log never closed (the process died: flight.csv flushed, no flight.mcap)
    log = _synthetic_log(tmp_path / "log", n=300)
    log._f.flush()
    assert not (tmp_path / "log" / "flight.mcap").exists()
    # WHEN converted by the module's command line
    r = subprocess.run([sys.executable, "-m", "offboard_fxt.runtime.mcaplog", str(tmp_path / "log")],
                       capture_output=True, text=True, env=ENV, timeout=120)
    # THEN flight.mcap is written and agrees with the CSV, row for row
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(tmp_path / "log" / "flight.mcap")
    assert _assert_mcap_equals_csv(tmp_path / "log") == 300


def test_mcap_writes_the_mode_of_each_row_from_its_changes():
    from offboard_fxt.runtime.mcaplog import _modes_per_row

    assert _modes_per_row([(0, "POSCTL"), (3, "OFFBOARD"), (5, "LAND")], 7) == [
        "POSCTL", "POSCTL", "POSCTL", "OFFBOARD", "OFFBOARD", "LAND", "LAND"]
    assert _modes_per_row([(2, "HOLD")], 4) == ["", "", "HOLD", "HOLD"]
    assert _modes_per_row([], 2) == ["", ""]


def test_plot_draws_the_figures_from_an_mcap_alone(tmp_path):
    # GIVEN only flight.mcap (the CSV removed) / WHEN plotted THEN the seven figures are drawn
    _synthetic_log(tmp_path / "log").close()
    (tmp_path / "log" / "flight.csv").unlink()
    r = subprocess.run([sys.executable, "-m", "offboard_fxt.cli", "plot", str(tmp_path / "log" / "flight.mcap"),
                        "--out", str(tmp_path / "fig")], capture_output=True, text=True, env=ENV, timeout=120)
    assert r.returncode == 0, r.stderr
    assert len(list((tmp_path / "fig").glob("*.png"))) == 7


def test_a_stalled_live_view_drops_rows_and_never_blocks_the_loop():
    # GIVEN a live view whose publisher process is stopped (SIGSTOP: the worst case, it reads nothing)
    pytest.importorskip("foxglove")
    import signal

    from offboard_fxt.runtime.live import LiveView

    row = {c: 0.5 for c in COLUMNS} | {"phase": "tracking", "segment": "1:helix", "mode": "OFFBOARD"}
    with LiveView(port=0) as view:
        os.kill(view._proc.pid, signal.SIGSTOP)
        try:
            t0 = time.perf_counter()
            for k in range(20_000):
                view(row | {"t_s": float(k)})
            per_row_s = (time.perf_counter() - t0) / 20_000
        finally:
            os.kill(view._proc.pid, signal.SIGCONT)
        # THEN the pipe took what fits and the rest was dropped, each hand-over a few microseconds
        # (pickle + one write; 0.2 ms would be a tenth of the loop's compute budget)
        assert view.received == 20_000 and 0 < view.dropped < 20_000
        assert per_row_s < 2e-4


def test_foxglove_without_the_sdk_is_one_line_naming_the_extra(tmp_path):
    # GIVEN an installation without foxglove-sdk (its import blocked) / WHEN --foxglove is asked
    code = ("import sys; sys.modules['foxglove'] = None\n"
            "from offboard_fxt.cli import main\n"
            f"sys.exit(main(['demo', '--foxglove', '--out', {str(tmp_path / 'd')!r}, '--quiet']))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, timeout=60)
    # THEN one line says what to install, exit 2, and no plant was started
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().splitlines() == [
        "offboard-fxt: error: --foxglove needs the Foxglove SDK: pip install 'offboard-fxt[live]'"]
    assert not (tmp_path / "d").exists()


def test_foxglove_on_a_taken_port_is_one_line_and_flies_nothing(tmp_path):
    # GIVEN a port another program listens on / WHEN the demo is asked to serve there
    pytest.importorskip("foxglove")
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "offboard_fxt.cli", "demo", "--foxglove", str(port), "--out",
                            str(tmp_path / "d"), "--quiet"], capture_output=True, text=True, env=ENV, timeout=60)
    # THEN one line names the port, exit 2, before any plant starts (no run folder)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"offboard-fxt: error: --foxglove: cannot serve on 127.0.0.1:{port}")
    assert not (tmp_path / "d").exists()


def _demo(out: Path, *extra: str, timeout: float = 150) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "offboard_fxt.cli", "demo", "--speed", "2", "--mission",
                             str(MISSIONS / "hop.yaml"), "--out", str(out), "--quiet", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)


@pytest.mark.network
@pytest.mark.timeout(150)
def test_demo_writes_an_mcap_with_every_channel_in_vehicle_time_equal_to_the_csv(tmp_path):
    # GIVEN a demo flown on the bundled plant (no option: every flight writes flight.mcap)
    p = _demo(tmp_path / "demo")
    stdout, stderr = p.communicate(timeout=140)
    assert p.returncode == 0, stderr[-2000:]
    assert f"mcap: {tmp_path / 'demo' / 'flight.mcap'}" in stdout
    # THEN the MCAP agrees with the CSV row for row, every channel, vehicle-time stamps
    _assert_mcap_equals_csv(tmp_path / "demo")
    # AND the mode the autopilot reported is on the phase channel (OFFBOARD while flown)
    rows, _, _ = _mcap_rows(tmp_path / "demo" / "flight.mcap")
    modes = {r["/flight/phase"]["mode"] for r in rows.values() if "/flight/phase" in r}
    assert "OFFBOARD" in modes


@pytest.mark.network
@pytest.mark.timeout(150)
def test_a_client_connected_to_demo_foxglove_receives_every_channel(tmp_path):
    # GIVEN a demo serving its flight live, and a viewer connected before it takes off
    port = free_port()
    client = LiveClient(port)
    client.start()
    p = _demo(tmp_path / "demo", "--foxglove", str(port))
    try:
        assert client.connected.wait(60), client.error
        stdout, stderr = p.communicate(timeout=140)
    finally:
        if p.poll() is None:
            p.kill()
        client.stop()
    assert p.returncode == 0, stderr[-2000:]
    assert f"Foxglove live view: ws://127.0.0.1:{port}" in stderr
    # THEN every channel was advertised with its schema and received
    advertised = dict(client.topics.values())
    assert set(advertised) == ALL_TOPICS
    assert advertised["/vehicle/pose"] == "foxglove.PoseInFrame"
    assert advertised["/scene/reference_path"] == "foxglove.SceneUpdate"
    assert {t for t, n in client.counts.items() if n > 0} >= set(advertised)
    # AND the messages carry the flight: vehicle time stamps, the ENU frame, the thrust arrow,
    # the mission's whole path, the phases it flew
    _, cols = read_log(tmp_path / "demo")
    t_csv = np.sort(cols["t_s"])
    t_live = np.asarray(client.log_times_ns["/flight/phase"]) * 1e-9
    i = np.searchsorted(t_csv, t_live)
    gap = np.minimum(np.abs(t_csv[np.clip(i, 0, t_csv.size - 1)] - t_live),
                     np.abs(t_csv[np.clip(i - 1, 0, t_csv.size - 1)] - t_live))
    assert np.all(gap < 1e-5)  # each is a row's vehicle time (the CSV prints 10 digits)
    # rows beyond the publisher's rate are dropped (a plant at x5), the others arrive: at least half of
    # what that rate allows over the flight's wall time
    from offboard_fxt.runtime.live import RATE_HZ

    wall_s = np.nanmax(cols["t_wall_s"]) - np.nanmin(cols["t_wall_s"])
    assert client.counts["/flight/phase"] >= 0.5 * min(t_csv.size, RATE_HZ * wall_s)
    msgs = client.messages
    assert {m["frame_id"] for m in msgs["/vehicle/pose"] + msgs["/reference/pose"]} == {"enu"}
    assert any(m["entities"][0]["arrows"] for m in msgs["/scene/vehicle"])
    assert len(msgs[ch.SCENE_PATH][-1]["entities"][0]["lines"][0]["points"]) > 10
    assert {"takeoff", "tracking", "landing"} <= {m["phase"] for m in msgs["/flight/phase"]}
