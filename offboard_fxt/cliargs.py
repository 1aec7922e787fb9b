"""argparse value types shared by the ``offboard-fxt`` and ``sitl-plant`` command lines.

Each raises ``argparse.ArgumentTypeError``, which argparse turns into one line and exit code 2.
"""

from __future__ import annotations

import argparse
import math


def finite(text: str) -> float:
    """A finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, found {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, found {text!r}")
    return v


def positive(text: str) -> float:
    """A finite number > 0."""
    v = finite(text)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, found {text!r}")
    return v


def nonneg(text: str) -> float:
    """A finite number >= 0."""
    v = finite(text)
    if not v >= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, found {text!r}")
    return v


def probability(text: str) -> float:
    """A probability in [0, 1]."""
    v = nonneg(text)
    if v > 1:
        raise argparse.ArgumentTypeError(f"expected a probability in [0, 1], found {text!r}")
    return v


def port(text: str) -> int:
    """A TCP/UDP port number 1..65535."""
    try:
        v = int(text)
    except ValueError:
        v = -1
    if not 0 < v < 65536:
        raise argparse.ArgumentTypeError(f"expected a port 1..65535, found {text!r}")
    return v
