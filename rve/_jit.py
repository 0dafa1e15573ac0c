"""Twins of numba kernels: serial copies of parallel kernels, and variants that call other kernels.

``nb.njit(cache=True)(kernel.py_func)`` would share the parallel kernel's on-disk cache entry
(same qualified name and line), so the two would keep evicting each other's machine code and
recompile in every process. A twin here is a copy of the Python function under a new name.

``serial_twin(kernel, name)`` compiles the copy without ``parallel`` (``prange`` runs as
``range``). ``serial_twin(f, name, g=h)`` also replaces the global ``g`` that ``f`` calls by
``h``: one step function calls the serial kernels, its threaded variant the parallel ones, from
one source. Under ``NUMBA_DISABLE_JIT=1`` the kernels are plain Python functions and so are
their twins (coverage.py can then trace the kernels' lines).
"""

from __future__ import annotations

import types

import numba as nb


def serial_twin(kernel, name: str, **calls):
    # NUMBA_DISABLE_JIT=1 (coverage of kernels): njit returns the Python function itself
    f = getattr(kernel, "py_func", kernel)
    env = f.__globals__
    if calls:
        missing = sorted(set(calls) - set(env))
        if missing:
            raise NameError(f"serial_twin({name!r}): {missing} are not globals of {f.__qualname__}")
        env = {**env, **calls}
    g = types.FunctionType(
        f.__code__.replace(co_name=name, co_qualname=name), env, name, f.__defaults__, f.__closure__
    )
    g.__qualname__ = name
    g.__module__ = f.__module__
    g.__doc__ = f.__doc__
    return nb.njit(cache=True)(g)
