"""Foxglove live view: the flight's channels served over a Foxglove WebSocket while it flies.

The server runs in a process of its own (``python -m offboard_fxt.runtime.live``), so nothing it
does can hold the control loop's interpreter lock. The loop's only cost is handing each log row
to that process, after the setpoint has gone out: the row is pickled and written to a
non-blocking pipe in one atomic write (:meth:`LiveView.__call__`); when the pipe is full (the
publisher is behind) the row is dropped, never queued and never waited for. The publisher sends
a row the moment it arrives (just after the loop's setpoint went out, so its work and the
viewer's fall in the loop's idle time before the next state), at most :data:`RATE_HZ` rows a
second (the others are dropped), with the Foxglove SDK (``foxglove-sdk``), whose server in turn
drops a slow client's oldest messages; it runs at a lower scheduling priority (:data:`NICE`),
so on a busy machine the flight gets the CPU first. The channels are
those of ``flight.mcap`` (:mod:`offboard_fxt.runtime.channels`), plus the mission's whole
reference path, sent again every two seconds so that a viewer connecting late sees it.
"""

from __future__ import annotations

import json
import logging
import os
import pickle
import struct
import subprocess
import sys
import time

from offboard_fxt.errors import UserError

# numpy and the channel table load with the view, not with this module: ``fly`` declares the
# view's options (:func:`add_arguments`) and parses them before it claims the vehicle's port

_log = logging.getLogger(__name__)

DEFAULT_PORT = 8765
"""Foxglove's usual WebSocket port (``--foxglove`` without a number)."""

RATE_HZ = 30.0
"""Most rows published per second of wall time (what a viewer shows smoothly; the rest are dropped)."""

NICE = 10
"""The publisher's scheduling niceness: on a busy machine the flight gets the CPU first."""

BACKLOG_MESSAGES = 256
"""Messages the SDK holds per client before it drops that client's oldest."""

MISSING_SDK = "--foxglove needs the Foxglove SDK: pip install 'offboard-fxt[live]'"

_FRAME = struct.Struct("<I")
_PIPE_ATOMIC = 4096  # POSIX PIPE_BUF: a write up to this size is all or nothing
_PATH_EVERY_S = 2.0


class LiveView:
    """A Foxglove WebSocket server publishing a flight's rows, in its own process.

    Parameters
    ----------
    port : int
        TCP port to listen on (0 picks a free one; see :attr:`port`).
    host : str
        Address to bind (default loopback only).
    reference_path_enu_m : array (N, 3), optional
        The mission's reference positions [m], ENU, relative to the arming position.
    start_timeout_s : float
        Longest wait for the server to listen [s].

    Raises
    ------
    UserError
        If ``foxglove-sdk`` is not installed or the port cannot be bound.
    """

    def __init__(self, port: int = DEFAULT_PORT, host: str = "127.0.0.1", reference_path_enu_m=None,
                 start_timeout_s: float = 30.0) -> None:
        if not _sdk_installed():
            raise UserError(MISSING_SDK)
        self.host = host
        self.received = 0
        """Rows handed over by the loop."""
        self.dropped = 0
        """Rows dropped because the publisher was behind (the pipe was full)."""
        import numpy as np

        path = None if reference_path_enu_m is None else np.asarray(reference_path_enu_m, dtype=float).tolist()
        # its own session: the terminal's Ctrl-C is the flight's to handle, not the viewer's
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "offboard_fxt.runtime.live", host, str(int(port))],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, start_new_session=True)
        try:
            first = self._proc.stdout.readline()
            reply = json.loads(first) if first else {"error": "the live view process exited"}
        except ValueError:
            reply = {"error": f"the live view process said {first!r}"}
        if "error" in reply:
            self._proc.wait(timeout=start_timeout_s)
            raise UserError(reply["error"])
        self.port: int = int(reply["port"])
        """The port the server listens on."""
        data = pickle.dumps(path)
        self._proc.stdin.write(_FRAME.pack(len(data)) + data)  # the path: once, before any row
        self._proc.stdin.flush()
        self._fd = self._proc.stdin.fileno()
        os.set_blocking(self._fd, False)

    @property
    def url(self) -> str:
        """``ws://HOST:PORT`` to open in Foxglove (Open connection, Foxglove WebSocket)."""
        return f"ws://{self.host}:{self.port}"

    def __call__(self, row: dict) -> None:
        """Hand one log row to the publisher: one non-blocking write, or the row is dropped."""
        self.received += 1
        data = pickle.dumps(row, protocol=pickle.HIGHEST_PROTOCOL)
        frame = _FRAME.pack(len(data)) + data
        if len(frame) > _PIPE_ATOMIC:
            self.dropped += 1  # a partial write would cut the stream; a log row is ~1.5 kB
            return
        try:
            os.write(self._fd, frame)
        except (BlockingIOError, BrokenPipeError):
            self.dropped += 1

    def close(self) -> None:
        """Stop the server (idempotent): end of input, then a short wait, then a kill."""
        if self._proc.poll() is None:
            try:
                os.set_blocking(self._fd, True)
                self._proc.stdin.close()
            except OSError:
                pass
            try:
                self._proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        tail = self._proc.stdout.read() if self._proc.stdout else b""
        self._proc.stdout.close()
        _log.info("live view: %d rows handed over, %d dropped at the pipe; publisher: %s",
                  self.received, self.dropped, tail.decode(errors="replace").strip() or "-")

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _sdk_installed() -> bool:
    import importlib.util

    try:
        return importlib.util.find_spec("foxglove") is not None
    except (ImportError, ValueError):  # ValueError: present in sys.modules as None (blocked)
        return False


