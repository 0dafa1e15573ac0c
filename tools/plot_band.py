"""Plot the shear-strain field of a 2D quadrilateral FE² run and its platen-force curve.

Reads the XDMF/HDF5 fields (``fields.h5``) and ``reactions.csv`` that ``femdem run`` writes, in a
process of its own (h5py and DOLFINx's HDF5 must not share a process).

    python tools/plot_band.py results/fe2_biaxial_band [--out band.png] [--height 0.1]
"""

import argparse
import csv
import os

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("--out", default=None)
    ap.add_argument("--height", type=float, default=0.1, help="specimen height (axial strain)")
    a = ap.parse_args(argv)
    # the newest fields file (a restarted run writes fields_from_stepNNNNN.h5)
    files = sorted(
        (fn for fn in os.listdir(a.run_dir) if fn.startswith("fields") and fn.endswith(".h5")),
        key=lambda fn: os.path.getmtime(os.path.join(a.run_dir, fn)),
    )
    f = h5py.File(os.path.join(a.run_dir, files[-1]), "r")
    X = f["Mesh/mesh/geometry"][:]
    T = f["Mesh/mesh/topology"][:]
    keys = sorted(f["Function/strain"].keys(), key=lambda k: float(k.replace("_", ".")))
    poly = X[T[:, [0, 1, 2, 3]]][:, :, :2] if T.shape[1] == 4 else X[T][:, :, :2]
    fig, axs = plt.subplots(1, 3, figsize=(10, 6))
    mid = keys[len(keys) // 3] if len(keys) > 2 else keys[0]
    for ax, k in zip(axs, [mid, keys[-1]]):
        e = f[f"Function/strain/{k}"][:].reshape(-1, 3, 3)
        gam = np.sqrt(((e[:, 0, 0] - e[:, 1, 1]) / 2) ** 2 + e[:, 0, 1] ** 2)
        pc = PolyCollection(poly, array=gam, cmap="viridis")
        ax.add_collection(pc)
        ax.autoscale()
        ax.set_aspect("equal")
        ax.set_title(f"max shear strain, load factor {float(k.replace('_', '.')):.3f}")
        fig.colorbar(pc, ax=ax, shrink=0.6)
        print(
            f"load factor {float(k.replace('_', '.')):.4f}: max shear strain {gam.max():.4g}, "
            f"median {np.median(gam):.4g}, cells above 3 x median: {int((gam > 3 * np.median(gam)).sum())}"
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
