"""The numba cache of offboard_fxt's kernels is keyed on the kernel sources (offboard_fxt/_jit.py).

numba itself only checks the defining file's stamp, so an edit to a called kernel in another file
would leave a stale cached kernel; these tests check that every kernel source is in the key and
that the key follows the sources.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numba
import pytest
from numba.core import config as numba_config

import offboard_fxt
from offboard_fxt import _jit

PKG = Path(offboard_fxt.__file__).resolve().parent


def _copy_kernel_sources(dst: Path) -> list[Path]:
    out = []
    for rel in _jit.KERNEL_MODULES:
        p = dst / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(PKG / rel, p)
        out.append(p)
    return out


def test_same_sources_give_the_same_cache_directory(tmp_path):
    # GIVEN a byte-identical copy of every kernel source
    copies = _copy_kernel_sources(tmp_path)
    # THEN its cache directory is the installed kernels' one (the key is the content, not paths)
    assert _jit.cache_dir(copies) == _jit.CACHE_DIR
    assert _jit.cache_dir(copies) == _jit.cache_dir(copies)


def test_an_edit_to_a_called_kernel_gives_a_new_cache_directory(tmp_path):
    # GIVEN the kernel sources, then the same with one comment added to control/functions.py
    # (the file whose kernels sim/_kernels.py inlines: the edit numba's own check misses)
    copies = _copy_kernel_sources(tmp_path)
    before = _jit.cache_dir(copies)
    f = tmp_path / "control" / "functions.py"
    f.write_text(f.read_text() + "\n# edited\n")
    # THEN the cache directory changes, under the same root
    after = _jit.cache_dir(copies)
    assert after != before
    assert after.parent == before.parent


def test_a_user_set_numba_cache_dir_is_the_root(tmp_path):
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "mine"), "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    assert _jit.cache_root(env) == tmp_path / "mine"
    assert _jit.cache_dir(None, env).parent == tmp_path / "mine"
    assert _jit.cache_root({"XDG_CACHE_HOME": str(tmp_path / "xdg")}) == (
        tmp_path / "xdg" / "offboard-fxt" / "numba")


@pytest.mark.skipif(numba_config.DISABLE_JIT, reason="no dispatcher without the JIT")
def test_cached_kernels_live_under_the_hash_directory_and_numba_config_is_restored():
    # GIVEN numba's global cache setting before decorating
    saved = numba_config.CACHE_DIR

    def twice(x):
        return 2.0 * x

    # WHEN a kernel is decorated with offboard_fxt's njit(cache=True)
    k = _jit.njit(cache=True)(twice)
    # THEN its cache is in CACHE_DIR, and numba's setting is what it was (other numba users
    # in the process, such as sitl_plant, keep their own cache location)
    assert Path(k.stats.cache_path).parent == _jit.CACHE_DIR
    assert numba_config.CACHE_DIR == saved
    # AND the shipped kernels are there too
    from offboard_fxt.control.functions import channel_law
    from offboard_fxt.sim import _kernels

    assert Path(channel_law.stats.cache_path).parent == _jit.CACHE_DIR
    assert Path(_kernels.run_inner.stats.cache_path).parent == _jit.CACHE_DIR
    # AND a kernel without cache=True is plain numba
    assert isinstance(_jit.njit(twice), numba.core.registry.CPUDispatcher)


def test_every_module_with_numba_kernels_is_in_the_key():
    # GIVEN every offboard_fxt module that decorates kernels
    users = set()
    for p in PKG.rglob("*.py"):
        text = p.read_text()
        if re.search(r"^\s*@(numba\.)?(njit|jit)\b", text, re.M):
            users.add(p.relative_to(PKG).as_posix())
            # THEN it takes njit from offboard_fxt._jit, never numba's own
            assert not re.search(r"^from numba import .*\bn?jit\b", text, re.M), p
    # AND it is one of the sources hashed into the cache key
    assert users <= set(_jit.KERNEL_MODULES), sorted(users - set(_jit.KERNEL_MODULES))
