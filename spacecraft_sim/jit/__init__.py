"""The jit shim: each scalar law and kernel is written once, as plain Python, and decorated
with :func:`jit`.

* With numba installed, :func:`jit` returns numba's ``njit(cache=True,
  error_model='numpy')`` dispatcher (cached on disk in the keyed directory of
  :mod:`spacecraft_sim.jit.cache`); without numba it returns the function unchanged.
* :func:`interpreted` gives the same function running uncompiled, with every jitted
  function it calls (directly or through other jitted functions, across modules) also
  uncompiled: ``solver.backend: interpreted`` runs the one step loop this way, for
  debugging (breakpoints, prints) and for tests of the Python source itself. It builds
  shadow copies of the functions over shadow copies of their modules' globals; the
  compiled dispatchers are not touched.
"""
from __future__ import annotations

import types
from typing import Callable

try:
    import numba
except ImportError:          # the interpreted backend still works
    numba = None

if numba is not None:
    from spacecraft_sim.jit.cache import configure
    configure()              # before the first @njit(cache=True): see cache.py

_REGISTRY: dict[int, Callable] = {}      # id(dispatcher or function) -> plain Python function
_SHADOWS: dict[int, Callable] = {}       # id(plain function) -> its interpreted shadow
_GLOBALS: dict[int, dict] = {}           # id(module globals) -> shadow globals


def available() -> bool:
    """True if numba is installed (jitted functions are compiled)."""
    return numba is not None


def jit(fn: Callable) -> Callable:
    """Compile ``fn`` with numba (nopython, cached, numpy error model) when available."""
    compiled = numba.njit(cache=True, error_model='numpy')(fn) if numba is not None else fn
    _REGISTRY[id(compiled)] = fn
    _REGISTRY[id(fn)] = fn
    return compiled


def _shadow_globals(g: dict) -> dict:
    key = id(g)
    if key not in _GLOBALS:
        shadow = dict(g)
        _GLOBALS[key] = shadow
        for name, value in g.items():
            plain = _REGISTRY.get(id(value))
            if plain is not None:
                shadow[name] = _shadow(plain)
    return _GLOBALS[key]


def _shadow(fn: Callable) -> Callable:
    key = id(fn)
    if key not in _SHADOWS:
        g = _shadow_globals(fn.__globals__)        # may shadow fn itself on the way
        if key not in _SHADOWS:
            clone = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__,
                                       fn.__closure__)
            clone.__kwdefaults__ = fn.__kwdefaults__
            clone.__doc__ = fn.__doc__
            _SHADOWS[key] = clone
    return _SHADOWS[key]


def interpreted(fn: Callable) -> Callable:
    """The uncompiled version of a :func:`jit` function (and of all it calls)."""
    plain = _REGISTRY.get(id(fn))
    if plain is None:
        raise TypeError(f'{getattr(fn, "__name__", fn)!r} is not a spacecraft_sim.jit function')
    return _shadow(plain)
