"""User-facing errors: printed as one line by the CLI, exit code 2, never a traceback."""

from __future__ import annotations


class UserError(Exception):
    """An error caused by the user's input (file, flag, URL); the message is the whole story."""

    exit_code = 2


class ConfigError(UserError):
    """A configuration file is invalid.

    Parameters
    ----------
    file : str
        Path of the file.
    where : str
        Line (``"line 12"``) or JSON path (``"segments[2].speed_m_s"``) of the problem.
    message : str
        What was expected and what was found.
    """

    def __init__(self, file: str, where: str, message: str) -> None:
        self.file, self.where, self.message = file, where, message
        loc = f"{file}: {where}: " if where else f"{file}: "
        super().__init__(loc + message)

    def __reduce__(self):
        # Rebuilt from its three parts, so it survives pickling (process pools, Dask workers).
        return (type(self), (self.file, self.where, self.message))


class FlightError(UserError):
    """A flight step failed (timeout, refusal); the vehicle has been left held or landed."""

    exit_code = 3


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
