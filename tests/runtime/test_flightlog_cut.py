"""A flight log cut mid-row (a full disk writes part of a buffer; a killed process stops mid-line)
is read up to its last whole row, and the writer trims the cut row itself when it can."""

from __future__ import annotations

import math

import numpy as np

from offboard_fxt.runtime.flightlog import COLUMNS, FlightLog, read_log


def _log_with_rows(tmp_path, n=3):
    log = FlightLog(tmp_path / "log", {"mission": "m"})
    for k in range(n):
        log.row({"t_s": 0.1 * k, "phase": "tracking", "x_m": 1.0 + k})
    return log


def test_a_last_line_cut_without_its_line_end_is_left_out_and_the_rows_before_are_read(tmp_path):
    log = _log_with_rows(tmp_path)
    log.close()
    with open(log.csv_path, "a", newline="") as f:
        f.write("0.3,tracking,8.690357208e")  # what a full disk left of the next row
    _, cols = read_log(log.csv_path)
    np.testing.assert_allclose(cols["t_s"], [0.0, 0.1, 0.2])
    assert list(cols["phase"]) == ["tracking"] * 3


def test_after_a_failed_write_the_writer_cuts_the_file_back_to_its_last_whole_row(tmp_path):
    """The OS took part of the buffer before the disk was full: on close the file is trimmed
    to the rows written whole, and it reads as they were."""
    log = _log_with_rows(tmp_path)
    log._f.flush()
    with open(log.csv_path, "ab") as f:
        f.write(b"0.3,tracking,8.69")  # the part of a row the disk took
    log._failed(OSError(28, "No space left on device"))
    log.close()
    assert log.csv_path.read_bytes().endswith(b"\n")
    _, cols = read_log(log.csv_path)
    assert cols["t_s"].size == 3 and math.isclose(cols["t_s"][-1], 0.2)
    assert len(COLUMNS) == len(read_log(log.csv_path)[1])
