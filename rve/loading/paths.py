"""The loading paths of the RVE scenes, one class each, registered in the order the scenes list them."""

from __future__ import annotations

import math

import numpy as np

from ..util.validation import SceneError, fail
from .base import AXES, LoadingPath, blank_controls, read_axis, read_components, register, voigt_index

__all__ = ["Isotropic", "Biaxial", "Triaxial", "SimpleShear", "PureShear", "Undrained", "Custom"]


def _axial_strain(t):
    return t.num("strain", lo=-0.5, hi=0.5)


def _lateral(stage, dim) -> list:
    return [b for b in range(dim) if b != stage.axis]


@register
class Isotropic(LoadingPath):
    kind = "isotropic"
    summary = (
        "`pressure` (a target, ramped over the increments) or `strain` (compression of every axis); "
        "exactly one of them"
    )

    def parse(self, t, ctx):
        if t.has("pressure") == t.has("strain"):
            raise SceneError(
                f"{ctx.where}: kind 'isotropic' needs exactly one of pressure (target, compression "
                "positive) or strain (compression of every axis); allowed: one of them"
            )
        return {
            "pressure": t.num("pressure", None, lo=0, lo_open=True),
            "strain": t.num("strain", None, lo=-0.5, hi=0.5),
        }

    def controls(self, stage, dim):
        de, tgt = blank_controls(dim)
        if stage.pressure is not None:
            tgt[:dim] = -stage.pressure
        else:
            de[:dim] = -stage.strain
        return de, tgt


@register
class Biaxial(LoadingPath):
    kind = "biaxial"
    summary = (
        "`strain`: axial compression along `axis`; `confining` (the packing pressure) held on the lateral "
        "axis. 3D: plane strain, zero strain along `fixed_axis` (the remaining axis of highest index)"
    )
    axial = True

    def parse(self, t, ctx):
        kw = {"strain": _axial_strain(t), "confining": t.num("confining", ctx.pressure, lo=0, lo_open=True)}
        if ctx.dim == 3:
            others = [a for a in range(3) if a != ctx.axis]
            fa = read_axis(t, "fixed_axis", AXES[others[-1]], 3)
            if fa == ctx.axis:
                raise fail(f"{ctx.where}.fixed_axis", AXES[fa], "an axis other than the axial one")
            kw["fixed_axis"] = fa
        return kw

    def controls(self, stage, dim):
        de, tgt = blank_controls(dim)
        de[stage.axis] = -stage.strain
        others = _lateral(stage, dim)
        lat = others if dim == 2 else [b for b in others if b != stage.fixed_axis]
        tgt[lat] = -stage.confining
        return de, tgt


@register
class Triaxial(LoadingPath):
    kind = "triaxial"
    summary = "3D only: `strain` axial compression; `confining` on both lateral axes (drained triaxial)"
    axial = True

    def parse(self, t, ctx):
        strain = _axial_strain(t)
        if ctx.dim == 2:
            raise fail(f"{ctx.where}.kind", self.kind, "'biaxial' in 2D ('triaxial' is 3D only)")
        return {"strain": strain, "confining": t.num("confining", ctx.pressure, lo=0, lo_open=True)}

    def controls(self, stage, dim):
        de, tgt = blank_controls(dim)
        de[stage.axis] = -stage.strain
        tgt[_lateral(stage, dim)] = -stage.confining
        return de, tgt


@register
class SimpleShear(LoadingPath):
    kind = "simple_shear"
    summary = (
        '`strain` = engineering shear gamma in `plane` ("xy", or "xz", "yz" in 3D); `confining` (the '
        "packing pressure) held on the plane's second axis, other components at zero strain. The velocity "
        "gradient is that of simple shear, u_i = gamma x_j: the strain rate plus its spin, so the principal "
        "axes rotate as in a simple-shear apparatus. Periodic cells only"
    )

    def parse(self, t, ctx):
        kw = {"strain": _axial_strain(t), "confining": t.num("confining", ctx.pressure, lo=0, lo_open=True)}
        if ctx.mode == "box":
            raise fail(
                f"{ctx.where}.kind",
                self.kind,
                "a normal-strain path in rve.mode = 'box' (simple shear needs the periodic cell)",
            )
        planes = ("xy",) if ctx.dim == 2 else ("xy", "xz", "yz")
        pl = t.str("plane", "xy", planes)
        kw["plane"] = (AXES.index(pl[0]), AXES.index(pl[1]))
        return kw

    def controls(self, stage, dim):
        de, tgt = blank_controls(dim)
        i, j = stage.plane
        de[voigt_index(i, j, dim)] = stage.strain
        tgt[j] = -stage.confining
        return de, tgt

    def spin(self, stage, dim):
        """Simple shear u_i = gamma x_j has W_ij = gamma / 2."""
        w = np.zeros(1 if dim == 2 else 3)
        i, j = stage.plane
        w[voigt_index(i, j, dim) - dim] = 0.5 * stage.strain if i < j else -0.5 * stage.strain
        return w


@register
class PureShear(LoadingPath):
    kind = "pure_shear"
    summary = "`strain`: -strain on `axis`, +strain on the first other axis (isochoric)"
    axial = True

    def parse(self, t, ctx):
        return {"strain": _axial_strain(t)}

    def controls(self, stage, dim):
        de, tgt = blank_controls(dim)
        de[stage.axis] = -stage.strain
        de[_lateral(stage, dim)[0]] = stage.strain
        return de, tgt


@register
class Undrained(LoadingPath):
    kind = "undrained"
    summary = "`strain`: constant volume, -strain on `axis`, +strain / (dim - 1) on the other axes"
    axial = True

    def parse(self, t, ctx):
        return {"strain": _axial_strain(t)}

    def controls(self, stage, dim):
        de, tgt = blank_controls(dim)
        de[stage.axis] = -stage.strain
        de[_lateral(stage, dim)] = stage.strain / (dim - 1)
        return de, tgt


@register
class Custom(LoadingPath):
    kind = "custom"
    summary = (
        "`strain` (total over the stage) and `stress` (targets), tension positive, each a table by component "
        "({yy = -0.01, xy = 0.002}) or a list of nv numbers (nan in a stress list = not controlled); a "
        "component with a stress target is stress-controlled, the rest strain-controlled (missing strain = 0)"
    )

    def parse(self, t, ctx):
        nv = 3 if ctx.dim == 2 else 6
        kw = {"strain_vector": read_components(t, "strain", ctx.dim, False) or tuple([0.0] * nv)}
        sv = read_components(t, "stress", ctx.dim, True)
        kw["stress_vector"] = sv or tuple([math.nan] * nv)
        if ctx.mode == "box":
            sh = np.asarray(kw["strain_vector"])[ctx.dim :]
            ss = np.asarray(kw["stress_vector"])[ctx.dim :]
            if np.any(sh != 0) or np.any(np.isfinite(ss)):
                raise fail(
                    f"{ctx.where}.strain",
                    ctx.raw.get("strain"),
                    "no shear components in rve.mode = 'box' (the walls are axis-aligned)",
                )
        return kw

    def controls(self, stage, dim):
        de, tgt = blank_controls(dim)
        de[:] = stage.strain_vector
        tgt[:] = stage.stress_vector
        de[np.isfinite(tgt)] = 0.0
        return de, tgt
