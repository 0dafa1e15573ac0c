"""Broad phase: cell lists on fractional coordinates and a Verlet list with a skin.

The cell (matrix ``h``, columns are the cell vectors) maps fractional coordinates ``s`` to world
coordinates ``x = h s``. Along a periodic axis, grains interact with images shifted by whole cell
vectors ``h @ S`` with ``S`` integer; along a non-periodic axis (wall-bounded box) ``S = 0``.
A candidate pair ``(i, j, S)`` with ``i < j`` is kept when its bounding spheres come within the
skin: ``|x_j + h S - x_i| < r_i + r_j + skin``. The list stays valid until some grain has moved
(relative to the affine motion of the cell) or the cell has deformed by more than ``skin / 2``.

Pairs come out in a deterministic order (by ``i``, then bin-neighbour order, then ``j``), so two
runs of the same input build the same list.
"""

from __future__ import annotations

import numba as nb
import numpy as np


class CellTooSmallError(ValueError):
    """A periodic cell deformed so far that it is no wider than the contact cutoff."""


@nb.njit(cache=True)
def _bin_of(s, nb_axis, periodic):
    """Integer bin index along one axis for a fractional coordinate s."""
    b = int(np.floor(s * nb_axis))
    if periodic:
        b = b % nb_axis
    else:
        if b < 0:
            b = 0
        elif b >= nb_axis:
            b = nb_axis - 1
    return b


