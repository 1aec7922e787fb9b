"""``offboard-fxt identify --log``: from an existing flight log, and saying when it lacks excitation."""

from __future__ import annotations

import numpy as np
import pytest

from offboard_fxt.cli import main
from offboard_fxt.runtime.flightlog import FlightLog


def _hover_log(directory, seconds=12.0, rate_hz=30.0):
    """A flight log of a steady hover (thrust and attitude commands nearly constant), written by
    the runtime's own FlightLog."""
    log = FlightLog(directory, {"mission": "hover", "autopilot": "px4", "vehicle": {"mass_kg": 2.0}})
    rng = np.random.default_rng(0)
    for i in range(int(seconds * rate_hz)):
        t = 10.0 + i / rate_hz
        phase = "takeoff" if i < 30 else "tracking"
        log.row({"t_s": t, "phase": phase, "segment": "1:hold" if i >= 30 else "0:takeoff",
                 "z_m": 1.5, "vz_m_s": rng.normal(0, 0.002), "thrust_norm": 0.6 + rng.normal(0, 0.0005),
                 "roll_rad": rng.normal(0, 1e-4), "pitch_rad": rng.normal(0, 1e-4),
                 "roll_cmd_rad": rng.normal(0, 1e-4), "pitch_cmd_rad": rng.normal(0, 1e-4),
                 "rtt_ms": 1.0})
    log.close()


def test_log_without_excitation_is_reported_as_such(tmp_path, capsys):
    """GIVEN a log of a steady hover (no steps, no chirp)
    WHEN ``identify --log`` analyses it
    THEN it exits 1 and says, per quantity, that the log lacks excitation; nothing made up."""
    _hover_log(tmp_path)
    rc = main(["identify", "--log", str(tmp_path / "flight.csv")])
    cap = capsys.readouterr()
    assert rc == 1
    assert "lacks excitation for: thrust (vertical response), roll, pitch" in cap.err
    notes = " ".join(cap.out.split())  # the table's notes, unwrapped
    assert "no thrust excitation" in notes and "no roll excitation" in notes and "no pitch excitation" in notes
    assert not (tmp_path / "vehicle.yaml").exists()


def test_missing_log_is_one_line_error(tmp_path, capsys):
    """GIVEN a path with no log WHEN analysed THEN exit 2 with one line naming the file."""
    rc = main(["identify", "--log", str(tmp_path / "nope.csv")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "nope.csv" in err[0]


def test_url_and_log_together_are_refused(capsys):
    """GIVEN both a URL and --log WHEN run THEN exit 2 with one line."""
    rc = main(["identify", "udpin://127.0.0.1:1", "--log", "x.csv"])
    assert rc == 2 and "not both" in capsys.readouterr().err


def test_amplitude_beyond_its_limit_is_refused_before_connecting(capsys):
    """GIVEN --amplitude 0.2 (limit 0.10) WHEN run THEN exit 2 naming the limit, no flight."""
    with pytest.raises(SystemExit) as exc:  # argparse refuses the value itself
        main(["identify", "udpin://127.0.0.1:1", "--amplitude", "0.2"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "0.1" in err
