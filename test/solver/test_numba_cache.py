"""jit/cache.py: the compiled-kernel cache is keyed by every kernel source, so that an
edit of a callee's file or of a constant module (numba alone only watches the defining
file) compiles afresh; and it falls back to the user's cache when the package is read-only."""
import os
import time
import shutil

import pytest

pytest.importorskip('numba')

from spacecraft_sim.jit import cache as numba_cache  # noqa: E402


def test_hash_changes_with_any_kernel_source(tmp_path, monkeypatch):
    import glob
    for pattern in numba_cache.KERNEL_SOURCES:
        for path in glob.glob(os.path.join(numba_cache._PKG_DIR, pattern)):
            rel = os.path.relpath(path, numba_cache._PKG_DIR)
            os.makedirs(tmp_path / os.path.dirname(rel), exist_ok=True)
            shutil.copy(path, tmp_path / rel)
    monkeypatch.setattr(numba_cache, '_PKG_DIR', str(tmp_path))
    before = numba_cache.source_hash()
    assert before == numba_cache.source_hash()
    with open(tmp_path / 'solver' / 'step_control.py', 'a') as f:   # constants, not a kernel
        f.write('\n# edited\n')
    assert numba_cache.source_hash() != before
    with open(tmp_path / 'solver' / 'compiled' / 'banded.py', 'a') as f:   # a callee's file
        f.write('\n# edited\n')
    edited = numba_cache.source_hash()
    assert edited != before


def test_read_only_package_uses_the_user_cache(monkeypatch):
    monkeypatch.setattr(numba_cache, '_USER_DIR', None)
    monkeypatch.setattr(numba_cache.os, 'access', lambda path, mode: False)
    assert numba_cache._base() == os.path.join(os.path.expanduser('~'), '.cache',
                                               'spacecraft_sim', 'numba')


def test_kernels_use_the_keyed_directory():
    from spacecraft_sim.solver.compiled import loop as kernels  # noqa: F401  (imports configure the cache)
    import numba
    path = numba_cache.configure()
    assert os.path.basename(path) == f'numba-{numba_cache.source_hash()}'
    assert numba.config.CACHE_DIR == path and os.path.isdir(path)
    # not exported: a child process must key its own cache, not nest this one
    assert os.environ.get('NUMBA_CACHE_DIR') != path


def test_a_new_key_prunes_only_old_keyed_directories(tmp_path):
    from spacecraft_sim.jit import cache as numba_cache
    old, young, current = (tmp_path / f'numba-{c * 12}' for c in 'abc')
    other = tmp_path / 'numba-notakey'
    for d in (old, young, current, other):
        d.mkdir()
    (old / 'kernels.nbi').write_text('x')
    past = time.time() - 2 * numba_cache.PRUNE_AGE
    os.utime(old, (past, past))
    os.utime(other, (past, past))
    assert numba_cache.prune_stale(str(tmp_path), current.name) == [old.name]
    assert not old.exists() and young.exists() and current.exists() and other.exists()
