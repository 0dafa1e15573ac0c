"""The measurements behind docs/testing.md's list of rve/grains/radii.py's surviving mutants.

    python tools/radii_mutants.py

Builds the grains of tests/rve/grains/test_radii_unit.py (a disc off the grid, two overlapping
discs, an ellipse, a disc with a thin arc), applies each surviving mutant of the mutation run to a
copy of the function it mutates (a text replacement of the same edit mutmut made), and prints how
far the radius field (64 rays), the inscribed radius and its centre move from the original's; also
the Nelder-Mead iteration counts of the refinement and the refined radius's distance to the exact
largest empty circle of the surface vertices, in grid cells.
"""

from __future__ import annotations

import inspect
import os
import sys
import warnings

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

G = 0.05

#: name -> (function, text, replacement): the surviving mutants' edits
MUTANTS = {
    "rays: k - 2 samples for k + 2": ("_radii_along", "+ 2\n", "- 2\n"),
    "rays: k + 3 samples for k + 2": ("_radii_along", "+ 2\n", "+ 3\n"),
    "rays: 31 bisection steps": ("_radii_along", "n_bisect=30", "n_bisect=31"),
    "rays: clip at k - 3": ("_radii_along", "k - 2)", "k - 3)"),
    "rays: phi <= 0 inside": ("_radii_along", "inside = phi < 0", "inside = phi <= 0"),
    "rays: phi <= 0 in the bisection": ("_radii_along", "ins = v < 0", "ins = v <= 0"),
    "field: rmax x 2.05": ("radius_field", "* 1.05", "* 2.05"),
    "field: rmax + 3 g": ("radius_field", "+ 2 * ls.spacing", "+ 3 * ls.spacing"),
    "field: rmax + 2 / g": ("radius_field", "+ 2 * ls.spacing", "+ 2 / ls.spacing"),
    "field: norm over all vertices": ("radius_field", "axis=1)))", ")))"),
    "field: |v + c|": ("radius_field", "surf.vertices - center", "surf.vertices + center"),
    "inscribed: start mirrored": ("_inscribed", "ls.origin + g *", "ls.origin - g *"),
    "inscribed: simplex 0.5 / g": ("_inscribed", "0.5 * g * np.eye", "0.5 / g * np.eye"),
    "inscribed: maxiter 401": ("_inscribed", "maxiter=400", "maxiter=401"),
    "inscribed: maxiter default": ("_inscribed", ", maxiter=400", ""),
    "inscribed: sign test always": ("_inscribed", "if v[0] < 0 else", "if (v[0] < 0) or True else"),
    "inscribed: sign test <= 0": ("_inscribed", "if v[0] < 0 else", "if v[0] <= 0 else"),
    "inscribed: sign test < 1": ("_inscribed", "if v[0] < 0 else", "if v[0] < 1 else"),
    "inscribed: r0 = +f(x0)": ("_inscribed", "r0 = -f(x0)", "r0 = +f(x0)"),
    "inscribed: > for >=": ("_inscribed", "-res.fun >= r0", "-res.fun > r0"),
}


def grains():
    from rve import geometry

    def grid(lo, hi):
        ax = G * np.arange(lo, hi)
        return ax, np.stack(np.meshgrid(ax, ax, indexing="ij"), axis=-1)

    c = np.array([0.37 * G, 0.61 * G])
    _, x = grid(-14, 15)
    disc = geometry.LevelSet(np.linalg.norm(x - c, axis=-1) - 0.5, np.array([-14 * G] * 2), G)
    c1, c2 = np.array([0.25, 0.2]), np.array([-0.3, -0.25])
    ax, x = grid(-14, 19)
    phi = np.minimum(np.linalg.norm(x - c1, axis=-1) - 0.5, np.linalg.norm(x - c2, axis=-1) - 0.3)
    lobes = geometry.LevelSet(phi, np.array([ax[0]] * 2), G)
    ax, x = grid(-14, 22)
    r = np.linalg.norm(x, axis=-1)
    t = np.arctan2(x[..., 1], x[..., 0])
    arc = np.maximum(np.abs(r - 0.80) - 0.015, (np.abs(t) - np.radians(30)) * r)
    e = np.array([np.cos(np.radians(20)), np.sin(np.radians(20))])
    s, n = x @ e, np.abs(x @ np.array([-e[1], e[0]]))
    bridge = np.maximum(n - 0.075, np.maximum(0.45 - s, s - 0.79))
    arcls = geometry.LevelSet(np.minimum(r - 0.5, np.minimum(arc, bridge)), np.array([ax[0]] * 2), G)
    return {"disc": disc, "lobes": lobes, "ellipse": geometry.ellipse(2.0, 1.2, spacing=G), "arc": arcls}


