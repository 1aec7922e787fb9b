"""``flight.mcap``: the flight log as an MCAP file (Foxglove, PlotJuggler), beside ``flight.csv``.

Same rows, same values: each row of ``flight.csv`` becomes one message on every channel of
:mod:`offboard_fxt.runtime.channels` (the log's columns in time-series channels, the vehicle,
the reference and the thrust vector as Foxglove well-known types), stamped with the vehicle's
time, all messages of a row sharing its row number as their sequence; the reference flown is
drawn once, as a line. The configuration (``flight.meta.json``) is the ``flight.meta`` metadata
record.

The file is written from ``flight.csv`` when the log closes, not tick by tick: encoding a row's
dozen messages costs about ten times the CSV row, which the control loop must not pay. A flight
whose process was killed keeps its CSV; ``python -m offboard_fxt.runtime.mcaplog DIR`` writes
the MCAP of any log afterwards (older logs included).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from offboard_fxt.runtime import channels as ch

MCAP_NAME = "flight.mcap"
"""File name of the MCAP log, beside ``flight.csv``."""

META_RECORD = "flight.meta"
"""Name of the metadata record holding ``flight.meta.json`` (key ``json``)."""

_PATH_POINTS_MAX = 4000


def write_mcap(csv_path, mcap_path=None, modes=None) -> Path:
    """Write the MCAP file of a flight log.

    Parameters
    ----------
    csv_path : str or Path
        ``flight.csv`` or its directory.
    mcap_path : str or Path, optional
        Output (default ``flight.mcap`` beside the CSV). Written to a temporary name and renamed,
        so an interrupted write never leaves a partial file under this name.
    modes : sequence of (int, str), optional
        The autopilot's mode from a row on: ``(row index, mode name)`` at each change.

    Returns
    -------
    Path
        The file written.
    """
    from mcap.writer import CompressionType, Writer

    from offboard_fxt.runtime.flightlog import dumps_strict, read_log

    src = Path(csv_path)
    if src.is_dir():
        src = src / "flight.csv"
    out = Path(mcap_path) if mcap_path is not None else src.with_name(MCAP_NAME)
    config, cols = read_log(src)
    meta_file = src.with_name(src.stem + ".meta.json")  # flight.csv -> flight.meta.json
    meta = json.loads(meta_file.read_text()) if meta_file.exists() else {"config": config}
    names = list(cols)
    n = len(cols["t_s"]) if "t_s" in cols else 0
    mode_at = _modes_per_row(modes or (), n)
    part = out.with_name(out.name + ".part")
    try:
        with part.open("wb") as f:
            w = Writer(f, compression=CompressionType.ZSTD)
            w.start(profile="", library="offboard-fxt")
            ids = {}
            for topic, schema_name, schema in ch.channel_table():
                ids[topic] = w.register_channel(topic, "json", w.register_schema(schema_name, "jsonschema", schema))
            w.add_metadata(META_RECORD, {"json": dumps_strict(meta)})
            columns = [cols[c] for c in names]
            for i in range(n):
                row = {c: col[i] for c, col in zip(names, columns, strict=True)}
                row["mode"] = mode_at[i]
                ns = ch.log_time_ns(row["t_s"])
                for topic, msg in ch.row_messages(row):
                    w.add_message(ids[topic], log_time=ns, data=json.dumps(msg).encode(), publish_time=ns,
                                  sequence=i)
            ref = np.column_stack([cols.get(k, np.full(n, math.nan)) for k in ("xd_m", "yd_m", "zd_m")])
            flown = np.all(np.isfinite(ref), axis=1)
            if n and flown.any():
                pts = ref[flown][:: max(1, int(flown.sum()) // _PATH_POINTS_MAX)]
                t0 = float(cols["t_s"][np.argmax(flown)])
                ns = ch.log_time_ns(t0)
                w.add_message(ids[ch.SCENE_PATH], log_time=ns, publish_time=ns, sequence=n,
                              data=json.dumps(ch.path_message(pts, t0)).encode())
            w.finish()
        part.replace(out)
    finally:
        part.unlink(missing_ok=True)
    return out


def _modes_per_row(modes, n: int) -> list[str]:
    out = [""] * n
    changes = sorted((int(i), str(m)) for i, m in modes)
    for k, (i, m) in enumerate(changes):
        end = changes[k + 1][0] if k + 1 < len(changes) else n
        out[max(i, 0):max(end, 0)] = [m] * max(0, min(end, n) - max(i, 0))
    return out


def read_mcap(path) -> tuple[dict, dict[str, np.ndarray]]:
    """Read ``flight.mcap`` into the columns :func:`~offboard_fxt.runtime.flightlog.read_log`
    returns for ``flight.csv``.

    Parameters
    ----------
    path : str or Path
        ``flight.mcap``.

    Returns
    -------
    config : dict
        The configuration (``flight.meta`` record).
    columns : dict of str -> ndarray
        One entry per row: numeric fields as float arrays (null = NaN); ``phase``, ``segment``
        and ``mode`` as strings.

    Raises
    ------
    ValueError
        If the file is not a readable MCAP file.
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    series = {topic for topic, _, _ in ch.TIME_SERIES} | {ch.OTHER_TOPIC}
    rows: dict[int, dict] = {}
    config: dict = {}
    with Path(path).open("rb") as f:
        try:
            reader = make_reader(f)
            for _, _, message in reader.iter_messages(topics=sorted(series), log_time_order=False):
                rows.setdefault(message.sequence, {}).update(json.loads(message.data))
            for rec in reader.iter_metadata():
                if rec.name == META_RECORD:
                    config = json.loads(rec.metadata["json"]).get("config", {})
        except (McapError, EOFError, KeyError, ValueError) as exc:
            raise ValueError(f"not a readable MCAP file ({exc or type(exc).__name__})") from exc
    ordered = [rows[k] for k in sorted(rows)]
    names = list(dict.fromkeys(k for r in ordered for k in r))
    cols: dict[str, np.ndarray] = {}
    for name in names:
        vals = [r.get(name) for r in ordered]
        if name in ("phase", "segment", "mode"):
            cols[name] = np.array(["" if v is None else str(v) for v in vals], dtype=object)
        else:
            cols[name] = np.array([math.nan if v is None else float(v) for v in vals])
    return config, cols


def main(argv=None) -> int:
    """``python -m offboard_fxt.runtime.mcaplog LOG...``: write ``flight.mcap`` beside each log."""
    from offboard_fxt.errors import UserError

    args = sys.argv[1:] if argv is None else argv
    if not args:
        print("usage: python -m offboard_fxt.runtime.mcaplog flight.csv|DIR ...", file=sys.stderr)
        return 2
    for a in args:
        src = Path(a)
        try:
            out = write_mcap(src, None if src.is_dir() or src.name == "flight.csv" else src.with_suffix(".mcap"))
        except (OSError, ValueError, UserError) as exc:
            print(f"offboard-fxt: error: {a}: {exc}", file=sys.stderr)
            return 2
        print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
