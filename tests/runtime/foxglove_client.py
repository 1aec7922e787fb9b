"""A Foxglove WebSocket client as a viewer is one: connects, subscribes to every channel the
server advertises, and counts what arrives (the ``websockets`` library, in a thread).

Protocol: the server sends ``serverInfo`` and ``advertise`` as JSON text; the client sends
``subscribe``; each message then arrives as a binary frame: opcode 1, uint32 subscription id,
uint64 log time [ns], payload (here JSON).
"""

from __future__ import annotations

import json
import struct
import threading
import time
from collections import defaultdict


class LiveClient(threading.Thread):
    """Watch ``ws://127.0.0.1:PORT`` until :meth:`stop` (retrying the connection until it is up).

    Attributes
    ----------
    topics : dict of int -> (topic, schema name)
        Advertised channels.
    counts : dict of str -> int
        Messages received per topic.
    messages : dict of str -> list of dict
        Decoded messages per topic.
    log_times_ns : dict of str -> list of int
        Log times of the messages received per topic.
    """

    def __init__(self, port: int, connect_timeout_s: float = 30.0) -> None:
        super().__init__(daemon=True)
        self.url = f"ws://127.0.0.1:{port}"
        self.connect_timeout_s = connect_timeout_s
        self.topics: dict[int, tuple[str, str]] = {}
        self.counts: dict[str, int] = defaultdict(int)
        self.messages: dict[str, list[dict]] = defaultdict(list)
        self.log_times_ns: dict[str, list[int]] = defaultdict(list)
        self.connected = threading.Event()
        self.error: BaseException | None = None
        self._halt = threading.Event()

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=5)

    def run(self) -> None:
        from websockets.sync.client import connect

        deadline = time.monotonic() + self.connect_timeout_s
        while not self._halt.is_set():
            try:
                ws = connect(self.url, subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"],
                             open_timeout=2)
                break
            except OSError:
                if time.monotonic() > deadline:
                    self.error = TimeoutError(f"no live view at {self.url}")
                    return
                time.sleep(0.1)
        else:
            return
        with ws:
            self.connected.set()
            while not self._halt.is_set():
                try:
                    m = ws.recv(timeout=0.2)
                except TimeoutError:
                    continue
                except Exception:  # the server closed at the end of the flight
                    return
                if isinstance(m, str):
                    d = json.loads(m)
                    if d.get("op") == "advertise":
                        subs = []
                        for c in d["channels"]:
                            self.topics[c["id"]] = (c["topic"], c.get("schemaName", ""))
                            subs.append({"id": c["id"], "channelId": c["id"]})
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif m and m[0] == 1:
                    sid, ns = struct.unpack_from("<IQ", m, 1)
                    topic = self.topics.get(sid, ("?", ""))[0]
                    self.counts[topic] += 1
                    self.log_times_ns[topic].append(ns)
                    self.messages[topic].append(json.loads(m[13:]))
