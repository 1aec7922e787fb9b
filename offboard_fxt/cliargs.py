"""argparse value types shared by the ``offboard-fxt`` and ``sitl-plant`` command lines.

Each raises ``argparse.ArgumentTypeError``, which argparse turns into one line and exit code 2.
Every numeric option of both command lines is a :class:`Number` (or :func:`port`): bounded above
and below, so nothing the machine or the physics cannot honour reaches a flight or a simulation.
An option that sets the same quantity as a file field takes the field's own bounds
(:meth:`Number.of` a :class:`~offboard_fxt.fieldspec.FieldSpec`), so the command line and the
files accept exactly the same values.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

SEED_MAX = 2**32 - 1
"""Largest random seed (the range every generator of numpy and the plant accepts alike)."""


class Number:
    """A finite number (or integer) within inclusive or strict bounds, as an argparse type.

    Parameters
    ----------
    lo, hi : float
        Bounds (both required: every option is bounded).
    lo_open, hi_open : bool
        Strict bounds (``lo < value``, ``value < hi``).
    unit : str
        Unit named in the message.
    integer : bool
        Accept integers only.
    """

    def __init__(self, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False,
                 unit: str = "", integer: bool = False) -> None:
        self.lo, self.hi, self.lo_open, self.hi_open = float(lo), float(hi), lo_open, hi_open
        self.unit, self.integer = unit, integer
        self.__name__ = "integer" if integer else "number"  # argparse names the type by this

    @classmethod
    def of(cls, spec, *, integer: bool = False) -> Number:
        """The bounds of a :class:`~offboard_fxt.fieldspec.FieldSpec` (its minimum or strict
        minimum, its maximum or strict maximum and its unit)."""
        lo_open = spec.minimum is None
        hi_open = spec.maximum is None
        lo = spec.exclusive_minimum if lo_open else spec.minimum
        hi = spec.exclusive_maximum if hi_open else spec.maximum
        if lo is None or hi is None:
            raise ValueError(f"{spec.name}: a command-line option needs a field bounded both ways")
        unit = spec.unit if spec.unit not in ("", "-") else ""
        return cls(lo, hi, lo_open=lo_open, hi_open=hi_open, unit=unit, integer=integer)

    def range_text(self) -> str:
        """``0 < value <= 10 [Hz]``."""
        def g(x):
            return f"{int(x)}" if self.integer else f"{x:g}"
        text = (f"{g(self.lo)} {'<' if self.lo_open else '<='} value "
                f"{'<' if self.hi_open else '<='} {g(self.hi)}")
        return text + (f" [{self.unit}]" if self.unit else "")

    def contains(self, v: float) -> bool:
        """True when ``v`` is within the bounds."""
        return ((v > self.lo if self.lo_open else v >= self.lo)
                and (v < self.hi if self.hi_open else v <= self.hi))

    def __call__(self, text: str):
        kind = "an integer" if self.integer else "a number"
        try:
            v = int(text) if self.integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected {kind} {self.range_text()}, found {text[:40]!r}") from None
        if not (self.integer or math.isfinite(v)) or not self.contains(v):
            raise argparse.ArgumentTypeError(f"expected {kind} {self.range_text()}, found {text[:40]!r}")
        return v

    def __repr__(self) -> str:
        return f"Number({self.range_text()})"

    @classmethod
    def later(cls, bounds: Callable[[], Number]) -> Number:
        """A Number whose bounds are ``bounds()``, looked up the first time the option is given or
        its help is shown: a command line can then bound an option by a module that loads numpy
        (the mission tables, the plant's airframes) without loading it to parse an option it was
        not given.

        Parameters
        ----------
        bounds : callable
            Returns the :class:`Number` to behave as (called once).
        """
        return _Later(bounds)


class _Later(Number):
    """:meth:`Number.later`: the bounds' attributes read from ``bounds()`` at their first use."""

    _BOUNDS = ("lo", "hi", "lo_open", "hi_open", "unit", "integer")

    def __init__(self, bounds: Callable[[], Number]) -> None:  # not Number.__init__: no bounds yet
        self._bounds = bounds
        self.__name__ = "number"  # argparse's name of the type, before the bounds are known

    def __getattr__(self, name: str):
        if name not in self._BOUNDS:
            raise AttributeError(name)
        n = self._bounds()
        for k in self._BOUNDS:
            setattr(self, k, getattr(n, k))
        self.__name__ = n.__name__
        return getattr(self, name)


seed = Number(0, SEED_MAX, integer=True)
"""A random seed 0..2**32-1."""


def finite(text: str) -> float:
    """A finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, found {text[:40]!r}") from None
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
