"""One port, one owner: exclusive binds and locks, and who holds a port.

A UDP socket bound with ``SO_REUSEADDR`` shares its port with any other socket that sets the
option too (Linux delivers each datagram to one of them), so two programs listening on one
vehicle's port would split its telemetry between them. Every socket the runtime and the plant
bind here takes its port alone; when the port is taken, the error names the process holding it,
read passively from ``/proc/net`` and ``/proc/PID/fd`` (Linux; elsewhere the port is only said to
be in use). A serial device is taken with an exclusive ``flock`` (what pyserial's
``exclusive=True`` takes), so a second program that locks it too is refused, and its holder is
read from ``/proc/locks``.
"""

from __future__ import annotations

import errno
import os
import socket
from pathlib import Path

from offboard_fxt.errors import UserError

_LISTEN = "0A"
"""``st`` of a TCP socket in LISTEN in ``/proc/net/tcp``."""


class PortInUse(UserError):
    """A port another socket holds (exit code 2); the message names the holder where known."""


def _sockets_on(kind: str, port: int) -> list[str] | None:
    """Inodes of the sockets bound to ``port`` (``kind`` ``udp``; ``tcp``: listening only), from
    ``/proc/net``; None where there is no ``/proc/net`` (not Linux)."""
    found: list[str] = []
    seen_table = False
    for name in (kind, kind + "6"):
        try:
            lines = Path("/proc/net", name).read_text().splitlines()[1:]
        except OSError:
            continue
        seen_table = True
        for ln in lines:
            f = ln.split()
            if len(f) < 10:
                continue
            try:
                local = int(f[1].rsplit(":", 1)[1], 16)
            except (IndexError, ValueError):
                continue
            if local == port and (kind == "udp" or f[3] == _LISTEN):
                found.append(f[9])
    return found if seen_table else None


def port_is_bound(kind: str, port: int) -> bool | None:
    """Whether some process has bound (``udp``) or listens on (``tcp``) ``port``, read passively
    from ``/proc/net`` (a probing bind could take the port from its owner); None off Linux."""
    inodes = _sockets_on(kind, port)
    return None if inodes is None else bool(inodes)


def _command_line(pid: str) -> str:
    try:
        argv = Path("/proc", pid, "cmdline").read_bytes().split(b"\0")
    except OSError:
        return ""
    words = [a.decode(errors="replace") for a in argv if a]
    # "/venv/bin/python3 /venv/bin/offboard-fxt fly ..." reads as "offboard-fxt fly ..."
    if words and os.path.basename(words[0]).startswith("python") and len(words) > 1:
        words = words[1:]
        if words[0] == "-m" and len(words) > 1:
            words = words[1:]
        elif words[0] == "-c":
            words = ["python -c ..."] + words[2:]
    if words:
        words[0] = os.path.basename(words[0])
    text = " ".join(words)
    return text if len(text) <= 120 else text[:117] + "..."


def holder_of(kind: str, port: int) -> str | None:
    """Who holds ``port``: ``process 1234 (sitl-plant --port 14580 ...)``, ``another user's
    process`` when its file descriptors cannot be read, or None when nothing is found.

    Parameters
    ----------
    kind : str
        ``udp`` or ``tcp`` (listening sockets).
    port : int
        Port number.
    """
    inodes = _sockets_on(kind, port)
    if not inodes:
        return None
    targets = {f"socket:[{i}]" for i in inodes if i != "0"}
    me = str(os.getpid())
    holders = []
    try:
        pids = [p for p in os.listdir("/proc") if p.isdigit()]
    except OSError:
        pids = []
    for pid in pids:
        try:
            fds = os.listdir(f"/proc/{pid}/fd")
        except OSError:
            continue
        for fd in fds:
            try:
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if link in targets:
                holders.append(pid)
                break
    holders = [p for p in holders if p != me] or holders
    if not holders:
        return "another user's process"
    return _process(holders[0])


