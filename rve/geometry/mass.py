"""Mass properties of a grain from its level set: the smoothed Heaviside sums (thesis Eq. B.3-B.5).

With the smoothed Heaviside H of Eq. B.3 (smoothing half-width ``heaviside_eps_cells`` grid
cells, thesis 1.5) applied to -phi/g at the grid points,

    V = g^d sum w,   c = g^d sum w x / V,   I = g^d sum w (|x - c|^2 1 - (x - c)(x - c)^T)

(d = 2: area and the polar moment Izz = g^2 sum w |x - c|^2; d = 3: volume and the full
tensor, off-diagonals minus the product sums as in B.5), with weights w = H(-phi / g).

On an exact signed distance the smoothing biases every sum by c eps^2 + O(eps^4) (Steiner
formula of the parallel bodies), several times more on the moments than on the volume. By
default (``correct=True``) the weights are the Richardson extrapolation to eps -> 0 of the sums
at eps and 2/3 eps (:func:`heaviside_weights`), which removes the eps^2 term. The bias of the
literal thesis sums and what the correction leaves, per shape at 40 cells across, are measured in
``tests/rve/geometry/test_template.py`` and listed in docs/theory.md ("Grain templates").
"""

from __future__ import annotations

import numpy as np

__all__ = ["HEAVISIDE_EPS_CELLS", "SMOOTHING_CORRECTION_RATIO", "heaviside", "heaviside_weights"]

HEAVISIDE_EPS_CELLS = 1.5
"""Thesis value of the Heaviside smoothing half-width epsilon of Eq. B.3, in grid cells."""


def heaviside(phi_cells, eps_cells=HEAVISIDE_EPS_CELLS):
    """Smoothed Heaviside of Eq. B.3 at phi (in grid cells), half-width eps (cells):
    0 below -eps, 1 above eps, (1 + phi/eps + sin(pi phi/eps)/pi)/2 between."""
    t = np.clip(np.asarray(phi_cells, dtype=np.float64) / eps_cells, -1.0, 1.0)
    h = 0.5 * (1.0 + t + np.sin(np.pi * t) / np.pi)
    return np.where(t <= -1.0, 0.0, np.where(t >= 1.0, 1.0, h))


SMOOTHING_CORRECTION_RATIO = 2.0 / 3.0
"""Second Heaviside half-width, as a fraction of the first, of the Richardson correction."""


def heaviside_weights(phi_cells, eps_cells=HEAVISIDE_EPS_CELLS, correct=True):
    """Quadrature weights (per cell volume g^d) of the mass sums Eq. B.4-B.5 at grid values
    phi (cells): H(-phi) of Eq. B.3, or with ``correct`` its Richardson extrapolation
    to eps -> 0 from half-widths eps and eps2 = 2/3 eps,

        w = (eps^2 H_eps2(-phi) - eps2^2 H_eps(-phi)) / (eps^2 - eps2^2) = 1.8 H_eps2 - 0.8 H_eps,

    which removes the O(eps^2) curvature bias of the smoothing (the sums are even in eps and
    the bias of area, volume and moments is c eps^2 + O(eps^4) on a signed distance). The band
    stays within eps of the surface. Weights slightly outside [0, 1] in the band are expected.
    """
    if not correct:
        return heaviside(-phi_cells, eps_cells)
    e2 = SMOOTHING_CORRECTION_RATIO * eps_cells
    a = eps_cells**2 / (eps_cells**2 - e2**2)
    return a * heaviside(-phi_cells, e2) + (1.0 - a) * heaviside(-phi_cells, eps_cells)


def _mass_properties(ls, eps_cells, correct=True):
    """Volume, centroid, second-moment tensor J = int (x - c)(x - c)^T of the unit-density body
    from the smoothed Heaviside sums of Eq. B.4-B.5 (grid-point coordinates, frame of ls)."""
    g = ls.spacing
    phi = np.asarray(ls.phi, dtype=np.float64) / g
    border = min(float(np.min(np.moveaxis(phi, a, 0)[[0, -1]])) for a in range(phi.ndim))
    if border < eps_cells * (1.0 - 1e-9):
        raise ValueError(
            f"levelset: phi reaches {border:.3g} cells at the grid border, within the Heaviside "
            f"band (heaviside_eps_cells={eps_cells:g}); allowed: a grid extending at least "
            "heaviside_eps_cells beyond the surface (use a larger margin)"
        )
    w = heaviside_weights(phi, eps_cells, correct)
    m0 = float(w.sum())
    if m0 <= 0.0:
        raise ValueError("levelset: no grid point is inside (phi < 0); allowed: a grain")
    dim = phi.ndim
    axes = ls.grid_points()
    vol = m0 * g**dim
    # separable sums: marginals of w along each axis
    cen = np.empty(dim)
    marg = []
    for a in range(dim):
        other = tuple(b for b in range(dim) if b != a)
        marg.append(w.sum(axis=other))
        cen[a] = float(marg[a] @ axes[a]) / m0
    rel = [axes[a] - cen[a] for a in range(dim)]
    J = np.empty((dim, dim))
    for a in range(dim):
        J[a, a] = float(marg[a] @ (rel[a] ** 2))
        for b in range(a + 1, dim):
            other = tuple(q for q in range(dim) if q not in (a, b))
            wab = w.sum(axis=other) if other else w
            J[a, b] = J[b, a] = float(rel[a] @ wab @ rel[b])
    J *= g**dim
    return vol, cen, J


def _inertia_from_second_moments(J):
    """Inertia per unit density from J (Eq. B.5): 2D [[Jxx + Jyy]], 3D tr(J) 1 - J."""
    if J.shape[0] == 2:
        return np.array([[J[0, 0] + J[1, 1]]])
    return np.trace(J) * np.eye(3) - J


def _principal(J, inertia):
    """Principal moments (ascending) and axes (columns). 3D: of the inertia tensor. 2D: of the
    in-plane tensor [[Jyy, -Jxy], [-Jxy, Jxx]] (trace = Izz), whose axes turn with the grain."""
    if J.shape[0] == 2:
        t = np.array([[J[1, 1], -J[0, 1]], [-J[0, 1], J[0, 0]]])
    else:
        t = inertia
    vals, vecs = np.linalg.eigh(0.5 * (t + t.T))
    return vals, vecs
