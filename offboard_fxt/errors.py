"""User-facing errors: printed as one line by the CLI, never a traceback. Exit codes: 2 bad input,
3 a failed flight, 4 a crashed flight, 128 + N a flight stopped by signal N."""

from __future__ import annotations

import re
from dataclasses import dataclass


class UserError(Exception):
    """An error caused by the user's input (file, flag, URL); the message is the whole story."""

    exit_code = 2


@dataclass(frozen=True)
class Location:
    """Where in a configuration file a problem is.

    Attributes
    ----------
    file : str
        Path of the file.
    line : int or None
        1-based line (None when the format has none, e.g. a JSON path into a .plan).
    path : str
        Field path (``"segments[2].speed_m_s"``), or a source anchor such as a QGC item.
    """

    file: str
    line: int | None = None
    path: str = ""

    def __str__(self) -> str:
        parts = ([f"line {self.line}"] if self.line is not None else []) + ([self.path] if self.path else [])
        return ": ".join(parts)

    @classmethod
    def parse(cls, file: str, text: str) -> Location:
        """From the text form ``"line 12: a.b"``, ``"line 12"`` or ``"a.b"``."""
        m = re.match(r"line (\d+)(?:: (.*))?$", text or "", re.S)
        if m:
            return cls(file, int(m.group(1)), m.group(2) or "")
        return cls(file, None, text or "")


class ConfigError(UserError):
    """A configuration file is invalid.

    Parameters
    ----------
    file : str
        Path of the file.
    where : Location or str
        Line and field path of the problem; a string (``"line 12: segments[2].speed_m_s"``,
        ``"segments[2]"``) is read into a :class:`Location`.
    message : str
        What was expected and what was found.

    Attributes
    ----------
    where : Location
        The structured location (``where.line``, ``where.path``); ``str(where)`` is its text.
    """

    def __init__(self, file: str, where: Location | str, message: str) -> None:
        if not isinstance(where, Location):
            where = Location.parse(file, where)
        self.file, self.where, self.message = file, where, message
        text = str(where)
        loc = f"{file}: {text}: " if text else f"{file}: "
        super().__init__(loc + message)

    def __reduce__(self):
        # Rebuilt from its three parts, so it survives pickling (process pools, Dask workers).
        return (type(self), (self.file, self.where, self.message))


class FlightError(UserError):
    """A flight step failed (timeout, refusal); the vehicle has been left held or landed."""

    exit_code = 3


class FlightCrashed(FlightError):
    """The vehicle crashed (tipped over, or its autopilot reported a crash); exit code 4.

    Parameters
    ----------
    message : str
        What was seen (``crashed: tilted 92 deg at 0.05 m for 0.3 s (tipped over)``).
    metrics : dict, optional
        The flight's measurements up to the crash (the in-process flight's metrics).
    """

    exit_code = 4

    def __init__(self, message: str, metrics: dict | None = None) -> None:
        super().__init__(message)
        self.metrics = metrics

    def __reduce__(self):
        return (type(self), (str(self), self.metrics))


class FlightInterrupted(FlightError):
    """The user stopped the flight with SIGINT or SIGTERM; the vehicle was landed, held or never armed.

    The exit code is the shell's for a signal: 128 + the signal number (130 for SIGINT, 143 for
    SIGTERM).

    Parameters
    ----------
    message : str
        What was done (``interrupted by SIGINT: landed and disarmed``).
    signum : int
        The signal received (the last one, after a second Ctrl-C).
    """

    def __init__(self, message: str, signum: int) -> None:
        super().__init__(message)
        self.signum = int(signum)
        self.exit_code = 128 + self.signum

    def __reduce__(self):
        return (type(self), (str(self), self.signum))
