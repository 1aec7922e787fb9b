"""numba's ``njit`` with an on-disk cache keyed on the kernel sources.

numba's cache index checks only the modification time and size of the file that defines a
kernel, not of the files whose kernels it calls: after an upgrade that changes
``control/functions.py`` alone, ``sim/_kernels.py``'s cached machine code (with the old
``channel_law`` inlined) would still load. Here every cached kernel of offboard_fxt lives under
``<root>/<hash>/``, where ``<hash>`` is a digest of the sources of every kernel module
(:data:`KERNEL_MODULES`), so any edit to any of them starts a fresh cache.

``<root>`` is ``$NUMBA_CACHE_DIR`` if the user set it, else ``$XDG_CACHE_HOME/offboard-fxt/numba``
(``~/.cache/offboard-fxt/numba``). numba's ``UserProvidedCacheLocator`` reads
``numba.config.CACHE_DIR`` when a kernel is decorated (``njit(cache=True)(f)`` builds the
dispatcher's ``FunctionCache``), so :func:`njit` sets it for the decoration only and restores it:
other numba users in the process (``sitl_plant`` included) keep their own cache location.
Old hash directories are not removed (each holds a few MB; delete ``<root>`` to reclaim them).
"""

from __future__ import annotations

import hashlib
import inspect
import os
import threading
from contextlib import contextmanager
from pathlib import Path

import numba
from numba.core import config as _numba_config

_PKG = Path(__file__).resolve().parent

#: Every module of offboard_fxt that defines numba kernels (relative to the package). A test
#: checks that no module using numba is missing.
KERNEL_MODULES: tuple[str, ...] = (
    "_jit.py",
    "control/functions.py",
    "control/attitude.py",
    "control/baselines/pid.py",
    "control/baselines/geometric.py",
    "sim/_kernels.py",
    "sim/sweep.py",
    "control/batch.py",
    "control/observer.py",  # no kernel, but its MAX_SUB_DT_S is compiled into control/batch.py's
    "flights/batch.py",
)


def source_hash(paths) -> str:
    """Hex digest (16 characters) of the contents of ``paths``, in the order given."""
    h = hashlib.sha256()
    for p in paths:
        data = Path(p).read_bytes()
        h.update(str(len(data)).encode() + b"\0" + data)
    return h.hexdigest()[:16]


def cache_root(environ=os.environ) -> Path:
    """Directory holding the per-hash caches: ``$NUMBA_CACHE_DIR`` when set, else
    ``$XDG_CACHE_HOME/offboard-fxt/numba`` (default ``~/.cache/offboard-fxt/numba``)."""
    user = environ.get("NUMBA_CACHE_DIR", "")
    if user:
        return Path(user)
    xdg = environ.get("XDG_CACHE_HOME", "") or str(Path.home() / ".cache")
    return Path(xdg) / "offboard-fxt" / "numba"


def cache_dir(paths=None, environ=os.environ) -> Path:
    """Cache directory of the kernels whose sources are ``paths`` (default: every
    :data:`KERNEL_MODULES` file): ``cache_root() / source_hash(paths)``."""
    if paths is None:
        paths = [_PKG / m for m in KERNEL_MODULES]
    return cache_root(environ) / source_hash(paths)


CACHE_DIR: Path = cache_dir()
"""Where this installation's kernels are cached."""

_lock = threading.Lock()


@contextmanager
def _numba_cache_dir(path: Path):
    with _lock:
        saved = _numba_config.CACHE_DIR
        _numba_config.CACHE_DIR = str(path)
        try:
            yield
        finally:
            _numba_config.CACHE_DIR = saved


def njit(*args, **kwargs):
    """``numba.njit`` whose ``cache=True`` kernels are cached under :data:`CACHE_DIR`.

    Used exactly like ``numba.njit``: ``@njit``, ``@njit(cache=True)``, ``@njit(sig, ...)``.
    """
    if len(args) == 1 and not kwargs and inspect.isfunction(args[0]):
        return numba.njit(args[0])
    decorate = numba.njit(*args, **kwargs)
    if not kwargs.get("cache"):
        return decorate

    def wrapper(func):
        with _numba_cache_dir(CACHE_DIR):
            return decorate(func)

    return wrapper
