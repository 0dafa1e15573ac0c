/* Plain-C twin of rve.geometry.levelset._bank_interp3 / _bank_interp2 (trilinear / bilinear phi and
 * grad phi on a regular grid, thesis Eq. B.1-B.2), for benchmarks/bench_lookup.py: the same
 * arithmetic in the same order, a loop over points that sums every output so nothing is dead code.
 * Built by the benchmark with gcc -O3 and with gcc -O3 -march=native; not part of femdem. */
#include <stdint.h>

#define OUTSIDE 1.0e30

static inline int64_t imin(int64_t a, int64_t b) { return a < b ? a : b; }

double lookup_loop3(const double *phi, int64_t nx, int64_t ny, int64_t nz, double ox, double oy,
                    double oz, double g, const double *pts, int64_t n) {
    double acc = 0.0;
    const double ig = 1.0 / g;
    const int64_t sx = ny * nz;
    for (int64_t p = 0; p < n; ++p) {
        double x = (pts[3 * p] - ox) / g, y = (pts[3 * p + 1] - oy) / g, z = (pts[3 * p + 2] - oz) / g;
        if (!(x >= 0.0 && y >= 0.0 && z >= 0.0 && x <= nx - 1 && y <= ny - 1 && z <= nz - 1)) {
            acc += OUTSIDE;
            continue;
        }
        int64_t i = imin((int64_t)x, nx - 2), j = imin((int64_t)y, ny - 2), k = imin((int64_t)z, nz - 2);
        x -= i;
        y -= j;
        z -= k;
        const double *b = phi + (i * ny + j) * nz + k;
        double c000 = b[0], c001 = b[1], c010 = b[nz], c011 = b[nz + 1];
        double c100 = b[sx], c101 = b[sx + 1], c110 = b[sx + nz], c111 = b[sx + nz + 1];
        double c00 = c000 + (c100 - c000) * x, c10 = c010 + (c110 - c010) * x;
        double c01 = c001 + (c101 - c001) * x, c11 = c011 + (c111 - c011) * x;
        double c0 = c00 + (c10 - c00) * y, c1 = c01 + (c11 - c01) * y;
        double val = c0 + (c1 - c0) * z;
        double dx00 = c100 - c000, dx10 = c110 - c010, dx01 = c101 - c001, dx11 = c111 - c011;
        double dx0 = dx00 + (dx10 - dx00) * y, dx1 = dx01 + (dx11 - dx01) * y;
        double gx = (dx0 + (dx1 - dx0) * z) * ig;
        double gy = ((c10 - c00) * (1.0 - z) + (c11 - c01) * z) * ig;
        double gz = (c1 - c0) * ig;
        acc += val + gx + gy + gz;
    }
    return acc;
}

double lookup_loop2(const double *phi, int64_t nx, int64_t ny, double ox, double oy, double g,
                    const double *pts, int64_t n) {
    double acc = 0.0;
    const double ig = 1.0 / g;
    for (int64_t p = 0; p < n; ++p) {
        double x = (pts[2 * p] - ox) / g, y = (pts[2 * p + 1] - oy) / g;
        if (!(x >= 0.0 && y >= 0.0 && x <= nx - 1 && y <= ny - 1)) {
            acc += OUTSIDE;
            continue;
        }
        int64_t i = imin((int64_t)x, nx - 2), j = imin((int64_t)y, ny - 2);
        x -= i;
        y -= j;
        const double *b = phi + i * ny + j;
        double c00 = b[0], c01 = b[1], c10 = b[ny], c11 = b[ny + 1];
        double a0 = c00 + (c10 - c00) * x, a1 = c01 + (c11 - c01) * x;
        double val = a0 + (a1 - a0) * y;
        double gx = ((c10 - c00) * (1.0 - y) + (c11 - c01) * y) * ig;
        double gy = (a1 - a0) * ig;
        acc += val + gx + gy;
    }
    return acc;
}
