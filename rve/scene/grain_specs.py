"""The ``[grains]`` section of an RVE scene: sizes and grain templates, and the files they read.

Shapes per dimension are in :data:`SHAPES`; what each shape's parameters mean is in
docs/rve_scenes.md. Image templates read a binary or labelled mask (.npy / .npz); library
templates a clone library (:mod:`rve.grains.library`), one template per grain.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..util.validation import MISSING, SceneError, TableReader, fail

__all__ = ["SHAPES", "ALL_SHAPES", "TemplateSpec", "read_grains", "library_info", "read_library", "read_mask"]

SHAPES = {
    2: ("disc", "ellipse", "polygon", "superellipse", "image", "library"),
    3: ("sphere", "ellipsoid", "polyhedron", "superquadric", "image", "library"),
}
ALL_SHAPES = (
    "disc",
    "sphere",
    "ellipse",
    "ellipsoid",
    "polygon",
    "polyhedron",
    "superellipse",
    "superquadric",
    "image",
    "library",
)


@dataclass(frozen=True)
class TemplateSpec:
    """One grain template: shape, its parameters (validated), fraction, level-set resolution."""

    shape: str
    params: dict
    fraction: float | None
    name: str
    cells_across: int = 40
    node_spacing_fraction: float = 0.08
    levelset: bool = True  # False only for analytic discs / spheres
    file: str | None = None  # resolved path (image, library)
    where: str = ""  # the scene field it came from, for messages


def library_info(path) -> dict:
    """Format, version, dim and count of a clone library, from its header only."""
    import json

    try:
        from ..grains.library import FORMAT, VERSION
    except ImportError as exc:
        raise ValueError(f"rve.grains.library is not available in this installation ({exc})") from None
    try:
        with np.load(path, allow_pickle=False) as z:
            a = json.loads(bytes(z["meta"]).decode())
    except (OSError, ValueError, KeyError) as exc:
        raise ValueError(f"not a clone library (.npz) ({exc})") from None
    fmt = a.get("format")
    if fmt != FORMAT:
        raise ValueError(f"format {fmt!r}, not {FORMAT!r}")
    version = int(a.get("version", -1))
    if version != VERSION:
        raise ValueError(f"clone-library version {version}; this reader supports {VERSION}")
    return {"format": fmt, "version": version, "dim": int(a["dim"]), "count": int(a["count"])}


def read_library(path, count: int | None = None) -> list:
    """The level sets of a clone library (:func:`rve.grains.load_library`), the first ``count``."""
    from ..grains.library import load_library

    ls = list(load_library(path).levelsets)
    return ls if count is None else ls[:count]


def _read_mask_meta(path: str, key: str | None):
    """(ndim, shape) of an image file without loading it all (npy: memory map)."""
    ext = os.path.splitext(path)[1].lower()
    if ext == ".npy":
        a = np.load(path, mmap_mode="r", allow_pickle=False)
        return a.ndim, a.shape
    if ext == ".npz":
        with np.load(path, allow_pickle=False) as z:
            names = list(z.files)
            if key is None:
                if not names:
                    raise ValueError("no arrays in the file")
                key = names[0]
            if key not in names:
                raise KeyError(key)
            a = z[key]
            return a.ndim, a.shape
    raise ValueError(f"extension {ext!r}")


def read_mask(path: str, key: str | None = None, label: int | None = None) -> np.ndarray:
    """Boolean mask of an image file (.npy / .npz): ``== label`` or non-zero."""
    ext = os.path.splitext(path)[1].lower()
    if ext == ".npy":
        a = np.load(path, allow_pickle=False)
    else:
        with np.load(path, allow_pickle=False) as z:
            a = z[key or z.files[0]]
    return (a == label) if label is not None else (a != 0)


def read_grains(raw, dim, base) -> dict:
    """The ``[grains]`` table: n, density, sizes (and their mean diameter d_mean) and the templates
    (relative ``file`` paths from ``base``)."""
    t = TableReader(raw, "grains")
    n = t.int("n", 100, lo=2)
    density = t.num("density", 2650.0, lo=0, lo_open=True)
    sizes, d_mean = _sizes(t.get("sizes", {"kind": "uniform", "low": 0.8e-3, "high": 1.2e-3}), "grains.sizes")
    raw_t = t.get("templates", [{"shape": "disc" if dim == 2 else "sphere"}])
    if not isinstance(raw_t, list) or not raw_t:
        raise fail("grains.templates", raw_t, "a non-empty list of tables ([[grains.templates]])")
    templates = []
    for i, rt in enumerate(raw_t):
        templates.extend(_template(rt, f"grains.templates[{i}]", dim, base))
    t.done()
    fr = [tp.fraction for tp in templates]
    if any(f is not None for f in fr):
        if any(f is None for f in fr):
            raise fail("grains.templates", [f for f in fr], "a fraction on every template or on none")
        if not math.isclose(sum(fr), 1.0, rel_tol=0, abs_tol=1e-6):
            raise fail("grains.templates[*].fraction", fr, "fractions summing to 1")
    return {"n": n, "density": density, "sizes": sizes, "d_mean": d_mean, "templates": templates}


def _sizes(raw, where):
    from ..packing import SizeDistribution

    t = TableReader(raw, where)
    kind = t.str("kind", MISSING, ("uniform", "lognormal", "grading"))
    if kind == "uniform":
        low = t.num("low", lo=0, lo_open=True)
        high = t.num("high", lo=0, lo_open=True)
        if high < low:
            raise fail(f"{where}.high", high, f">= low ({low})")
        sd, d = SizeDistribution("uniform", low=low, high=high), 0.5 * (low + high)
    elif kind == "lognormal":
        mean = t.num("mean", lo=0, lo_open=True)
        std = t.num("std", lo=0)
        sd, d = SizeDistribution("lognormal", mean=mean, std=std), mean
    else:
        s = tuple(t.vector("sizes", positive=True))
        p = tuple(t.vector("passing"))
        if len(s) < 2 or any(b <= a for a, b in zip(s, s[1:])):
            raise fail(f"{where}.sizes", list(s), ">= 2 ascending sizes > 0")
        if len(p) != len(s) or any(b < a for a, b in zip(p, p[1:])) or p[0] < 0 or p[-1] != 1:
            raise fail(
                f"{where}.passing", list(p), f"{len(s)} non-decreasing fractions in [0, 1] ending at 1"
            )
        sd, d = SizeDistribution("grading", sizes=s, passing=p), float(np.interp(0.5, p, s))
    t.done()
    return sd, d


_SHAPE_PARAMS = {
    "ellipse": ("a", "b"),
    "ellipsoid": ("a", "b", "c"),
    "superellipse": ("a", "b", "n"),
    "superquadric": ("a", "b", "c", "e1", "e2"),
}


def _template(raw, where, dim, base) -> list:
    t = TableReader(raw, where)
    shape = t.str("shape", MISSING)
    if shape not in ALL_SHAPES:
        raise fail(f"{where}.shape", shape, "one of " + ", ".join(map(repr, SHAPES[dim])))
    if shape not in SHAPES[dim]:
        raise fail(f"{where}.shape", shape, f"for dim {dim}: " + ", ".join(map(repr, SHAPES[dim])))
    fraction = t.num("fraction", None, lo=0, hi=1)
    name = t.str("name", shape)
    params: dict = {}
    levelset = True
    file_path = None
    cells = t.int("cells_across", 40, lo=8)
    nsf = t.num("node_spacing_fraction", 0.08, lo=0.005, hi=0.5)
    if shape in ("disc", "sphere"):
        levelset = t.bool("levelset", False)
    elif shape in _SHAPE_PARAMS:
        for k in _SHAPE_PARAMS[shape]:
            params[k] = t.num(k, lo=0, lo_open=True)
        if shape == "superellipse" and params["n"] < 1:
            raise fail(f"{where}.n", params["n"], "a finite number >= 1 (convex superellipse)")
        if shape == "superquadric":
            for k in ("e1", "e2"):
                if params[k] > 2:
                    raise fail(f"{where}.{k}", params[k], "0 < value <= 2 (convex superquadric)")
    elif shape == "polygon":
        if t.has("vertices") and t.has("sides"):
            raise fail(f"{where}.sides", t.data["sides"], "either vertices or sides, not both")
        if t.has("sides"):
            params["sides"] = t.int("sides", lo=3)
            params["circumradius"] = t.num("circumradius", 1.0, lo=0, lo_open=True)
        elif t.has("vertices"):
            params["vertices"] = t.points("vertices", 2, 3)
        else:
            raise SceneError(f"{where}.vertices is missing; allowed: vertices = [[x, y], ...] or sides = n")
        params["corner_radius"] = t.num("corner_radius", 0.0, lo=0)
    elif shape == "polyhedron":
        params["vertices"] = t.points("vertices", 3, 4)
        params["corner_radius"] = t.num("corner_radius", 0.0, lo=0)
    elif shape in ("image", "library"):
        f = t.str("file", MISSING)
        file_path = str(Path(f) if os.path.isabs(f) else Path(base) / f)
        if not os.path.isfile(file_path):
            raise fail(f"{where}.file", f, f"an existing file (looked for {file_path})")
        if shape == "image":
            key = t.str("key", None)
            params["key"] = key
            lab = t.get("label", None)
            if lab is not None and (not isinstance(lab, int) or isinstance(lab, bool)):
                raise fail(f"{where}.label", lab, "an integer label")
            params["label"] = lab
            params["spacing"] = t.num("spacing", 1.0, lo=0, lo_open=True)
            params["smooth"] = t.num("smooth", 1.5, lo=0)
            try:
                nd, _shape = _read_mask_meta(file_path, key)
            except KeyError:
                raise fail(f"{where}.key", key, "the name of an array in the .npz file") from None
            except Exception as exc:  # noqa: BLE001
                raise fail(f"{where}.file", f, f"a .npy or .npz image ({exc})") from None
            if nd != dim:
                raise fail(f"{where}.file", f, f"a {dim}D mask for rve.dim = {dim} (the file holds {nd}D)")
        else:
            count = t.int("count", None, lo=1)
            # the templates as the library stores them (nodes, mass properties), not rebuilt
            # from its level sets at this template's node spacing
            stored = t.bool("stored", False)
            try:
                meta = library_info(file_path)
            except ValueError as exc:
                raise fail(
                    f"{where}.file",
                    f,
                    f"a clone library (rve.grains.library) as `femdem clone` writes ({exc})",
                ) from None
            if meta["dim"] != dim:
                raise fail(f"{where}.file", f, f"a {dim}D library for rve.dim = {dim} (it is {meta['dim']}D)")
            total = meta["count"]
            k = total if count is None else min(count, total)
            t.done()
            share = None if fraction is None else fraction / k
            return [
                TemplateSpec(
                    shape="library",
                    params={"index": i, "stored": True} if stored else {"index": i},
                    fraction=share,
                    name=f"{name}[{i}]",
                    cells_across=cells,
                    node_spacing_fraction=nsf,
                    levelset=True,
                    file=file_path,
                    where=where,
                )
                for i in range(k)
            ]
    t.done()
    return [
        TemplateSpec(
            shape=shape,
            params=params,
            fraction=fraction,
            name=name,
            cells_across=cells,
            node_spacing_fraction=nsf,
            levelset=levelset,
            file=file_path,
            where=where,
        )
    ]
