"""Serial twins of parallel numba kernels, cached under their own names.

``nb.njit(cache=True)(kernel.py_func)`` would share the parallel kernel's on-disk cache entry
(same qualified name and line), so the two would keep evicting each other's machine code and
recompile in every process. The twin here is a copy of the Python function under a new name.
"""

from __future__ import annotations

import types

import numba as nb


def serial_twin(kernel, name: str):
    f = kernel.py_func
    g = types.FunctionType(f.__code__.replace(co_name=name, co_qualname=name), f.__globals__, name,
                           f.__defaults__, f.__closure__)
    g.__qualname__ = name
    g.__module__ = f.__module__
    g.__doc__ = f.__doc__
    return nb.njit(cache=True)(g)
