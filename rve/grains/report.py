"""The mutation report (thesis Sec. 4.4): how far the clones' statistics are from the parents'.

Mutation report (Sec. 4.4, :func:`mutation_report`): relative errors of mean and standard deviation
of aspect ratio, roundness, equivalent diameter and volume/surface ratio (a control, not used by
the cloning), C_u = D60/D10 and C_c = D30^2/(D10 D60) of the diameter distribution (the thesis
prints C_c without the square, a typo of the standard definition), and two-sample
Kolmogorov-Smirnov statistics, and the mean power spectrum of the radius fields
(:func:`radius_spectrum`). The figures are in :mod:`rve.grains.plots`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from .cloning import CloneSet
from .descriptors import SCALARS, Descriptors
from .dna import MorphologicalDNA, _as_descriptors

__all__ = ["REPORT_QUANTITIES", "SPECTRUM_DEGREES", "MutationReport", "mutation_report", "radius_spectrum"]

REPORT_QUANTITIES = ("aspect_ratio", "roundness", "equivalent_diameter", "volume_surface_ratio", "sphericity")
SPECTRUM_DEGREES = 8
"""Highest degree (3D: spherical-harmonic l; 2D: Fourier mode) of the radius-field spectrum."""


def _real_sph_harm(l_max: int, dirs: np.ndarray) -> np.ndarray:
    """Real spherical harmonics Y_lm (l = 0..l_max, m = -l..l) at unit directions: (n, (l_max+1)^2),
    columns in order (0,0), (1,-1), (1,0), (1,1), (2,-2), ..."""
    from scipy.special import sph_harm_y

    theta = np.arccos(np.clip(dirs[:, 2], -1.0, 1.0))
    phi = np.arctan2(dirs[:, 1], dirs[:, 0])
    cols = []
    for deg in range(l_max + 1):
        for m in range(-deg, deg + 1):
            y = sph_harm_y(deg, abs(m), theta, phi)
            if m < 0:
                cols.append(np.sqrt(2.0) * (-1) ** m * y.imag)
            elif m == 0:
                cols.append(y.real)
            else:
                cols.append(np.sqrt(2.0) * (-1) ** m * y.real)
    return np.column_stack(cols)


def radius_spectrum(descriptors, degrees: int = SPECTRUM_DEGREES) -> np.ndarray:
    """Mean power spectrum of the grains' normalised radius fields r = R / mean(R) - 1: (degrees,)
    for degree / mode 1..degrees.

    2D: the Fourier power |c_k|^2 of r(theta) on its polar mesh (mode k = k lobes).
    3D: the power sum_m a_lm^2 / (4 pi) of degree l of the least-squares real spherical-harmonic
    fit of r on the mesh directions (l <= ``degrees``; the thesis' 16 x (8 + poles) mesh has 130
    directions for the 81 coefficients of l <= 8). Each grain uses its own mesh, so that parents
    and clones on different meshes compare; degree 2 is the elongation, higher degrees the
    angularity.
    """
    ds = list(descriptors)
    if not ds:
        raise ValueError("descriptors: empty; allowed: a non-empty list of Descriptors")
    if int(degrees) != degrees or degrees < 1:
        raise ValueError(f"degrees: {degrees!r}; allowed: an integer >= 1")
    out = []
    basis = {}
    for d in ds:
        r = np.asarray(d.radius_field, dtype=np.float64)
        r = r / r.mean() - 1.0
        if d.dim == 2:
            if len(r) < 2 * degrees + 1:
                raise ValueError(
                    f"degrees: {degrees} needs a polar mesh of >= {2 * degrees + 1} angles; "
                    f"allowed: degrees <= {(len(r) - 1) // 2}"
                )
            c = np.fft.rfft(r) / len(r)
            out.append(2.0 * np.abs(c[1 : degrees + 1]) ** 2)
        else:
            key = d.mesh
            if key not in basis:
                if d.mesh.size < (degrees + 1) ** 2:
                    raise ValueError(
                        f"degrees: {degrees} needs >= {(degrees + 1) ** 2} mesh directions; "
                        f"{d.mesh.name} has {d.mesh.size}"
                    )
                basis[key] = np.linalg.pinv(_real_sph_harm(degrees, d.mesh.directions()))
            a = basis[key] @ r
            out.append(
                np.array([np.sum(a[deg * deg : (deg + 1) ** 2] ** 2) for deg in range(1, degrees + 1)])
                / (4 * np.pi)
            )
    return np.mean(out, axis=0)


def _descs(x, name) -> list[Descriptors]:
    if isinstance(x, CloneSet):
        return list(x.descriptors)
    if isinstance(x, MorphologicalDNA):
        return list(x.descriptors)
    return _as_descriptors(x, None, None, name)


def _gradation(d: np.ndarray):
    d10, d30, d60 = np.percentile(d, [10, 30, 60])
    return d10, d30, d60, d60 / d10, d30**2 / (d10 * d60)


@dataclass(frozen=True)
class MutationReport:
    """Relative errors |clone - parent| / |parent| (thesis Sec. 4.4).

    rows: {quantity: {parent_mean, clone_mean, mean_error, parent_std, clone_std, std_error,
    ks, ks_pvalue}}; gradation: {"parents": (D10, D30, D60, Cu, Cc), "clones": (...),
    "cu_error": .., "cc_error": ..}; spectrum: {"parents": (L,), "clones": (L,), "error": (L,)
    relative error of the mean radius-field power per degree 1..L (:func:`radius_spectrum`)}.
    """

    rows: dict
    gradation: dict
    n_parents: int
    n_clones: int
    spectrum: dict = field(default_factory=dict)

    def max_mean_error(self) -> float:
        return max(r["mean_error"] for r in self.rows.values())

    def max_std_error(self) -> float:
        return max(r["std_error"] for r in self.rows.values())

    def table(self) -> str:
        lines = [
            f"mutation report: {self.n_parents} parents, {self.n_clones} clones",
            f"{'quantity':<22}{'parent mean':>12}{'clone mean':>12}{'err %':>8}"
            f"{'parent std':>12}{'clone std':>12}{'err %':>8}{'KS':>7}{'p':>7}",
        ]
        for k, r in self.rows.items():
            lines.append(
                f"{k:<22}{r['parent_mean']:>12.4g}{r['clone_mean']:>12.4g}{100 * r['mean_error']:>8.2f}"
                f"{r['parent_std']:>12.4g}{r['clone_std']:>12.4g}{100 * r['std_error']:>8.2f}"
                f"{r['ks']:>7.3f}{r['ks_pvalue']:>7.3f}"
            )
        gp, gc = self.gradation["parents"], self.gradation["clones"]
        lines.append(
            f"Cu = D60/D10: parents {gp[3]:.3f}, clones {gc[3]:.3f} "
            f"({100 * self.gradation['cu_error']:.2f} %); "
            f"Cc = D30^2/(D10 D60): parents {gp[4]:.3f}, clones {gc[4]:.3f} "
            f"({100 * self.gradation['cc_error']:.2f} %)"
        )
        if self.spectrum:
            e = self.spectrum["error"]
            lines.append(
                "radius-field power per degree 1.."
                + str(len(e))
                + ", error %: "
                + " ".join(f"{100 * v:.1f}" for v in e)
            )
        return "\n".join(lines)


def mutation_report(parents, clones, *, quantities=REPORT_QUANTITIES) -> MutationReport:
    """Compare parents and clones (lists of LevelSet / Descriptors, a CloneSet or a DNA)."""
    p = _descs(parents, "parents")
    c = _descs(clones, "clones")
    if len(p) < 2 or len(c) < 2:
        raise ValueError(f"parents/clones: {len(p)} and {len(c)}; allowed: at least 2 of each")
    rows = {}
    for q in quantities:
        if q not in SCALARS:
            raise ValueError(f"quantities: {q!r}; allowed: {SCALARS}")
        a = np.array([float(getattr(d, q)) for d in p])
        b = np.array([float(getattr(d, q)) for d in c])
        ks = stats.ks_2samp(a, b)
        pm, cm, ps, cs = a.mean(), b.mean(), a.std(ddof=1), b.std(ddof=1)
        rows[q] = dict(
            parent_mean=float(pm),
            clone_mean=float(cm),
            mean_error=float(abs(cm - pm) / abs(pm)),
            parent_std=float(ps),
            clone_std=float(cs),
            std_error=float(abs(cs - ps) / ps) if ps > 0 else float("nan"),
            ks=float(ks.statistic),
            ks_pvalue=float(ks.pvalue),
        )
    dp = np.array([d.equivalent_diameter for d in p])
    dc = np.array([d.equivalent_diameter for d in c])
    gp, gc = _gradation(dp), _gradation(dc)
    grad = {
        "parents": gp,
        "clones": gc,
        "cu_error": abs(gc[3] - gp[3]) / gp[3],
        "cc_error": abs(gc[4] - gp[4]) / gp[4],
    }
    sp, sc = radius_spectrum(p), radius_spectrum(c)
    err = np.full_like(sp, np.nan)
    np.divide(np.abs(sc - sp), sp, out=err, where=sp > 0)
    spec = {"parents": sp, "clones": sc, "error": err}
    return MutationReport(rows=rows, gradation=grad, n_parents=len(p), n_clones=len(c), spectrum=spec)
