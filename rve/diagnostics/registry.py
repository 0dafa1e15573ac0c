"""The registry of diagnostics: what each name returns, needs and where it is defined.

A diagnostic is a function of one :class:`rve.diagnostics.evaluation.Evaluation` (the cell's
state, computed on first access) that returns a dict with one float per output name::

    from rve.diagnostics import register

    @register("mean_overlap", ("mean_overlap",))
    def mean_overlap(ev):
        c = ev.contacts
        return {"mean_overlap": float(c.overlap.mean()) if c.n else 0.0}

``outputs``: a tuple of names, or a function of the dimension returning one. ``needs``: what the
tracker must keep between evaluations for it: ``"history"`` (the series of equivalent strain,
volumetric strain, friction angle and void ratio, ``ev.history``), ``"kinematics"`` (grain
displacements and rotations over the interval, ``ev.kin``), ``"ccb"`` (the closed-connected
boundary of the previous evaluation, ``ev.ccb_interval``). ``dims``: the dimensions it is
defined in. The built-in diagnostics are registered in :mod:`rve.diagnostics.measures`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

__all__ = ["NEEDS", "Diagnostic", "register", "names", "outputs_of"]

#: what a diagnostic may ask the tracker to keep between evaluations
NEEDS = ("history", "kinematics", "ccb")


@dataclass(frozen=True)
class Diagnostic:
    """One registered diagnostic: ``fn(evaluation) -> {output: float}``."""

    name: str
    outputs: Callable[[int], tuple]
    needs: frozenset
    dims: tuple
    fn: Callable


#: name -> Diagnostic, in registration order
REGISTRY: dict[str, Diagnostic] = {}


def register(name: str, outputs, *, needs: Iterable[str] = (), dims: Iterable[int] = (2, 3)):
    """Decorator: register ``fn`` as the diagnostic ``name`` (see the module text)."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(
            f"diagnostics.register: name {name!r}; allowed: an identifier such as 'mean_overlap'"
        )
    if name in REGISTRY:
        raise ValueError(f"diagnostics.register: name {name!r} is registered already; allowed: a new name")
    needs, dims = frozenset(needs), tuple(dims)
    if not needs <= set(NEEDS):
        raise ValueError(f"diagnostics.register({name!r}): needs {sorted(needs)}; allowed: some of {NEEDS}")
    if not dims or not set(dims) <= {2, 3}:
        raise ValueError(f"diagnostics.register({name!r}): dims {dims}; allowed: 2, 3 or both")
    if not callable(outputs):
        fixed = tuple(outputs)
        if not fixed or not all(isinstance(o, str) for o in fixed):
            raise ValueError(
                f"diagnostics.register({name!r}): outputs {outputs!r}; allowed: a non-empty tuple "
                "of names or a function of the dimension"
            )

        def outputs(dim, fixed=fixed):
            return fixed

    def deco(fn):
        REGISTRY[name] = Diagnostic(name, outputs, needs, dims, fn)
        return fn

    return deco


def names(dim: int | None = None) -> tuple[str, ...]:
    """The registered names in registration order (only those defined in ``dim`` when given)."""
    return tuple(n for n, d in REGISTRY.items() if dim is None or dim in d.dims)


def outputs_of(names: Iterable[str], dim: int) -> tuple[str, ...]:
    """The output keys that ``DiagnosticsTracker(names, dim).evaluate`` returns, in order."""
    out = []
    for n in names:
        out.extend(REGISTRY[n].outputs(dim))
    return tuple(out)
