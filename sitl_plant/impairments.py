"""Link impairments in plant time: latency, jitter, loss and outages, one instance per direction.

A packet entering at plant time ``t`` is dropped when it falls in an outage window or with
probability ``loss``; otherwise it is released at ``t + latency + U(0, jitter)``. Releases never
overtake each other (no reordering) unless ``reorder`` is set.
"""

from __future__ import annotations

import collections
import heapq
import math
import random
from dataclasses import dataclass

from offboard_fxt.errors import UserError


@dataclass(frozen=True)
class ImpairmentSpec:
    """Impairment settings of one direction.

    Attributes
    ----------
    latency_s : float
        Fixed one-way delay [s].
    jitter_s : float
        Extra delay, uniform in [0, jitter_s] [s].
    loss : float
        Drop probability in [0, 1].
    outages : tuple of (start_s, duration_s)
        Blackouts in plant time since boot [s].
    reorder : bool
        Let jittered packets overtake each other.
    """

    latency_s: float = 0.0
    jitter_s: float = 0.0
    loss: float = 0.0
    outages: tuple[tuple[float, float], ...] = ()
    reorder: bool = False

    @property
    def active(self) -> bool:
        """True when any impairment is configured."""
        return bool(self.latency_s or self.jitter_s or self.loss or self.outages)


LATENCY_MAX_MS = 10_000.0
"""Largest one-way latency and jitter of ``--latency-ms`` / ``--jitter-ms`` [ms] (a link 10 s
behind is already far past anything a flight can survive; it is here to test that)."""

OUTAGE_MAX_S = 1e6
"""Latest start and longest duration of an ``--outage`` [plant s]."""


def parse_outage(text: str) -> tuple[float, float]:
    """Parse ``START:DURATION`` (seconds of plant time) for ``--outage``."""
    try:
        a, b = text.split(":")
        s, d = float(a), float(b)
    except ValueError:
        raise UserError(f"--outage {text!r}: expected START:DURATION in seconds, e.g. 20:3") from None
    if not (math.isfinite(s) and math.isfinite(d) and 0 <= s <= OUTAGE_MAX_S
            and 0 < d <= OUTAGE_MAX_S):
        raise UserError(f"--outage {text!r}: START must be in [0, {OUTAGE_MAX_S:g}] s and "
                        f"DURATION in (0, {OUTAGE_MAX_S:g}] s")
    return s, d


class DelayLine:
    """Queue of packets released in plant time according to an :class:`ImpairmentSpec`.

    Parameters
    ----------
    spec : ImpairmentSpec
        Settings.
    seed : int
        Seed of the loss and jitter draws.
    """

    def __init__(self, spec: ImpairmentSpec, seed: int = 1) -> None:
        self.spec = spec
        self._rng = random.Random(seed)
        self._fifo: collections.deque = collections.deque()
        self._heap: list = []
        self._last_release = -math.inf
        self._n = 0
        self.sent = 0
        self.dropped_loss = 0
        self.dropped_outage = 0

    def in_outage(self, t_s: float) -> bool:
        """True during a configured blackout."""
        return any(s <= t_s < s + d for s, d in self.spec.outages)

    def push(self, t_s: float, item) -> bool:
        """Offer ``item`` at plant time ``t_s``; returns False when it was dropped."""
        sp = self.spec
        if sp.outages and self.in_outage(t_s):
            self.dropped_outage += 1
            return False
        if sp.loss and self._rng.random() < sp.loss:
            self.dropped_loss += 1
            return False
        rel = t_s + sp.latency_s + (self._rng.uniform(0.0, sp.jitter_s) if sp.jitter_s else 0.0)
        self.sent += 1
        if sp.reorder:
            self._n += 1
            heapq.heappush(self._heap, (rel, self._n, item))
        else:
            rel = max(rel, self._last_release)
            self._last_release = rel
            self._fifo.append((rel, item))
        return True

    def pop_due(self, t_s: float) -> list:
        """Items whose release time is <= ``t_s``, in release order."""
        out = []
        q = self._fifo
        while q and q[0][0] <= t_s:
            out.append(q.popleft()[1])
        h = self._heap
        while h and h[0][0] <= t_s:
            out.append(heapq.heappop(h)[2])
        return out

    def next_release(self) -> float:
        """Plant time of the next release (inf when empty)."""
        a = self._fifo[0][0] if self._fifo else math.inf
        b = self._heap[0][0] if self._heap else math.inf
        return min(a, b)

    def __len__(self) -> int:
        return len(self._fifo) + len(self._heap)
