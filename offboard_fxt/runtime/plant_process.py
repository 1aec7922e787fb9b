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
        self.proc: subprocess.Popen | None = None
        self._out = None

    def start(self) -> PlantProcess:
        """Start the plant; raise UserError if it exits at once (bad arguments)."""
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
        time.sleep(0.2)
        if self.proc.poll() is not None:
            self._out.flush()
            err = self.log_file.read_text().strip()
            raise UserError(f"sitl-plant exited at start (code {self.proc.returncode}): "
                            f"{err.splitlines()[-1] if err else 'no message'}")
        return self

    def stop(self, timeout_s: float = 5.0) -> int | None:
        """Stop the plant (SIGINT, then SIGTERM, then kill); return its exit code."""
        p = self.proc
        if p is None:
            return None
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
        if self._out is not None:
            self._out.close()
        return p.returncode

    def __enter__(self) -> PlantProcess:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