# --------------------------------------------------------------------------- the publisher process
def _read_frame(stream) -> bytes | None:
    head = stream.read(_FRAME.size)
    if len(head) < _FRAME.size:
        return None
    (n,) = _FRAME.unpack(head)
    data = stream.read(n)
    return data if len(data) == n else None


def _serve(host: str, port: int) -> int:
    """The publisher: serve on ``host:port``, publish rows from stdin until it closes."""
    from offboard_fxt.runtime import channels as ch

    os.nice(NICE)  # the viewer yields to the flight when the cores are busy
    out = sys.stdout
    try:
        import foxglove
    except ImportError:
        out.write(json.dumps({"error": MISSING_SDK}) + "\n")
        return 2
    ctx = foxglove.Context()
    try:
        server = foxglove.start_server(name="offboard-fxt", host=host, port=port, context=ctx,
                                       message_backlog_size=BACKLOG_MESSAGES)
    except Exception as exc:  # the SDK reports a bound port as a RuntimeError of its own
        out.write(json.dumps({"error": f"--foxglove: cannot serve on {host}:{port} ({exc})"}) + "\n")
        return 2
    channels = {topic: foxglove.Channel(topic, schema=foxglove.Schema(name=name, encoding="jsonschema", data=schema),
                                        message_encoding="json", context=ctx)
                for topic, name, schema in ch.channel_table()}
    out.write(json.dumps({"port": server.port}) + "\n")
    out.flush()
    stdin = sys.stdin.buffer
    path_frame = _read_frame(stdin)
    path = pickle.loads(path_frame) if path_frame else None
    counts = {"rows": 0, "published": 0}
    last_row, last_path = -float("inf"), -float("inf")
    # Each row is published the moment it arrives, or dropped: it arrives just after the loop has
    # sent its setpoint, so this work falls in the loop's idle time before the next state, not
    # on a timer of its own that would now and then land in the middle of a control step.
    while (frame := _read_frame(stdin)) is not None:
        counts["rows"] += 1
        now = time.monotonic()
        if now - last_row < 1.0 / RATE_HZ:
            continue
        last_row = now
        row = pickle.loads(frame)
        ns = ch.log_time_ns(row.get("t_s"))
        for topic, msg in ch.row_messages(row):
            channels[topic].log(json.dumps(msg).encode(), log_time=ns)
        counts["published"] += 1
        if path is not None and now - last_path >= _PATH_EVERY_S:
            last_path = now
            channels[ch.SCENE_PATH].log(json.dumps(ch.path_message(path, ns * 1e-9)).encode(), log_time=ns)
    server.stop()
    out.write(f"{counts['rows']} rows received, {counts['published']} published\n")
    out.flush()
    return 0


# --------------------------------------------------------------------------- command line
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
    from offboard_fxt.runtime import channels as ch

    path = ch.sample_path(plan.make_trajectory(0.0), dt_s=0.25)  # a few hundred points
    return LiveView(args.foxglove, host=args.foxglove_host, reference_path_enu_m=path)


if __name__ == "__main__":
    sys.exit(_serve(sys.argv[1], int(sys.argv[2])))
