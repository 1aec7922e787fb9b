"""numba's on-disk cache for the plant's kernels, keyed on a hash of the kernel sources.

numba's own cache index checks only the modification stamp of the file that defines each
kernel, so a kernel that calls code from another file (``_kernels`` compiles
:func:`sitl_plant.rotations.quat_mul`) is loaded stale after that file changes, e.g. after an
upgrade. Here every kernel of the plant is decorated while ``numba.config.CACHE_DIR`` points to
a directory named by a hash of all the kernel sources and the numba version: an edit anywhere in
them, or another numba, gives a fresh directory and hence a fresh compile.

numba reads ``config.CACHE_DIR`` when a function is decorated (``njit(cache=True)`` builds its
``FunctionCache`` then, and ``UserProvidedCacheLocator`` stores the path), so the setting is
changed only around the decoration and restored at once: other numba users in the process keep
their own cache location.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Iterable
from contextlib import contextmanager
from pathlib import Path

import numba
from numba import njit
from numba.core import config

_HERE = Path(__file__).resolve().parent
# Every file whose code ends up inside a compiled plant kernel.
KERNEL_SOURCES: tuple[Path, ...] = (_HERE / "_kernels.py", _HERE / "rotations.py", _HERE / "batch.py",
                                    _HERE / "detectors.py")


def source_hash(paths: Iterable[Path] = KERNEL_SOURCES) -> str:
    """Hex digest (16 characters) of the given sources and the numba version."""
    h = hashlib.sha256(numba.__version__.encode())
    for p in paths:
        h.update(Path(p).name.encode() + b"\0" + Path(p).read_bytes() + b"\0")
    return h.hexdigest()[:16]


def _writable(d: Path) -> bool:
    try:
        d.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=d):
            pass
        return True
    except OSError:
        return False


def cache_dir(paths: Iterable[Path] = KERNEL_SOURCES, base: str | os.PathLike | None = None) -> Path:
    """The cache directory of kernels built from ``paths``: ``<base>/sitl_plant-<hash>``.

    ``base`` defaults to ``NUMBA_CACHE_DIR`` when the user set one, else the package's
    ``__pycache__`` (numba's usual place), else the user's cache directory when the package is
    installed read-only.
    """
    name = f"sitl_plant-{source_hash(paths)}"
    if base is not None:
        return Path(base) / name
    if config.CACHE_DIR:
        return Path(config.CACHE_DIR) / name
    local = _HERE / "__pycache__" / name
    if _writable(local):
        return local
    user = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return user / "sitl_plant" / name


@contextmanager
def keyed_cache_dir(directory: os.PathLike | str | None = None):
    """Within the block, functions decorated with ``cache=True`` cache in ``directory``
    (default :func:`cache_dir`)."""
    old = config.CACHE_DIR
    config.CACHE_DIR = str(directory if directory is not None else cache_dir())
    try:
        yield config.CACHE_DIR
    finally:
        config.CACHE_DIR = old


def prune_stale(current: Path) -> list[Path]:
    """Remove the other ``sitl_plant-*`` directories beside ``current`` (caches of sources that
    no longer exist); returns what was removed. Errors (a directory in use elsewhere, no
    permission) leave it in place."""
    import shutil

    removed = []
    for d in current.parent.glob("sitl_plant-*"):
        if d != current and d.is_dir():
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
    return removed


_DIR: str | None = None


def kernel(func):
    """``numba.njit(cache=True)`` with the cache in the source-keyed directory."""
    global _DIR
    if _DIR is None:
        d = cache_dir()
        if d.parent == _HERE / "__pycache__":
            # The package's own cache holds only this installation's kernels: older hashes are
            # stale for good. A shared NUMBA_CACHE_DIR may serve other installations: kept.
            prune_stale(d)
        _DIR = str(d)
    with keyed_cache_dir(_DIR):
        return njit(cache=True)(func)
