"""Voigt notation: the one convention of the RVE (rve.cell, rve.homogenize) and the FE² side.

Ordering (fixed, part of the material-point contract and of :class:`rve.cell.Cell`):

======  =====================================  =====================================
 dim     strain (engineering shear)             stress
======  =====================================  =====================================
 2       [e_xx, e_yy, 2 e_xy]                   [s_xx, s_yy, s_xy]
 3       [e_xx, e_yy, e_zz, 2 e_yz, 2 e_xz,     [s_xx, s_yy, s_zz, s_yz, s_xz, s_xy]
         2 e_xy]
======  =====================================  =====================================

With these conventions the work density is a plain dot product, ``s : e = s_v . e_v``, and the
tangent ``D[I, J] = d s_I / d e_J`` (``e_J`` the Voigt strain, engineering shear) is the matrix
that multiplies Voigt strains. 2D is plane strain: ``e_zz = e_xz = e_yz = 0``; a model may keep an
out-of-plane stress but reports only the in-plane components.

The functions are vectorized over leading axes of points and use numpy only.
:func:`strain_to_tensor` / :func:`tensor_to_strain_voigt` / :func:`tensor_to_stress_voigt` /
:func:`stress_voigt_to_tensor` are the one-point forms the RVE cell uses (the same arithmetic).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "voigt_size",
    "voigt_pairs",
    "STRAIN_LABELS",
    "STRESS_LABELS",
    "strain_to_voigt",
    "voigt_to_strain",
    "stress_to_voigt",
    "voigt_to_stress",
    "tensor4_to_voigt",
    "voigt_to_tensor4",
    "shear_factors",
    "VOIGT",
    "n_voigt",
    "strain_to_tensor",
    "tensor_to_stress_voigt",
    "tensor_to_strain_voigt",
    "stress_voigt_to_tensor",
]

#: (i, j) index pair of each Voigt component.
_PAIRS = {2: ((0, 0), (1, 1), (0, 1)), 3: ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))}

#: the same pairs as lists (the name rve.homogenize and rve.cell used)
VOIGT = {d: list(p) for d, p in _PAIRS.items()}

STRAIN_LABELS = {2: ("xx", "yy", "2xy"), 3: ("xx", "yy", "zz", "2yz", "2xz", "2xy")}
STRESS_LABELS = {2: ("xx", "yy", "xy"), 3: ("xx", "yy", "zz", "yz", "xz", "xy")}


def voigt_size(dim: int) -> int:
    """Number of Voigt components: 3 in 2D (plane strain), 6 in 3D."""
    if dim not in _PAIRS:
        raise ValueError(f"dim = {dim!r}: expected 2 or 3")
    return len(_PAIRS[dim])


def voigt_pairs(dim: int) -> tuple[tuple[int, int], ...]:
    """The (i, j) tensor indices of each Voigt component, in order."""
    voigt_size(dim)
    return _PAIRS[dim]


def shear_factors(dim: int) -> np.ndarray:
    """1 for normal components, 2 for shear: ``e_voigt = shear_factors * e_ij``."""
    return np.array([1.0 if i == j else 2.0 for i, j in voigt_pairs(dim)])


def _check_tensor(a: np.ndarray, name: str) -> tuple[np.ndarray, int]:
    a = np.asarray(a, dtype=float)
    if a.ndim < 2 or a.shape[-1] != a.shape[-2] or a.shape[-1] not in _PAIRS:
        raise ValueError(f"{name} has shape {a.shape}: expected (..., d, d) with d = 2 or 3")
    return a, a.shape[-1]


def _check_voigt(v: np.ndarray, name: str) -> tuple[np.ndarray, int]:
    v = np.asarray(v, dtype=float)
    if v.ndim < 1 or v.shape[-1] not in (3, 6):
        raise ValueError(f"{name} has shape {v.shape}: expected (..., 3) or (..., 6)")
    return v, 2 if v.shape[-1] == 3 else 3


def strain_to_voigt(eps: np.ndarray) -> np.ndarray:
    """Symmetric strain tensors (..., d, d) -> Voigt (..., nv), engineering shear (2 e_ij)."""
    eps, d = _check_tensor(eps, "eps")
    sym = 0.5 * (eps + np.swapaxes(eps, -1, -2))
    out = np.stack([sym[..., i, j] for i, j in _PAIRS[d]], axis=-1)
    return out * shear_factors(d)


def voigt_to_strain(v: np.ndarray) -> np.ndarray:
    """Voigt strain (..., nv), engineering shear -> symmetric tensors (..., d, d)."""
    v, d = _check_voigt(v, "strain")
    t = np.zeros(v.shape[:-1] + (d, d))
    for k, (i, j) in enumerate(_PAIRS[d]):
        val = v[..., k] if i == j else 0.5 * v[..., k]
        t[..., i, j] = val
        t[..., j, i] = val
    return t


def stress_to_voigt(sig: np.ndarray) -> np.ndarray:
    """Stress tensors (..., d, d) -> Voigt (..., nv). The symmetric part is taken."""
    sig, d = _check_tensor(sig, "sigma")
    sym = 0.5 * (sig + np.swapaxes(sig, -1, -2))
    return np.stack([sym[..., i, j] for i, j in _PAIRS[d]], axis=-1)


def voigt_to_stress(v: np.ndarray) -> np.ndarray:
    """Voigt stress (..., nv) -> symmetric tensors (..., d, d)."""
    v, d = _check_voigt(v, "stress")
    t = np.zeros(v.shape[:-1] + (d, d))
    for k, (i, j) in enumerate(_PAIRS[d]):
        t[..., i, j] = v[..., k]
        t[..., j, i] = v[..., k]
    return t


def tensor4_to_voigt(c: np.ndarray) -> np.ndarray:
    """Fourth-order tangent ``C_ijkl = d s_ij / d e_kl`` (..., d, d, d, d) -> Voigt (..., nv, nv).

    With engineering shear ``g_J = 2 e_kl`` (k != l), ``d s_I = sum_J D_IJ de_J`` gives
    ``D_IJ = (C_ijkl + C_ijlk) / 2`` for shear J and ``C_ijkk`` for normal J; the stress index is
    symmetrized, ``(C_ijkl + C_jikl) / 2``. A tangent with minor symmetries maps exactly.
    """
    c = np.asarray(c, dtype=float)
    d = c.shape[-1]
    if c.ndim < 4 or c.shape[-4:] != (d, d, d, d) or d not in _PAIRS:
        raise ValueError(f"tangent has shape {c.shape}: expected (..., d, d, d, d), d = 2 or 3")
    cs = 0.25 * (
        c + np.swapaxes(c, -1, -2) + np.swapaxes(c, -3, -4) + np.swapaxes(np.swapaxes(c, -1, -2), -3, -4)
    )
    pairs = _PAIRS[d]
    out = np.empty(c.shape[:-4] + (len(pairs), len(pairs)))
    for a, (i, j) in enumerate(pairs):
        for b, (k, l) in enumerate(pairs):
            out[..., a, b] = cs[..., i, j, k, l]
    return out


def voigt_to_tensor4(dv: np.ndarray) -> np.ndarray:
    """Inverse of :func:`tensor4_to_voigt` (the result has both minor symmetries)."""
    dv = np.asarray(dv, dtype=float)
    if dv.ndim < 2 or dv.shape[-1] != dv.shape[-2] or dv.shape[-1] not in (3, 6):
        raise ValueError(f"tangent has shape {dv.shape}: expected (..., nv, nv), nv = 3 or 6")
    d = 2 if dv.shape[-1] == 3 else 3
    pairs = _PAIRS[d]
    c = np.zeros(dv.shape[:-2] + (d,) * 4)
    for a, (i, j) in enumerate(pairs):
        for b, (k, l) in enumerate(pairs):
            for ii, jj in {(i, j), (j, i)}:
                for kk, ll in {(k, l), (l, k)}:
                    c[..., ii, jj, kk, ll] = dv[..., a, b]
    return c


# -- one point (the RVE cell's forms) -----------------------------------------------------------
def n_voigt(dim: int) -> int:
    """Number of Voigt components: 3 in 2D, 6 in 3D."""
    return 3 if dim == 2 else 6


def strain_to_tensor(e_voigt, dim: int) -> np.ndarray:
    """One engineering-shear Voigt strain (nv,) -> its symmetric tensor (dim, dim)."""
    e = np.asarray(e_voigt, dtype=np.float64)
    if e.shape != (n_voigt(dim),):
        raise ValueError(f"strain increment: shape {e.shape}; allowed: ({n_voigt(dim)},) in Voigt order")
    return voigt_to_strain(e)


def tensor_to_stress_voigt(s) -> np.ndarray:
    """One stress tensor (dim, dim) -> Voigt (nv,), symmetric part."""
    return stress_to_voigt(s)


def tensor_to_strain_voigt(e) -> np.ndarray:
    """One strain tensor (dim, dim) -> Voigt (nv,), symmetric part, engineering shear."""
    return strain_to_voigt(e)


def stress_voigt_to_tensor(s, dim) -> np.ndarray:
    """One Voigt stress (nv,) -> its symmetric tensor (dim, dim)."""
    return voigt_to_stress(np.asarray(s, dtype=float)[: n_voigt(dim)])
