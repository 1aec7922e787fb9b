"""Where a command will write, checked before it starts: one line naming the option and the
cause instead of a traceback after the work is done.

The check probes the place for real (creates and removes an empty directory in it), so it is
right where permission bits do not tell (a read-only mount, a file system that refuses new
entries even to root), and it leaves nothing behind.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from offboard_fxt.errors import UserError


def _probe(path: Path, flag: str, shown: str) -> None:
    """Refuse when nothing can be created in the nearest existing ancestor of ``path``."""
    anc = path
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise UserError(f"{flag} {shown}: {anc} is a file, not a directory")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".offboard-fxt-probe-", dir=anc))
    except OSError as exc:
        raise UserError(f"{flag} {shown}: cannot write in {anc} ({exc.strerror})") from None


def check_output_dir(path: str | os.PathLike, flag: str = "--out") -> Path:
    """Check that ``path`` is, or can be created as, a directory this process can write in.

    Nothing is created.

    Parameters
    ----------
    path : str or path-like
        The output directory.
    flag : str
        The option that named it, for the message.

    Returns
    -------
    Path

    Raises
    ------
    UserError
        ``"--out X: is a file, not a directory"`` or ``"--out X: cannot write in D (Permission
        denied)"``.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UserError(f"{flag} {path}: is a file, not a directory")
    _probe(p, flag, str(path))
    return p


def output_dir(path: str | os.PathLike, flag: str = "--out") -> Path:
    """:func:`check_output_dir`, then create the directory (and its parents)."""
    p = check_output_dir(path, flag)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{flag} {path}: cannot create the directory ({exc.strerror})") from None
    return p


def check_output_file(path: str | os.PathLike, flag: str) -> Path:
    """Check that the file ``path`` can be written (created or replaced); nothing is created.

    Raises
    ------
    UserError
        When it is a directory, its directory cannot be created or written in, or it exists and
        cannot be replaced.
    """
    p = Path(path)
    if p.is_dir():
        raise UserError(f"{flag} {path}: is a directory, not a file")
    _probe(p.parent if str(p.parent) else Path("."), flag, str(path))
    if p.exists() and not os.access(p, os.W_OK):
        raise UserError(f"{flag} {path}: cannot replace the file (Permission denied)")
    return p
