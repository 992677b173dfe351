"""Where numba caches the compiled kernels: a directory keyed by the content of every
kernel source file.

numba (0.68) keys its on-disk cache of a function by the hash of the one file that
defines it. A compiled kernel also contains the njit functions it calls from other files
(``stepping.advance_controlled`` calls ``contact.add_contacts``) and the module
constants it reads from them (``step_control.GROW``): after an edit or an upgrade of only such
a file, numba would load the stale machine code. So the cache directory itself carries
the hash of all of KERNEL_SOURCES (and the numba version): any change compiles afresh.

Base directory: ``NUMBA_CACHE_DIR`` if the user set it; else the package's
``__pycache__`` if writable; else ``~/.cache/spacecraft_sim/numba`` (an installed package
directory may be read-only). :func:`configure` must run before the first ``@njit(cache=
True)`` decoration (numba fixes a function's cache location then); the kernel modules
call it at import. A newly keyed directory replaces the older ones: :func:`prune_stale`
removes sibling ``numba-<hash>`` directories untouched for PRUNE_AGE seconds (a younger one
may belong to another version running right now).
"""
from __future__ import annotations

import glob
import hashlib
import os
import re
import shutil
import time

# every source a compiled kernel is built from (relative to the package root; globs)
KERNEL_SOURCES = ('jit/*.py', 'model/laws.py', 'solver/step_control.py', 'solver/compiled/*.py')
_PKG_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_USER_DIR = os.environ.get('NUMBA_CACHE_DIR')
_configured: str | None = None
PRUNE_AGE = 3600.0              # s: keyed cache directories older than this may be removed
_KEYED = re.compile(r'numba-[0-9a-f]{12}')


def source_hash() -> str:
    """SHA-1 (12 hex digits) of the kernel sources and the numba version."""
    import numba
    h = hashlib.sha1(numba.__version__.encode())
    for pattern in KERNEL_SOURCES:
        for path in sorted(glob.glob(os.path.join(_PKG_DIR, pattern))):
            h.update(os.path.relpath(path, _PKG_DIR).encode())
            with open(path, 'rb') as f:
                h.update(f.read())
    return h.hexdigest()[:12]


def _base() -> str:
    if _USER_DIR:
        return _USER_DIR
    cache = os.path.join(_PKG_DIR, '__pycache__')
    if os.access(cache if os.path.isdir(cache) else _PKG_DIR, os.W_OK):
        return cache
    return os.path.join(os.path.expanduser('~'), '.cache', 'spacecraft_sim', 'numba')


def prune_stale(base: str, keep: str, min_age: float = PRUNE_AGE) -> list[str]:
    """Remove the keyed cache directories in base other than keep that were last modified
    more than min_age seconds ago; returns their names."""
    removed = []
    now = time.time()
    for name in os.listdir(base):
        path = os.path.join(base, name)
        if name == keep or not _KEYED.fullmatch(name) or not os.path.isdir(path):
            continue
        try:
            if now - os.path.getmtime(path) > min_age:
                shutil.rmtree(path)
                removed.append(name)
        except OSError:
            pass
    return removed


def configure() -> str:
    """Point numba's cache at the keyed directory (idempotent); returns the directory."""
    global _configured
    if _configured is None:
        base, key = _base(), f'numba-{source_hash()}'
        path = os.path.join(base, key)
        if not os.path.isdir(path):
            os.makedirs(path, exist_ok=True)
            prune_stale(base, key)
        import numba
        numba.config.CACHE_DIR = path     # this process only: exporting NUMBA_CACHE_DIR
        _configured = path                # would make child processes nest the key again
    return _configured
