"""Plot the shear-strain field of a 2D quadrilateral FE² run and its platen-force curve.

Reads the field index (``fields/index.json``: one HDF5 file per written step) and
``reactions.csv`` that ``femdem run`` writes, in a process of its own (h5py and DOLFINx's HDF5
must not share a process).

    python tools/plot_band.py results/fe2_biaxial_band [--out band.png] [--height 0.1]
"""

import argparse
import csv
import json
import os
import sys

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from femdem.io.localization import height_profile  # noqa: E402  (numpy only: no DOLFINx here)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("--out", default=None)
    ap.add_argument("--height", type=float, default=0.1, help="specimen height (axial strain)")
    ap.add_argument(
        "--slices",
        type=int,
        default=4,
        help="print the mean shear strain of this many horizontal slices, bottom to top",
    )
    ap.add_argument(
        "--legacy-2d-tensors",
        action="store_true",
        help="fields written before commit 7964c6c: a 2D tensor stored as its 4 components, then zeros",
    )
    a = ap.parse_args(argv)
    # the field index femdem writes (femdem/io/fields.py): one HDF5 file per written step and
    # one mesh file per run segment (a restart starts a segment)
    folder = os.path.join(a.run_dir, "fields")
    with open(os.path.join(folder, "index.json")) as fh:
        steps = json.load(fh)["steps"]
    if not steps:
        raise SystemExit(f"{folder}: no field steps written yet")

    def h5(name):
        return h5py.File(os.path.join(folder, os.path.splitext(name)[0] + ".h5"), "r")

    def strain_of(entry):
        with h5(entry["xdmf"]) as f:
            g = f["Function/strain"]
            return g[sorted(g.keys())[-1]][:]

    def shear_of(entry):  # the largest in-plane shear strain of each cell
        raw = strain_of(entry)
        if a.legacy_2d_tensors:
            xx, xy, yy = raw[:, 0], raw[:, 1], raw[:, 3]
        else:  # 9 row-major components (femdem/io/fields.py)
            xx, xy, yy = raw[:, 0], raw[:, 1], raw[:, 4]
        return np.sqrt(((xx - yy) / 2) ** 2 + xy**2)

    meshes = {}

    def cells_of(entry):  # each step with the mesh of its segment (a restart may reorder cells)
        if entry["mesh"] not in meshes:  # one read per segment, not per step
            with h5(entry["mesh"]) as m:
                X, T = m["Mesh/mesh/geometry"][:], m["Mesh/mesh/topology"][:]
            meshes[entry["mesh"]] = X[T][:, :, :2]
        return meshes[entry["mesh"]]

    fig, axs = plt.subplots(1, 3, figsize=(10, 6))
    mid = steps[len(steps) // 3] if len(steps) > 2 else steps[0]
    for ax, entry in zip(axs, [mid, steps[-1]]):
        poly = cells_of(entry)
        k = str(entry["time"])
        gam = shear_of(entry)
        pc = PolyCollection(poly, array=gam, cmap="viridis")
        ax.add_collection(pc)
        ax.autoscale()
        ax.set_aspect("equal")
        ax.set_title(f"max shear strain, load factor {float(k):.3f}")
        fig.colorbar(pc, ax=ax, shrink=0.6)
        print(
            f"load factor {float(k):.4f}: max shear strain {gam.max():.4g}, "
            f"median {np.median(gam):.4g}, cells above 3 x median: {int((gam > 3 * np.median(gam)).sum())}"
        )
    for entry in steps[1:]:  # the profile from the bottom platen to the top, every written step
        means = height_profile(cells_of(entry).mean(axis=1), shear_of(entry), a.slices)
        print(
            f"load factor {float(entry['time']):.4f}: mean shear strain by height, bottom to top (%): "
            + " / ".join(f"{100 * m:.2f}" for m in means)
        )
    rows = list(csv.DictReader(open(os.path.join(a.run_dir, "reactions.csv"))))
    axs[2].plot(
        [-100 * float(r["u_top_y"]) / a.height for r in rows], [-float(r["F_top_y"]) for r in rows], "o-"
    )
    axs[2].set_xlabel("axial strain (%)")
    axs[2].set_ylabel("platen force (N per m)")
    fig.tight_layout()
    out = a.out or os.path.join(a.run_dir, "band.png")
    fig.savefig(out, dpi=80)
    print(out)


if __name__ == "__main__":
    main()
