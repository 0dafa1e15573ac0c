"""Read the fields index back without DOLFINx (h5py and the XML of ``fields.xdmf``).

HDF5 from h5py and from the DOLFINx wheel cannot share a process, so this is for scripts and
tests that read results (``python -c "from femdem.io.fieldindex import read_fields; ..."``).
"""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET

__all__ = ["read_index", "read_fields", "INDEX", "FOLDER"]

INDEX = "fields.xdmf"
FOLDER = "fields"


def read_index(out_dir: str) -> list[dict]:
    """The steps listed in ``<out_dir>/fields/index.json`` ([] when there is none or it is unreadable)."""
    try:
        with open(os.path.join(out_dir, FOLDER, "index.json")) as fh:
            steps = json.load(fh)["steps"]
        return [dict(s) for s in steps if isinstance(s, dict)]
    except (OSError, ValueError, KeyError, TypeError):
        return []


def read_fields(out_dir: str) -> list[dict]:
    """Every grid of ``fields.xdmf``: ``{"time": load factor, "name": ..., field name: array}``,
    read from the HDF5 files it references (so a missing or corrupt file raises)."""
    import h5py
    import numpy as np

    root = ET.parse(os.path.join(out_dir, INDEX)).getroot()
    out = []
    for grid in root.iter("Grid"):
        if grid.get("GridType") != "Uniform":
            continue
        rec = {"name": grid.get("Name"), "time": float(grid.find("Time").get("Value"))}
        for tag in ("Topology", "Geometry", "Attribute"):
            for el in grid.findall(tag):
                item = el.find("DataItem")
                fname, _, dset = item.text.strip().partition(":")
                with h5py.File(os.path.join(out_dir, fname), "r") as h5:
                    data = np.array(h5[dset])
                dims = tuple(int(d) for d in item.get("Dimensions").split())
                if data.shape != dims:
                    raise ValueError(f"{fname}:{dset} has shape {data.shape}, the index says {dims}")
                rec[el.get("Name", tag.lower())] = data
        out.append(rec)
    return out
