"""The plant's numba kernels cache in a directory keyed on a hash of every kernel source, so an
edit in a file a kernel calls (not only the kernel's own file) compiles afresh."""

from __future__ import annotations

import shutil
from pathlib import Path

from numba.core import config

from sitl_plant import _kernels
from sitl_plant import _numba_cache as nc


def _copy_sources(tmp_path: Path) -> list[Path]:
    out = []
    for p in nc.KERNEL_SOURCES:
        q = tmp_path / p.name
        shutil.copy(p, q)
        out.append(q)
    return out


def test_an_edit_in_a_called_file_gives_a_new_cache_dir(tmp_path):
    # GIVEN copies of the kernel sources WHEN rotations.py (called by the kernels, not defining
    # one) gets a new comment THEN the cache directory changes; unchanged sources keep theirs
    srcs = _copy_sources(tmp_path)
    before = nc.cache_dir(srcs, base=tmp_path / "cache")
    assert nc.cache_dir(srcs, base=tmp_path / "cache") == before
    rot = next(p for p in srcs if p.name == "rotations.py")
    rot.write_text(rot.read_text() + "\n# edited\n")
    after = nc.cache_dir(srcs, base=tmp_path / "cache")
    assert after != before and after.parent == before.parent
    # and an edit of the kernel file itself too
    ker = next(p for p in srcs if p.name == "_kernels.py")
    ker.write_text(ker.read_text() + "\n# edited\n")
    assert nc.cache_dir(srcs, base=tmp_path / "cache") not in (before, after)


def test_the_kernels_cache_in_the_keyed_dir_and_numba_config_is_restored():
    # GIVEN the imported kernels THEN each caches under sitl_plant-<hash of today's sources>,
    # and numba's global CACHE_DIR is what it was (other numba users are not moved)
    want = nc.cache_dir()
    assert want.name == f"sitl_plant-{nc.source_hash()}"
    for k in (_kernels.physics_step, _kernels.rate_update, _kernels.mixer_allocate,
              _kernels.gyro_measure, _kernels.run_period, _kernels._qmul):
        path = Path(k._cache._cache_path)
        assert path.is_relative_to(want), (k, path)
    assert str(want) != config.CACHE_DIR


def test_keyed_cache_dir_restores_the_setting(tmp_path):
    old = config.CACHE_DIR
    with nc.keyed_cache_dir(tmp_path) as d:
        assert config.CACHE_DIR == d == str(tmp_path)
    assert config.CACHE_DIR == old


def test_stale_cache_dirs_beside_the_current_one_are_pruned(tmp_path):
    # GIVEN the current dir, a stale sibling and an unrelated dir WHEN pruned THEN only the
    # stale sibling goes
    cur = tmp_path / "sitl_plant-aaaa"
    stale = tmp_path / "sitl_plant-bbbb"
    other = tmp_path / "numba-other"
    for d in (cur, stale, other):
        d.mkdir()
    assert nc.prune_stale(cur) == [stale]
    assert cur.is_dir() and other.is_dir() and not stale.exists()
