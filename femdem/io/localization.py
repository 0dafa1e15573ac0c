"""Strain localization measures of a 2D FE² field: how much the shear concentrates, and the
orientation of the band it concentrates in.

All functions take the cells' Voigt strains (xx, yy, engineering xy) and, for the band, the cell
centroids. With ``comm`` (an mpi4py communicator) the owned cells of every rank are gathered
first, so the answer does not depend on the number of ranks.

``shear_strain``        gamma = sqrt(((e_xx - e_yy) / 2)^2 + (g_xy / 2)^2), the largest in-plane
                        shear strain (radius of Mohr's circle);
``localization_index``  max(gamma) / median(gamma): 1 for a uniform field;
``height_profile``      the mean shear strain of horizontal slices from the bottom to the top: even
                        for a homogeneous specimen between smooth platens, graded where a driver
                        loads one end first;
``shear_band``          the band's cells (gamma above ``threshold`` x median) and two angles of
                        the band to the x axis (for a vertical compression: to the direction of the
                        minor principal stress, the angle that Mohr-Coulomb puts at 45 + phi/2
                        and Roscoe at 45 + psi/2):

  - ``angle``: geometric, the major axis of the band cells' centroids weighted by gamma (the line
    along which the shear concentrates); ``elongation`` (major / minor standard deviation)
    says whether those cells form a line at all (a single straight band on a fine mesh: >> 1;
    a blob, or two crossing bands: ~ 1, and the angle means little);
  - ``kinematic_angle``: the direction of zero extension of the band cells' mean strain, the
    root of t.e.t = 0 closest to the geometric angle. A band is a displacement jump across a
    line, and a jump stretches nothing along it; the two agree when the mesh resolves the band.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["shear_strain", "localization_index", "height_profile", "shear_band"]


def _gather(comm, *arrays):
    if comm is None or comm.size == 1:
        return arrays
    return tuple(np.concatenate(comm.allgather(np.asarray(a, dtype=float)), axis=0) for a in arrays)


def _voigt(strain_voigt) -> np.ndarray:
    e = np.asarray(strain_voigt, dtype=float)
    if e.ndim != 2 or e.shape[1] != 3:
        raise ValueError(
            f"strain_voigt: shape {e.shape}; allowed: (n_cells, 3) 2D Voigt strains (xx, yy, engineering xy)"
        )
    if not np.all(np.isfinite(e)):
        raise ValueError("strain_voigt: contains NaN or inf; allowed: finite strains")
    return e


def shear_strain(strain_voigt) -> np.ndarray:
    """The largest in-plane shear strain of each cell (tensor shear: half the engineering one)."""
    e = _voigt(strain_voigt)
    return np.sqrt(((e[:, 0] - e[:, 1]) / 2) ** 2 + (e[:, 2] / 2) ** 2)


def localization_index(strain_voigt, comm=None) -> float:
    """max / median of the cells' shear strain (inf where the median is 0)."""
    (e,) = _gather(comm, _voigt(strain_voigt))
    gam = shear_strain(e)
    med = float(np.median(gam))
    return float(gam.max() / med) if med > 0 else float("inf")


def height_profile(centroids, gamma, slices: int = 4, comm=None) -> list[float]:
    """Mean of ``gamma`` over the cells whose centroid lies in each of ``slices`` equal horizontal
    slices between the lowest and the highest centroid, bottom to top (a centroid on a slice
    boundary counts in both; empty slices are left out)."""
    if not (isinstance(slices, int) and slices >= 1):
        raise ValueError(f"slices: {slices!r}; allowed: an integer >= 1")
    x, g = _gather(comm, np.asarray(centroids, dtype=float), np.asarray(gamma, dtype=float))
    y = x[:, 1]
    edges = np.linspace(y.min(), y.max(), slices + 1)
    rows = [g[(y >= lo - 1e-12) & (y <= hi + 1e-12)] for lo, hi in zip(edges[:-1], edges[1:])]
    return [float(r.mean()) for r in rows if r.size]


def _fold(deg: float) -> float:
    """An undirected line's angle to the x axis in (-90, 90]."""
    a = (deg + 90.0) % 180.0 - 90.0
    return 90.0 if a == -90.0 else a


def shear_band(centroids, strain_voigt, threshold: float = 3.0, comm=None) -> dict:
    """The band of cells whose shear strain exceeds ``threshold`` x the median, and its angles.

    Returns a dict: ``angle`` and ``kinematic_angle`` (deg, to the x axis, in (-90, 90]; their
    absolute values are the inclinations), ``elongation``, ``n_cells`` (in the band),
    ``localization_index``, ``threshold``. With fewer than 3 band cells, or a zero median, the
    angles are NaN (no band)."""
    if not (isinstance(threshold, (int, float)) and threshold > 1.0):
        raise ValueError(f"threshold: {threshold!r}; allowed: a number > 1 (times the median shear strain)")
    x = np.asarray(centroids, dtype=float)
    e = _voigt(strain_voigt)
    if x.ndim != 2 or x.shape[0] != e.shape[0] or x.shape[1] < 2:
        raise ValueError(
            f"centroids: shape {x.shape}; allowed: (n_cells, 2 or 3), one row per strain row ({e.shape[0]})"
        )
    x, e = _gather(comm, x[:, :2], e)
    gam = shear_strain(e)
    med = float(np.median(gam))
    out = {
        "threshold": float(threshold),
        "angle": math.nan,
        "kinematic_angle": math.nan,
        "elongation": math.nan,
        "n_cells": 0,
        "localization_index": float(gam.max() / med) if med > 0 else math.inf,
    }
    if med <= 0:
        return out
    band = gam > threshold * med
    out["n_cells"] = int(band.sum())
    if out["n_cells"] < 3:
        return out
    w = gam[band] / gam[band].sum()
    xb = x[band]
    c = w @ xb
    d = xb - c
    cov = (w[:, None] * d).T @ d
    vals, vecs = np.linalg.eigh(cov)
    major = vecs[:, 1]
    geo = _fold(math.degrees(math.atan2(major[1], major[0])))
    out["angle"] = geo
    out["elongation"] = float(math.sqrt(vals[1] / vals[0])) if vals[0] > 0 else math.inf
    # zero extension of the mean band strain: e(t) = exx c^2 + eyy s^2 + gxy s c = 0
    exx, eyy, gxy = w @ e[band]
    roots = []
    if abs(eyy) > 1e-300:
        disc = gxy * gxy - 4.0 * eyy * exx
        if disc >= 0:
            sq = math.sqrt(disc)
            roots = [math.degrees(math.atan((-gxy + s * sq) / (2.0 * eyy))) for s in (1.0, -1.0)]
    elif abs(gxy) > 1e-300:  # eyy = 0: c (exx c + gxy s) = 0, so t = y or tan = -exx / gxy
        roots = [90.0, math.degrees(math.atan(-exx / gxy))]
    if roots:

        def gap(a):
            g = abs(_fold(a) - geo)
            return min(g, 180.0 - g)

        out["kinematic_angle"] = _fold(min(roots, key=gap))
    return out
