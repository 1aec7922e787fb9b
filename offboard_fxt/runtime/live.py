"""Foxglove live view: the flight's channels served over a Foxglove WebSocket while it flies.

The control loop only appends each log row to a short buffer (:meth:`LiveView.__call__`: one
``deque.append``, no lock, no I/O, no encoding); a publisher thread takes the newest row from it
at most :data:`RATE_HZ` times a second (wall time) and encodes and sends it with the Foxglove SDK
(``foxglove-sdk``), yielding the interpreter between messages. Rows that arrive faster (a plant
at x5) are dropped, never queued, and the SDK drops a slow client's oldest messages: nothing
the loop does waits for a viewer, and the viewer's share of the CPU is bounded. The channels are those of ``flight.mcap``
(:mod:`offboard_fxt.runtime.channels`), plus the mission's whole reference path, sent again
every second so a viewer that connects late sees it.
"""

from __future__ import annotations

import collections
import json
import logging
import threading
import time

import numpy as np

from offboard_fxt.errors import UserError
from offboard_fxt.runtime import channels as ch

_log = logging.getLogger(__name__)

DEFAULT_PORT = 8765
"""Foxglove's usual WebSocket port (``--foxglove`` without a number)."""

BUFFER_ROWS = 16
"""Rows held for the publisher; beyond this the oldest are dropped (a viewer never slows the loop)."""

BACKLOG_MESSAGES = 256
"""Messages the SDK holds per client before it drops that client's oldest."""

RATE_HZ = 60.0
"""Most rows published per second of wall time (a real vehicle's 30-50 Hz pass whole)."""

_PATH_EVERY_S = 1.0


def _import_foxglove():
    try:
        import foxglove
    except ImportError:
        raise UserError("--foxglove needs the Foxglove SDK: pip install 'offboard-fxt[live]'") from None
    return foxglove


class LiveView:
    """A Foxglove WebSocket server publishing a flight's rows, off the control loop.

    Parameters
    ----------
    port : int
        TCP port to listen on (0 picks a free one; see :attr:`port`).
    host : str
        Address to bind (default loopback only).
    reference_path_enu_m : array (N, 3), optional
        The mission's reference positions [m], ENU, relative to the arming position.

    Raises
    ------
    UserError
        If ``foxglove-sdk`` is not installed or the port cannot be bound.
    """

    def __init__(self, port: int = DEFAULT_PORT, host: str = "127.0.0.1", reference_path_enu_m=None) -> None:
        foxglove = _import_foxglove()
        self._ctx = foxglove.Context()
        try:
            self._server = foxglove.start_server(name="offboard-fxt", host=host, port=port,
                                                 context=self._ctx, message_backlog_size=BACKLOG_MESSAGES)
        except Exception as exc:  # the SDK reports a bound port as a RuntimeError of its own
            raise UserError(f"--foxglove: cannot serve on {host}:{port} ({exc})") from None
        self.host = host
        self._channels = {
            topic: foxglove.Channel(topic, schema=foxglove.Schema(name=name, encoding="jsonschema", data=schema),
                                    message_encoding="json", context=self._ctx)
            for topic, name, schema in ch.channel_table()
        }
        self._path = None if reference_path_enu_m is None else np.asarray(reference_path_enu_m, dtype=float)
        self._buf: collections.deque = collections.deque(maxlen=BUFFER_ROWS)
        self.received = 0
        """Rows handed over by the loop."""
        self.published = 0
        """Rows the publisher sent (``received - published`` were dropped or are pending)."""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="foxglove-live", daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return self._server.port

    @property
    def url(self) -> str:
        """``ws://HOST:PORT`` to open in Foxglove (Open connection, Foxglove WebSocket)."""
        return f"ws://{self.host}:{self.port}"

    def __call__(self, row: dict) -> None:
        """Hand one log row to the publisher (the control loop's only cost: never blocks)."""
        self.received += 1
        self._buf.append(row)

    def _run(self) -> None:
        last_path = -float("inf")
        t_row = 0.0
        while not self._stop.is_set():
            try:
                now = time.monotonic()
                if self._path is not None and now - last_path >= _PATH_EVERY_S:
                    last_path = now
                    ns = ch.log_time_ns(t_row)
                    self._channels[ch.SCENE_PATH].log(_json(ch.path_message(self._path, t_row)), log_time=ns)
                row = None
                while self._buf:  # the newest row; older ones are dropped
                    row = self._buf.popleft()
                if row is not None:
                    ns = ch.log_time_ns(row.get("t_s"))
                    t_row = ns * 1e-9
                    for topic, msg in ch.row_messages(row):
                        self._channels[topic].log(_json(msg), log_time=ns)
                        # hand the interpreter back between messages, so a state arriving for
                        # the loop waits for at most one message's encoding
                        time.sleep(0)
                    self.published += 1
            except Exception:  # a viewer must never take the flight down; say so once
                _log.warning("live view: publishing failed; stopped", exc_info=True)
                return
            self._stop.wait(1.0 / RATE_HZ)

    def close(self) -> None:
        """Stop publishing and close the server (idempotent)."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        try:
            self._server.stop()
        except Exception:  # already stopped
            pass
        _log.info("live view: %d rows received, %d published", self.received, self.published)

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _json(msg: dict) -> bytes:
    return json.dumps(msg).encode()


def add_arguments(p) -> None:
    """Add ``--foxglove [PORT]`` and ``--foxglove-host`` to a ``fly`` or ``demo`` parser."""
    from offboard_fxt.cliargs import port

    p.add_argument("--foxglove", nargs="?", const=DEFAULT_PORT, default=None, type=port, metavar="PORT",
                   help=f"serve the flight live to Foxglove on this port (default {DEFAULT_PORT}; "
                        "needs the 'live' extra): open ws://HOST:PORT in Foxglove")
    p.add_argument("--foxglove-host", default="127.0.0.1", metavar="HOST",
                   help="address the live view listens on (0.0.0.0: every interface)")


def from_args(args, plan) -> LiveView | None:
    """The live view ``args`` ask for (``--foxglove``), serving ``plan``'s reference path, or None."""
    if getattr(args, "foxglove", None) is None:
        return None
    path = ch.sample_path(plan.make_trajectory(0.0))
    return LiveView(args.foxglove, host=args.foxglove_host, reference_path_enu_m=path)
