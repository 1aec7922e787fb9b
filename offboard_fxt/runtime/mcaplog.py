"""``flight.mcap``: the flight log as an MCAP file (Foxglove, PlotJuggler), beside ``flight.csv``.

Same rows, same values: each row becomes one message on every channel of
:mod:`offboard_fxt.runtime.channels` (the log's columns in time-series channels, the vehicle,
the reference and the thrust vector as Foxglove well-known types), stamped with the vehicle's
time, all messages of a row sharing its row number as their sequence. The configuration is the
``flight.meta`` metadata record; the reference flown is drawn once, as a line, when the log is
closed. Chunks are small and flushed as the flight goes, so a crash loses at most the last one.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import numpy as np

from offboard_fxt.runtime import channels as ch

_log = logging.getLogger(__name__)

MCAP_NAME = "flight.mcap"
"""File name of the MCAP log, beside ``flight.csv``."""

META_RECORD = "flight.meta"
"""Name of the metadata record holding ``flight.meta.json`` (key ``json``)."""

_CHUNK_BYTES = 64 * 1024
_PATH_POINTS_MAX = 4000


class McapLog:
    """Writes ``flight.mcap`` row by row.

    Parameters
    ----------
    path : Path
        File to write.
    meta : dict
        The log's sidecar content (format, columns, configuration), stored as metadata.

    Raises
    ------
    OSError
        If the file cannot be created.
    """

    def __init__(self, path: Path, meta: dict) -> None:
        from mcap.writer import CompressionType, Writer

        from offboard_fxt.runtime.flightlog import dumps_strict

        self.path = Path(path)
        self.error: str | None = None
        self._f = self.path.open("wb")
        self._w = Writer(self._f, chunk_size=_CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._w.start(profile="", library="offboard-fxt")
        self._ids: dict[str, int] = {}
        for topic, schema_name, schema in ch.channel_table():
            sid = self._w.register_schema(schema_name, "jsonschema", schema)
            self._ids[topic] = self._w.register_channel(topic, "json", sid)
        self._w.add_metadata(META_RECORD, {"json": dumps_strict(meta)})
        self.rows = 0
        self._ref: list[tuple[float, float, float]] = []
        self._t0 = math.nan

    def row(self, values: dict) -> None:
        """Append one tick (every channel); after a write error, nothing."""
        if self.error is not None:
            return
        try:
            ns = ch.log_time_ns(values.get("t_s"))
            for topic, msg in ch.row_messages(values):
                self._w.add_message(self._ids[topic], log_time=ns, data=json.dumps(msg).encode(),
                                    publish_time=ns, sequence=self.rows)
            self.rows += 1
            ref = (values.get("xd_m"), values.get("yd_m"), values.get("zd_m"))
            if all(isinstance(v, float) and math.isfinite(v) for v in ref):
                self._ref.append(ref)
                if math.isnan(self._t0):
                    self._t0 = float(values["t_s"])
            if self.rows % 50 == 0:
                self._f.flush()
        except OSError as exc:
            self.error = f"flight log {self.path}: write failed ({exc.strerror or exc}); MCAP logging stopped"
            _log.warning("%s", self.error)

    def close(self) -> None:
        """Draw the reference flown, write the index and close (idempotent; errors reported)."""
        if self._f.closed:
            return
        try:
            if self.error is None:
                if self._ref:
                    pts = np.asarray(self._ref)[:: max(1, len(self._ref) // _PATH_POINTS_MAX)]
                    ns = ch.log_time_ns(self._t0)
                    self._w.add_message(self._ids[ch.SCENE_PATH], log_time=ns, publish_time=ns,
                                        data=json.dumps(ch.path_message(pts, self._t0)).encode(),
                                        sequence=self.rows)
                self._w.finish()
        except OSError as exc:
            self.error = f"flight log {self.path}: write failed ({exc.strerror or exc})"
            _log.warning("%s", self.error)
        finally:
            try:
                self._f.close()
            except OSError:
                pass  # already reported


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
        and ``mode`` as strings. A file cut short (the flight was killed) is read up to its
        last complete chunk.
    """
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader

    series = {topic for topic, _, _ in ch.TIME_SERIES} | {ch.OTHER_TOPIC}
    rows: dict[int, dict] = {}
    config: dict = {}
    with Path(path).open("rb") as f:
        reader = NonSeekingReader(f)
        try:
            for _, channel, message in reader.iter_messages(log_time_order=False):
                if channel.topic in series:
                    rows.setdefault(message.sequence, {}).update(json.loads(message.data))
        except (McapError, EOFError, ValueError) as exc:
            if not rows:
                raise ValueError(f"not a readable MCAP file ({exc})") from exc
        f.seek(0)
        try:
            for rec in NonSeekingReader(f).iter_metadata():
                if rec.name == META_RECORD:
                    config = json.loads(rec.metadata["json"]).get("config", {})
        except (McapError, EOFError, ValueError):
            pass  # a file cut short may lack its metadata; the rows are what matter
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