def arc_inside(ls, theta, n=35001):
    """Length of the ray at theta inside the grain beyond r = 0.55 (the arc and the bridge)."""
    r = np.linspace(0.55, 0.95, n)
    v = ls.evaluate(np.stack([r * np.cos(theta), r * np.sin(theta)], axis=1))[0]
    return float(np.sum(v < 0) * (r[1] - r[0]))


def main() -> int:
    warnings.simplefilter("ignore")
    from scipy import optimize
    from scipy.spatial import Voronoi, cKDTree

    import rve.grains.radii as R
    from rve.grains import RadialMesh
    from rve.grains.surface import surface

    ls = grains()
    mesh = RadialMesh(2, 64)

    def fields():
        return {
            "ellipse": R.radius_field(ls["ellipse"], mesh),
            "ellipse, centre (0.6, 0)": R.radius_field(ls["ellipse"], mesh, center=[0.6, 0.0]),
            "disc": R.radius_field(ls["disc"], mesh),
            "arc": R.radius_field(ls["arc"], mesh, center=[0, 0], axes=np.eye(2)),
        }

    def inscribed():
        return {k: R._inscribed(ls[k], surface(ls[k])) for k in ("disc", "lobes", "ellipse")}

    f0, i0 = fields(), inscribed()
    nits, orig = [], optimize.minimize

    def spy(*a, **k):
        res = orig(*a, **k)
        nits.append(res.nit)
        return res

    R.optimize.minimize = spy
    inscribed()
    R.optimize.minimize = orig
    print(f"Nelder-Mead iterations (disc, lobes, ellipse): {nits}")
    for k in ("disc", "ellipse"):
        v = surface(ls[k]).vertices
        p = Voronoi(v).vertices
        p = p[ls[k].evaluate(p)[0] < 0]
        ref = cKDTree(v).query(p)[0].max()
        print(f"{k}: refined r_in - largest empty circle = {(i0[k][1] - ref) / G:+.2e} cells")
    for name, (fn, a, b) in MUTANTS.items():
        src = inspect.getsource(getattr(R, fn))
        assert a in src, name
        ns: dict = {}
        exec(src.replace(a, b, 1), R.__dict__, ns)
        old = getattr(R, fn)
        setattr(R, fn, ns[fn])
        try:
            if fn == "_inscribed":
                got = inscribed()
                dr = {k: abs(got[k][1] - i0[k][1]) for k in got}
                dc = {k: float(np.abs(got[k][0] - i0[k][0]).max()) for k in got}
                print(
                    f"{name:36s} |d r_in| {max(dr.values()):.1e}; |d centre| "
                    + ", ".join(f"{k} {v:.1e}" for k, v in dc.items())
                )
            else:
                got = fields()
                d = {k: np.abs(got[k] - f0[k]) for k in got}
                line = f"{name:36s} max |d R| {max(v.max() for v in d.values()):.1e}"
                bad = np.flatnonzero(d["arc"] > 1e-6)
                for k in bad:
                    th = mesh.angles()[k]
                    line += (
                        f"\n    arc ray at {np.degrees(th):.1f} deg: original {f0['arc'][k]:.3f}, mutant"
                        f" {got['arc'][k]:.3f}; it crosses {arc_inside(ls['arc'], th):.4f} of the grain"
                        f" beyond r = 0.55 (sample step {0.5 * G:.3f})"
                    )
                print(line)
        finally:
            setattr(R, fn, old)
    return 0


if __name__ == "__main__":
    sys.exit(main())