@nb.njit(cache=True, nogil=True)
def _build_pairs(pos, radius, hinv, h, periodic, nbins, skin, count_only, out_i, out_j, out_s, counts):
    """Two-pass Verlet list build. dim = pos.shape[1] (2 or 3).

    First call with count_only=True fills counts[i] (pairs found from grain i); the caller makes
    room; the second call fills out_i/out_j/out_s (S as int8 triples, unused axes 0) at offsets
    given by the exclusive prefix sum already stored in counts by the caller.
    """
    n, dim = pos.shape
    nbx = nbins[0]
    nby = nbins[1]
    nbz = nbins[2] if dim == 3 else 1
    nbin_total = nbx * nby * nbz
    # bin of every grain
    gbin = np.empty(n, np.int64)
    for g in range(n):
        sx = hinv[0, 0] * pos[g, 0] + hinv[0, 1] * pos[g, 1]
        sy = hinv[1, 0] * pos[g, 0] + hinv[1, 1] * pos[g, 1]
        sz = 0.0
        if dim == 3:
            sx += hinv[0, 2] * pos[g, 2]
            sy += hinv[1, 2] * pos[g, 2]
            sz = hinv[2, 0] * pos[g, 0] + hinv[2, 1] * pos[g, 1] + hinv[2, 2] * pos[g, 2]
        bx = _bin_of(sx, nbx, periodic[0])
        by = _bin_of(sy, nby, periodic[1])
        bz = _bin_of(sz, nbz, periodic[2]) if dim == 3 else 0
        gbin[g] = (bx * nby + by) * nbz + bz
    # counting sort of grains by bin (stable: deterministic)
    start = np.zeros(nbin_total + 1, np.int64)
    for g in range(n):
        start[gbin[g] + 1] += 1
    for b in range(nbin_total):
        start[b + 1] += start[b]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for g in range(n):
        order[fill[gbin[g]]] = g
        fill[gbin[g]] += 1
    rz = 1 if dim == 3 else 0
    for i in nb.prange(n):
        b = gbin[i]
        bz = b % nbz
        by = (b // nbz) % nby
        bx = b // (nbz * nby)
        k = 0
        base = 0 if count_only else counts[i]
        for ox in range(-1, 2):
            cx = bx + ox
            sxi = 0
            if periodic[0]:
                sxi = int(np.floor(cx / nbx))
                cx = cx - sxi * nbx
            elif cx < 0 or cx >= nbx:
                continue
            if nbx == 1 and ox != 0 and not periodic[0]:
                continue
            for oy in range(-1, 2):
                cy = by + oy
                syi = 0
                if periodic[1]:
                    syi = int(np.floor(cy / nby))
                    cy = cy - syi * nby
                elif cy < 0 or cy >= nby:
                    continue
                for oz in range(-rz, rz + 1):
                    cz = bz + oz
                    szi = 0
                    if dim == 3:
                        if periodic[2]:
                            szi = int(np.floor(cz / nbz))
                            cz = cz - szi * nbz
                        elif cz < 0 or cz >= nbz:
                            continue
                    cb = (cx * nby + cy) * nbz + cz
                    for q in range(start[cb], start[cb + 1]):
                        j = order[q]
                        if j == i:
                            continue
                        if j < i:
                            continue
                        # branch with the image shift
                        d2 = 0.0
                        for a in range(dim):
                            sh = h[a, 0] * sxi + h[a, 1] * syi
                            if dim == 3:
                                sh += h[a, 2] * szi
                            da = pos[j, a] + sh - pos[i, a]
                            d2 += da * da
                        cut = radius[i] + radius[j] + skin
                        if d2 < cut * cut:
                            if not count_only:
                                out_i[base + k] = i
                                out_j[base + k] = j
                                out_s[base + k, 0] = sxi
                                out_s[base + k, 1] = syi
                                out_s[base + k, 2] = szi
                            k += 1
        if count_only:
            counts[i] = k


@nb.njit(cache=True, nogil=True)
def _build_once(pos, radius, hinv, h, periodic, nbins, skin, cap):
    """The Verlet list of :func:`_build_pairs` in one pass (its pairs, in its order: by i, then
    bin-neighbour order, then j in bin order; the same distance test, operation for operation),
    into arrays of capacity ``cap`` that double when full. Returns (pi, pj, S) trimmed."""
    n, dim = pos.shape
    nbx = nbins[0]
    nby = nbins[1]
    nbz = nbins[2] if dim == 3 else 1
    nbin_total = nbx * nby * nbz
    gbin = np.empty(n, np.int64)
    for g in range(n):
        sx = hinv[0, 0] * pos[g, 0] + hinv[0, 1] * pos[g, 1]
        sy = hinv[1, 0] * pos[g, 0] + hinv[1, 1] * pos[g, 1]
        sz = 0.0
        if dim == 3:
            sx += hinv[0, 2] * pos[g, 2]
            sy += hinv[1, 2] * pos[g, 2]
            sz = hinv[2, 0] * pos[g, 0] + hinv[2, 1] * pos[g, 1] + hinv[2, 2] * pos[g, 2]
        bx = _bin_of(sx, nbx, periodic[0])
        by = _bin_of(sy, nby, periodic[1])
        bz = _bin_of(sz, nbz, periodic[2]) if dim == 3 else 0
        gbin[g] = (bx * nby + by) * nbz + bz
    start = np.zeros(nbin_total + 1, np.int64)
    for g in range(n):
        start[gbin[g] + 1] += 1
    for b in range(nbin_total):
        start[b + 1] += start[b]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for g in range(n):
        order[fill[gbin[g]]] = g
        fill[gbin[g]] += 1
    cap = max(cap, 16)
    out_i = np.empty(cap, np.int64)
    out_j = np.empty(cap, np.int64)
    out_s = np.empty((cap, 3), np.int8)
    k = 0
    rz = 1 if dim == 3 else 0
    for i in range(n):
        b = gbin[i]
        bz = b % nbz
        by = (b // nbz) % nby
        bx = b // (nbz * nby)
        x0 = pos[i, 0]
        x1 = pos[i, 1]
        x2 = pos[i, 2] if dim == 3 else 0.0
        ri = radius[i]
        for ox in range(-1, 2):
            cx = bx + ox
            sxi = 0
            if periodic[0]:
                sxi = int(np.floor(cx / nbx))
                cx = cx - sxi * nbx
            elif cx < 0 or cx >= nbx:
                continue
            if nbx == 1 and ox != 0 and not periodic[0]:
                continue
            for oy in range(-1, 2):
                cy = by + oy
                syi = 0
                if periodic[1]:
                    syi = int(np.floor(cy / nby))
                    cy = cy - syi * nby
                elif cy < 0 or cy >= nby:
                    continue
                for oz in range(-rz, rz + 1):
                    cz = bz + oz
                    szi = 0
                    if dim == 3:
                        if periodic[2]:
                            szi = int(np.floor(cz / nbz))
                            cz = cz - szi * nbz
                        elif cz < 0 or cz >= nbz:
                            continue
                    # the image shift of this neighbour bin (_build_pairs makes it per candidate)
                    sh0 = h[0, 0] * sxi + h[0, 1] * syi
                    sh1 = h[1, 0] * sxi + h[1, 1] * syi
                    sh2 = 0.0
                    if dim == 3:
                        sh0 += h[0, 2] * szi
                        sh1 += h[1, 2] * szi
                        sh2 = h[2, 0] * sxi + h[2, 1] * syi
                        sh2 += h[2, 2] * szi
                    cb = (cx * nby + cy) * nbz + cz
                    for q in range(start[cb], start[cb + 1]):
                        j = order[q]
                        if j <= i:
                            continue
                        d0 = pos[j, 0] + sh0 - x0
                        d1 = pos[j, 1] + sh1 - x1
                        d2 = d0 * d0 + d1 * d1
                        if dim == 3:
                            d3 = pos[j, 2] + sh2 - x2
                            d2 += d3 * d3
                        cut = ri + radius[j] + skin
                        if d2 < cut * cut:
                            if k == out_i.shape[0]:
                                m = 2 * k
                                ni = np.empty(m, np.int64)
                                nj = np.empty(m, np.int64)
                                ns = np.empty((m, 3), np.int8)
                                ni[:k] = out_i
                                nj[:k] = out_j
                                ns[:k] = out_s
                                out_i = ni
                                out_j = nj
                                out_s = ns
                            out_i[k] = i
                            out_j[k] = j
                            out_s[k, 0] = sxi
                            out_s[k, 1] = syi
                            out_s[k, 2] = szi
                            k += 1
    return out_i[:k].copy(), out_j[:k].copy(), out_s[:k].copy()


def bins_for_cell(h: np.ndarray, periodic, cutoff: float) -> np.ndarray:
    """Number of bins per axis so that each bin's perpendicular width is >= cutoff.

    Along a periodic axis the cell must be wider than the cutoff (so a grain meets at most one
    image of another per direction); a narrower one is refused with a message that says so.
    """
    dim = h.shape[0]
    vol = abs(np.linalg.det(h))
    nbins = np.ones(3, dtype=np.int64)
    for a in range(dim):
        others = [h[:, b] for b in range(dim) if b != a]
        if dim == 2:
            face = np.linalg.norm(others[0])
        else:
            # np.cross's products and differences, without its per-call array handling
            u, v = others
            face = np.linalg.norm(
                np.array([u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]])
            )
        width = vol / face
        if periodic[a] and width <= cutoff:
            raise CellTooSmallError(
                f"periodic cell: width {width:.6g} along axis {a} is not larger than the contact "
                f"cutoff {cutoff:.6g} (2 x largest bounding radius + skin); allowed: a cell wider "
                "than the cutoff (use more grains or a smaller skin)"
            )
        nbins[a] = max(1, int(width // cutoff))
        if periodic[a] and nbins[a] == 2:
            nbins[a] = 1  # with two bins the -1 and +1 neighbours coincide; one bin is simpler
    return nbins


def build_verlet(pos, radius, h, periodic, skin, box_lo=None, box_hi=None, capacity=None):
    """Verlet list (pi, pj, S) with S int8 (P, 3); deterministic order.

    ``h``: cell matrix (periodic axes) or the box spanned by the walls (non-periodic axes; then
    ``pos`` is measured from the box corner by the caller). ``capacity``: an estimate of the
    number of pairs (the last list's): the list is then built in one pass (:func:`_build_once`,
    the same list), else in two (count, then fill).
    """
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    n, dim = pos.shape
    h = np.ascontiguousarray(h, dtype=np.float64)
    periodic3 = np.zeros(3, dtype=np.bool_)
    periodic3[:dim] = periodic
    cutoff = 2.0 * float(np.max(radius)) + skin if n else skin
    nbins = bins_for_cell(h, periodic3[:dim], cutoff)
    hinv = np.linalg.inv(h)
    if capacity is not None:
        return _build_once(pos, radius, hinv, h, periodic3, nbins, skin, int(capacity))
    counts = np.zeros(n, np.int64)
    dummy_i = np.zeros(0, np.int64)
    dummy_s = np.zeros((0, 3), np.int8)
    _build_pairs(pos, radius, hinv, h, periodic3, nbins, skin, True, dummy_i, dummy_i, dummy_s, counts)
    total = int(counts.sum())
    offsets = np.zeros(n, np.int64)
    if n:
        offsets[1:] = np.cumsum(counts)[:-1]
    pi = np.empty(total, np.int64)
    pj = np.empty(total, np.int64)
    ps = np.empty((total, 3), np.int8)
    _build_pairs(pos, radius, hinv, h, periodic3, nbins, skin, False, pi, pj, ps, offsets)
    return pi, pj, ps


def pair_keys(pi, pj, ps, n_grains) -> np.ndarray:
    """A unique int64 key per (i, j, S) for matching pairs between Verlet lists."""
    img = (
        (ps[:, 0].astype(np.int64) + 1) * 9
        + (ps[:, 1].astype(np.int64) + 1) * 3
        + (ps[:, 2].astype(np.int64) + 1)
    )
    return (pi.astype(np.int64) * n_grains + pj.astype(np.int64)) * 27 + img


def grain_pair_csr(pi, pj, n_grains):
    """For each grain, the pairs it belongs to: (offsets (n+1,), pair index, side 0=i / 1=j)."""
    p = np.arange(pi.shape[0], dtype=np.int64)
    g = np.concatenate([pi, pj]).astype(np.int64)
    pair = np.concatenate([p, p])
    side = np.concatenate([np.zeros_like(p), np.ones_like(p)]).astype(np.int8)
    order = np.lexsort((side, pair, g))
    counts = np.bincount(g, minlength=n_grains)
    offsets = np.zeros(n_grains + 1, np.int64)
    offsets[1:] = np.cumsum(counts)
    return offsets, pair[order], side[order]
