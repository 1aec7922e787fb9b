"""Run folders that cannot collide, files written whole, results that outlive a full disk.

* A run's folder (``fly``, ``demo``, ``identify``) is claimed atomically before anything flies:
  a default name has millisecond resolution and an exclusive ``mkdir`` that retries with a
  suffix (``demo-20260101-120000.123-2``); a folder the user names must be new or empty, and the
  claim itself is the exclusive creation of its ``run.json`` (what ran, when, which process), so
  two runs never share one. A run that flew nothing leaves nothing behind.
* Results are written to a temporary file in the same directory and renamed over the target
  (:func:`write_atomic`): a reader never sees half a file, an interrupted write leaves the old one.
* A summary that cannot be written where it belongs is written to the system's temporary
  directory, or printed (:func:`keep_summary`). (Files named by options are checked before the
  work starts by :mod:`offboard_fxt.outputs`.)
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import sys
import tempfile
import time
from pathlib import Path

from offboard_fxt.errors import UserError

RUN_FILE = "run.json"
"""The claim of a run folder: command line, process id, start time."""

MAX_SUFFIX = 1000
"""Most names tried for one default run folder (``NAME``, ``NAME-2`` ... ``NAME-1000``)."""

KEEP = "flight.csv"
"""A run folder holding this was flown and is kept; any other is removed when the run ends."""


def _stamp(t: float) -> str:
    ms = int((t % 1.0) * 1000)
    return time.strftime("%Y%m%d-%H%M%S", time.localtime(t)) + f".{ms:03d}"


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc)


class RunDir:
    """The folder of one run, claimed for it alone.

    Use :meth:`claim`; as a context manager the folder is removed again (or emptied, if it existed)
    when the run leaves it without a flight log.

    Attributes
    ----------
    path : Path
        The folder.
    created : bool
        True when the claim created it (False: an empty folder the user named).
    """

    def __init__(self, path: Path, created: bool, root: Path | None = None) -> None:
        self.path = path
        self.created = created
        self._root = root  # a parent the claim created (``runs/``), removed with it when empty

    @classmethod
    def claim(cls, explicit: str | os.PathLike | None, prefix: str, *, root: str | os.PathLike = "runs",
              option: str = "--out") -> RunDir:
        """Claim a run folder: ``explicit`` if given (new or empty), else a new ``root/prefix-TIME``.

        Parameters
        ----------
        explicit : path, optional
            The folder the user named.
        prefix : str
            Command name for a default folder (``fly``, ``demo``, ``identify``).
        root : path
            Parent of default folders.
        option : str
            The option that names the folder, for messages.

        Raises
        ------
        UserError
            The named folder holds files (another run's), is a file, or cannot be created or
            written (one line naming it and the reason).
        """
        made_root = None
        if explicit is not None:
            path = Path(explicit)
            created = cls._make(path, option)
        else:
            made_root = None if Path(root).exists() else Path(root)
            path, created = cls._make_default(Path(root), prefix)
        run = cls(path, created, made_root)
        run._write_claim(option)
        return run

    @staticmethod
    def _make(path: Path, option: str) -> bool:
        if path.exists() and not path.is_dir():
            raise UserError(f"{option} {path}: is a file, not a directory")
        try:
            path.mkdir(parents=True)
            return True
        except FileExistsError:
            pass
        except OSError as exc:
            raise UserError(f"{option} {path}: cannot create the folder ({_why(exc)})") from None
        try:
            names = sorted(p.name for p in path.iterdir())
        except OSError as exc:
            raise UserError(f"{option} {path}: cannot read the folder ({_why(exc)})") from None
        if names:
            shown = ", ".join(names[:4]) + (f" and {len(names) - 4} more" if len(names) > 4 else "")
            raise UserError(f"{option} {path}: the folder already holds {shown}; a run writes only "
                            "into a new or empty folder (give another, or remove it)")
        return False

    @staticmethod
    def _make_default(root: Path, prefix: str) -> tuple[Path, bool]:
        try:
            root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UserError(f"cannot create the run folder {root} ({_why(exc)})") from None
        base = f"{prefix}-{_stamp(time.time())}"
        for k in range(1, MAX_SUFFIX + 1):
            path = root / (base if k == 1 else f"{base}-{k}")
            try:
                path.mkdir()  # atomic: exactly one process creates a given name
                return path, True
            except FileExistsError:
                continue
            except OSError as exc:
                raise UserError(f"cannot create the run folder {path} ({_why(exc)})") from None
        raise UserError(f"cannot create a run folder in {root}: {base} and {MAX_SUFFIX - 1} "
                        "suffixed names exist")

    def _write_claim(self, option: str) -> None:
        info = {"command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else "",
                "pid": os.getpid(), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        try:
            # "x": the claim is the exclusive creation; a second run on this folder fails here
            with (self.path / RUN_FILE).open("x") as f:
                f.write(json.dumps(info, indent=1) + "\n")
                f.flush()
                os.fsync(f.fileno())
        except FileExistsError:
            raise UserError(f"{option} {self.path}: another run has just claimed this folder") from None
        except OSError as exc:
            self.release()
            raise UserError(f"{option} {self.path}: cannot write in the folder ({_why(exc)})") from None

    def flown(self) -> bool:
        """True when the run wrote its flight log here."""
        return (self.path / KEEP).exists()

    def release(self) -> None:
        """Remove what the run put here (the folder itself if the claim created it)."""
        if self.created:
            shutil.rmtree(self.path, ignore_errors=True)
            if self._root is not None:
                try:
                    self._root.rmdir()  # only if no other run is in it
                except OSError:
                    pass
            return
        for p in list(self.path.iterdir()) if self.path.is_dir() else []:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)

    def __enter__(self) -> RunDir:
        return self

    def __exit__(self, *exc) -> None:
        if not self.flown():
            self.release()


def write_atomic(path: str | os.PathLike, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` whole: a temporary file beside it, flushed, renamed over it.

    Raises
    ------
    OSError
        When the write fails (the temporary file is removed; an earlier ``path`` is untouched).
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    # os.open, not mkstemp: the file gets the mode the umask gives, as a plain write would
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def keep_summary(text: str, wanted: Path) -> str:
    """Put a summary that could not be written to ``wanted`` somewhere: the system's temporary
    folder, else standard output. Returns the line telling the user where it went."""
    alt = None
    try:
        fd, alt = tempfile.mkstemp(prefix="offboard-fxt-summary-", suffix=".json")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        return f"summary not written to {wanted}; written to {alt} instead"
    except OSError:
        if alt is not None:
            Path(alt).unlink(missing_ok=True)
        sys.stdout.write(text)
        sys.stdout.flush()
        return f"summary not written to {wanted} nor to {tempfile.gettempdir()}; printed above"
