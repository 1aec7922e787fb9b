"""MAVLink 2 signing keys: one loader for the runtime and the plant.

A key file holds 32 raw bytes, 64 hex characters, or a passphrase (its SHA-256 is the key, the
MAVProxy convention). Like an SSH private key, a key file readable or writable by the group or by
other users is refused: anyone who can read it can sign commands for the vehicle.
"""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path

from offboard_fxt.errors import UserError


def load_signing_key(path: str, *, check_permissions: bool = True) -> bytes:
    """Read a MAVLink 2 signing key file.

    Parameters
    ----------
    path : str
        Key file (32 raw bytes, 64 hex characters, or a passphrase).
    check_permissions : bool
        Refuse a file that the group or other users may read or write (POSIX mode bits 0o077).

    Returns
    -------
    bytes
        The 32-byte secret key.

    Raises
    ------
    UserError
        If the file cannot be read, is empty, or is accessible to other users.
    """
    try:
        st = os.stat(path)
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise UserError(f"signing key {path}: cannot read ({exc.strerror})") from None
    if check_permissions and os.name == "posix" and st.st_mode & 0o077:
        mode = stat.filemode(st.st_mode)
        raise UserError(
            f"signing key {path}: permissions {mode} let other users read or write it; "
            f"run 'chmod 600 {path}'"
        )
    if len(raw) == 32:
        return raw
    text = raw.decode(errors="replace").strip()
    if not text:
        raise UserError(f"signing key {path}: file is empty")
    try:
        key = bytes.fromhex(text)
        if len(key) == 32:
            return key
    except ValueError:
        pass
    return hashlib.sha256(text.encode()).digest()
