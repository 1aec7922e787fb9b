"""Run ``sitl-plant`` as a subprocess on free loopback ports (for ``demo``, tests and benchmarks)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from offboard_fxt.errors import UserError
from offboard_fxt.ports import PortInUse, in_use_message, port_is_bound


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A currently free loopback port (UDP by default)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when the parent dies (Linux ``PR_SET_PDEATHSIG``), so a
    plant in its own session is not left running if the runtime is killed outright."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass  # not Linux: stop() still ends the plant on every normal exit


def _local_port(mavlink_url: str) -> tuple[str, int] | None:
    """(``udp`` or ``tcp``, port) the plant binds for a ``--mavlink`` URL, None when it binds none
    of its own (udpout, serial) or the URL is not one of the plant's forms."""
    parts = mavlink_url.split(":")
    try:
        if parts[0] == "udp" and len(parts) == 4:
            return "udp", int(parts[1])
        if parts[0] in ("udpin", "tcpin") and len(parts) == 3:
            return parts[0][:3], int(parts[2])
    except ValueError:
        return None
    return None


class PlantProcess:
    """``sitl-plant`` in a child process; a context manager that always stops it.

    The plant runs in its own session (process group): a Ctrl-C in the terminal (which signals
    the whole foreground group) or ``timeout``'s SIGTERM reaches only the runtime, which then lands
    the vehicle the plant is still flying; the plant is stopped by :meth:`stop` afterwards.

    Parameters
    ----------
    mavlink_url : str
        The plant's ``--mavlink`` URL.
    args : list of str
        Further plant arguments (``--speed``, ``--disturbance`` ...).
    log_file : Path, optional
        Where the plant's stdout/stderr go (default: a temporary file).
    """

    def __init__(self, mavlink_url: str, args: list[str] | None = None, log_file: Path | None = None):
        self.cmd = [sys.executable, "-c", "import sys; from sitl_plant.cli import main; sys.exit(main())",
                    "--mavlink", mavlink_url, *(args or [])]
        self.log_file = log_file
        self.mavlink_url = mavlink_url
        self.proc: subprocess.Popen | None = None
        self._out = None
        self._stopping = False

    def start(self, ready_timeout_s: float = 60.0) -> PlantProcess:
        """Start the plant and wait until it has opened its port.

        Parameters
        ----------
        ready_timeout_s : float
            Longest wait for the plant's socket [wall s] (its first start compiles its kernels).

        Raises
        ------
        UserError
            If the plant exits before it is up (bad arguments: its own message is shown), or does
            not open its port within ``ready_timeout_s``.
        """
        bound = _local_port(self.mavlink_url)
        held = port_is_bound(*bound) if bound is not None else None
        if held:
            # someone else's socket: the plant would refuse the port, and the wait below would
            # take that socket for the plant's
            parts = self.mavlink_url.split(":")
            host = parts[1] if parts[0] in ("udpin", "tcpin") else "127.0.0.1"
            raise PortInUse(in_use_message(bound[0], host, bound[1], "sitl-plant"))
        if held is None:
            bound = None  # no /proc/net: only the short wait for an early exit
        if self.log_file is None:
            # a file, never a pipe: the plant's status line would fill an unread pipe and block it
            self.log_file = Path(tempfile.mkdtemp(prefix="sitl-plant-")) / "plant.log"
        self.log_file.parent.mkdir(parents=True, exist_ok=True)
        self._out = open(self.log_file, "w")  # noqa: SIM115 - closed in stop()
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(
            self.cmd, stdout=self._out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
            start_new_session=True, preexec_fn=_die_with_parent,
        )
        deadline = time.monotonic() + (ready_timeout_s if bound else 0.2)
        while True:
            time.sleep(0.05)
            if self.proc.poll() is not None:
                msg = self.last_message()
                self._close_out()
                raise UserError(f"sitl-plant exited at start (code {self.proc.returncode}): {msg}")
            if bound is not None and port_is_bound(*bound):
                return self
            if time.monotonic() > deadline:
                if bound is None:
                    return self
                self.stop()
                raise UserError(f"sitl-plant did not open {bound[0]} port {bound[1]} within "
                                f"{ready_timeout_s:g} s (its output: {self.log_file})")

    def last_message(self) -> str:
        """The last line the plant wrote (its error, when it exited), or ``no message``."""
        if self._out is not None and not self._out.closed:
            self._out.flush()
        try:
            err = self.log_file.read_text(errors="replace").strip()
        except OSError:
            err = ""
        return err.splitlines()[-1].strip() if err else "no message"

    def exited_early(self) -> str | None:
        """One line when the plant has ended by itself (before :meth:`stop`), else None."""
        if self.proc is None or self.proc.poll() is None or self._stopping:
            return None
        return f"sitl-plant exited (code {self.proc.returncode}): {self.last_message()}"

    def _close_out(self) -> None:
        if self._out is not None and not self._out.closed:
            self._out.close()

    def stop(self, timeout_s: float = 5.0) -> int | None:
        """Stop the plant (SIGINT, then SIGTERM, then kill); return its exit code."""
        p = self.proc
        if p is None:
            return None
        self._stopping = True
        if p.poll() is None:
            for sig in (signal.SIGINT, signal.SIGTERM):
                p.send_signal(sig)
                try:
                    p.wait(timeout_s)
                    break
                except subprocess.TimeoutExpired:
                    continue
            else:
                p.kill()
                p.wait(timeout_s)
        self._close_out()
        return p.returncode

    def __enter__(self) -> PlantProcess:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