def _process(pid: str) -> str:
    """``process 1234 (its command line)``, or ``this process (...)``."""
    cmd = _command_line(pid)
    who = "this process" if pid == str(os.getpid()) else f"process {pid}"
    return f"{who} ({cmd})" if cmd else who


def in_use_message(kind: str, host: str, port: int, what: str = "") -> str:
    """``UDP port 14540 on 127.0.0.1 is in use by process 1234 (...)`` (one line)."""
    holder = holder_of(kind, port)
    head = f"{what}: " if what else ""
    by = f" by {holder}" if holder else ""
    label = "UDP port" if kind == "udp" else "TCP port"
    return (f"{head}{label} {port} on {host} is in use{by}; only one program may listen on a "
            "vehicle's port (stop it, or give this one another port)")


def bind_udp(host: str, port: int, what: str = "", rcvbuf: int | None = None) -> socket.socket:
    """A UDP socket bound to ``(host, port)`` alone (no ``SO_REUSEADDR``), non-blocking.

    Parameters
    ----------
    host, port : str, int
        Local address (port 0: one the system picks).
    what : str
        What binds it, for the message (``udpin://127.0.0.1:14540``).
    rcvbuf : int, optional
        Receive buffer size [bytes].

    Raises
    ------
    PortInUse
        When another socket holds the port (the message names its process where known).
    UserError
        Any other bind failure (bad address), one line.
    """
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_DGRAM)
    try:
        if rcvbuf:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise bind_error(exc, "udp", host, port, what) from None
    sock.setblocking(False)
    return sock


def bind_error(exc: OSError, kind: str, host: str, port: int, what: str = "") -> UserError:
    """The one-line error of a failed bind: :class:`PortInUse` naming the holder for
    ``EADDRINUSE``, else the system's reason."""
    if exc.errno == errno.EADDRINUSE:
        return PortInUse(in_use_message(kind, host, port, what))
    head = f"{what}: " if what else ""
    return UserError(f"{head}cannot bind {kind.upper()} {host}:{port}: {exc.strerror or exc}")


def check_udp_free(host: str, port: int, what: str = "") -> None:
    """Refuse a UDP port some socket holds, before a library that binds it itself (MAVSDK, which
    sets ``SO_REUSEADDR`` and would share it) takes it: an exclusive probe bind, released at once.

    Raises
    ------
    PortInUse
        When the port is held.
    """
    bind_udp(host, port, what).close()


def device_holder(path: str) -> str | None:
    """Who holds the exclusive ``flock`` of a device (``process 1234 (...)``), read passively from
    ``/proc/locks``; None when it is not locked, or where that cannot be read (not Linux).

    Parameters
    ----------
    path : str
        Device path (``/dev/ttyACM0``).
    """
    try:
        st = os.stat(path)
        lines = Path("/proc/locks").read_text().splitlines()
    except OSError:
        return None
    # "1: FLOCK  ADVISORY  WRITE 1234 00:05:87 0 EOF": the file's device (hex major:minor) and inode
    key = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    for ln in lines:
        f = ln.split()
        if len(f) >= 6 and f[1] == "FLOCK" and f[5] == key:
            return _process(f[4])
    return None


def device_in_use_message(path: str, what: str = "") -> str:
    """``serial device /dev/ttyACM0 is in use by process 1234 (...)`` (one line)."""
    holder = device_holder(path)
    head = f"{what}: " if what else ""
    by = f" by {holder}" if holder else ""
    return (f"{head}serial device {path} is in use{by}; only one program may open a vehicle's "
            "serial port (stop it, or give this one another device)")


def lock_device(fd: int, path: str, what: str = "") -> None:
    """Take the exclusive advisory lock (``flock``) of an open serial device, as pyserial's
    ``exclusive=True`` does, so a second program that locks it too (this runtime, pyserial with
    ``exclusive=True``) is refused; released when ``fd`` is closed. A device that cannot be
    locked at all (no ``flock`` there) is used unlocked.

    Raises
    ------
    PortInUse
        When another open file holds the lock (the message names its process where known).
    """
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise PortInUse(device_in_use_message(path, what)) from None
    except OSError:
        pass
