"""Clone libraries: a versioned .npz file of grain templates, their descriptors and provenance.

One ``.npz`` (``FORMAT = "femdem-clonelib"``, ``VERSION = 2``) holds, for ``count`` grains:

    meta                    JSON (uint8): format, version, dim, count, rve_version, dtype and the
                            generating settings (cloning method, knobs, seed, ...)
    phi_flat, phi_offset, phi_shape (count, 3), origin (count, dim), spacing (count,)
                            the level sets as given (float32 or float64: the dtype knob)
    body_shift (count, dim) origin shift to the template's body frame (centroid at 0)
    node_flat, node_weight_flat, node_offset, node_count   surface nodes (rve.geometry, B.4)
    volume, inertia (count, 3, 3), radius                  mass properties (B.3-B.5), per unit density
    desc.<field>            one array per Descriptors field, stacked over grains (ragged
                            corner_radii / corner_weights concatenated, with desc.corner_offsets)

Nodes and inertia are those of the body frame (centroid at 0) that RVE packings use, so a library
loads without recomputing them. Version 1 files were HDF5; HDF5 through h5py
cannot share a process with the HDF5 that the DOLFINx wheel loads, so the FE² solver could not
have read them. Files are written atomically (:func:`rve.util.files.atomic_write`). A reader
refuses another format or a newer version with a ValueError that says which.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, fields

import numpy as np

from ..geometry.levelset import LevelSet
from ..geometry.template import GrainTemplate
from ..util.files import atomic_write
from .descriptors import Descriptors
from .radial_mesh import RadialMesh

__all__ = ["FORMAT", "VERSION", "CloneLibrary", "save_library", "load_library", "save_clones", "is_library"]

FORMAT = "femdem-clonelib"
VERSION = 2
_RAGGED = ("corner_radii", "corner_weights")


@dataclass(frozen=True, eq=False)
class CloneLibrary:
    """What :func:`load_library` returns: level sets (body frame), descriptors (or None), meta,
    version and the grain templates (:class:`rve.geometry.GrainTemplate`)."""

    levelsets: list
    descriptors: list | None
    meta: dict
    version: int
    templates: list

    def __len__(self) -> int:
        return len(self.levelsets)

    def __iter__(self):  # levelsets, descriptors = load_library(path)
        return iter((self.levelsets, self.descriptors))


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, RadialMesh):
        return {"dim": obj.dim, "n_azimuth": obj.n_azimuth, "n_polar": obj.n_polar}
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if obj is None or isinstance(obj, (str, int, float, bool)):
        return obj
    raise ValueError(f"meta: value {obj!r} of type {type(obj).__name__} is not JSON-serializable")


def is_library(path) -> bool:
    """True when ``path`` is a clone library (by its contents, not its name)."""
    try:
        z = np.load(os.fspath(path), allow_pickle=False)
    except (OSError, ValueError):
        return False
    if not isinstance(z, np.lib.npyio.NpzFile):  # a plain .npy array
        return False
    with z:
        if "meta" not in z.files:
            return False
        try:
            return json.loads(bytes(z["meta"]).decode()).get("format") == FORMAT
        except (ValueError, UnicodeDecodeError):
            return False


def save_library(
    path, levelsets, descriptors=None, meta=None, *, dtype=None, templates=None, template_kw=None
) -> str:
    """Write grains (level sets + templates + descriptors + meta) to a clone library at ``path``.

    levelsets: one :class:`LevelSet` per grain. templates: None (built here with
    ``GrainTemplate.from_levelset(ls, **template_kw)``) or one GrainTemplate per grain.
    descriptors: None, or one :class:`~rve.grains.Descriptors` per grain.
    dtype: None (float64), "float32" or "float64" for phi (the float32 knob halves the file).
    Returns the path. Atomic: a crash never leaves a half-written file at ``path``.
    """
    from rve import __version__ as rve_version

    lss = list(levelsets)
    if not lss:
        raise ValueError("levelsets: empty; allowed: at least one LevelSet")
    for i, ls in enumerate(lss):
        if not isinstance(ls, LevelSet):
            raise ValueError(f"levelsets[{i}]: {type(ls).__name__}; allowed: LevelSet")
    dims = {ls.dim for ls in lss}
    if len(dims) != 1:
        raise ValueError(f"levelsets: mixes dimensions {sorted(dims)}; allowed: one dimension")
    dim = dims.pop()
    if dtype not in (None, "float32", "float64", np.float32, np.float64):
        raise ValueError(f"dtype: {dtype!r}; allowed: None, 'float32' or 'float64'")
    fdt = np.dtype(np.float64 if dtype is None else dtype)
    if descriptors is not None:
        descriptors = list(descriptors)
        if len(descriptors) != len(lss):
            raise ValueError(
                f"descriptors: {len(descriptors)} for {len(lss)} level sets; allowed: one per level set"
            )
        for i, d in enumerate(descriptors):
            if not isinstance(d, Descriptors):
                raise ValueError(f"descriptors[{i}]: {type(d).__name__}; allowed: Descriptors")
    if templates is None:
        templates = [GrainTemplate.from_levelset(ls, **(template_kw or {})) for ls in lss]
    templates = list(templates)
    if len(templates) != len(lss):
        raise ValueError(f"templates: {len(templates)} for {len(lss)} level sets; allowed: one per level set")
    n = len(lss)
    arrays = {
        "phi_flat": np.concatenate([ls.phi.ravel().astype(fdt) for ls in lss]),
        "phi_offset": np.concatenate([[0], np.cumsum([ls.phi.size for ls in lss])[:-1]]).astype(np.int64),
        "phi_shape": np.array([list(ls.shape) + [1] * (3 - dim) for ls in lss], dtype=np.int64),
        "origin": np.array([ls.origin for ls in lss], dtype=np.float64).reshape(n, dim),
        "spacing": np.array([ls.spacing for ls in lss], dtype=np.float64),
        # template body frame = the level set moved so that its centroid is at 0
        "body_shift": np.array([t.levelset.origin - ls.origin for t, ls in zip(templates, lss)]).reshape(
            n, dim
        ),
        "node_flat": np.concatenate([t.nodes for t in templates]),
        "node_weight_flat": np.concatenate([t.node_weights for t in templates]),
        "node_count": np.array([t.n_nodes for t in templates], dtype=np.int64),
        "volume": np.array([t.volume for t in templates]),
        "radius": np.array([t.radius for t in templates]),
        "inertia": np.array(
            [np.pad(t.inertia, ((0, 3 - t.inertia.shape[0]), (0, 3 - t.inertia.shape[1]))) for t in templates]
        ),
        "principal_moments": np.array(
            [np.pad(t.principal_moments, (0, 3 - len(t.principal_moments))) for t in templates]
        ),
        "principal_axes": np.array(
            [np.pad(t.principal_axes, ((0, 3 - dim), (0, 3 - dim))) for t in templates]
        ),
    }
    arrays["node_offset"] = np.concatenate([[0], np.cumsum(arrays["node_count"])[:-1]]).astype(np.int64)
    if descriptors is not None:
        dicts = [d.to_dict() for d in descriptors]
        for fld in fields(Descriptors):
            name = fld.name
            vals = [d[name] for d in dicts]
            if name in _RAGGED:
                arrs = [np.asarray(v, dtype=np.float64).reshape(-1) for v in vals]
                arrays[f"desc.{name}"] = np.concatenate(arrs) if arrs else np.zeros(0)
                if name == "corner_radii":
                    arrays["desc.corner_offsets"] = np.concatenate([[0], np.cumsum([len(a) for a in arrs])])
                continue
            arr = np.asarray(vals)
            if arr.dtype == object:
                raise ValueError(
                    f"descriptors: field {name!r} has different shapes across grains; "
                    "allowed: descriptors on one radial mesh"
                )
            arrays[f"desc.{name}"] = arr
    head = {
        "format": FORMAT,
        "version": VERSION,
        "dim": dim,
        "count": n,
        "rve_version": rve_version,
        "dtype": fdt.name,
        "names": [t.name for t in templates],
        "meta": _jsonable({} if meta is None else meta),
    }
    arrays["meta"] = np.frombuffer(json.dumps(head).encode(), dtype=np.uint8)
    p = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(p)), exist_ok=True)
    return atomic_write(
        p, lambda fh: np.savez_compressed(fh, **arrays), binary=True, what="the clone library"
    )


def load_library(path) -> CloneLibrary:
    """Read a clone library: ``CloneLibrary(levelsets, descriptors or None, meta, version,
    templates)``; ``levelsets, descriptors = load_library(path)`` also works."""
    p = os.fspath(path)
    if not os.path.exists(p):
        raise ValueError(f"path: {p!r} does not exist")
    try:
        z = np.load(p, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise ValueError(f"path: {p!r} is not a clone library (.npz) ({exc})") from exc
    with z:
        if "meta" not in z.files:
            raise ValueError(f"path: {p!r}: no 'meta' entry; allowed: a {FORMAT!r} file")
        head = json.loads(bytes(z["meta"]).decode())
        if head.get("format") != FORMAT:
            raise ValueError(f"path: {p!r}: format {head.get('format')!r}; allowed: {FORMAT!r}")
        version = int(head.get("version", -1))
        if version != VERSION:
            raise ValueError(
                f"path: {p!r}: clone-library version {version}; this reader supports version "
                f"{VERSION} (version 1 was HDF5: regenerate it with `femdem clone`)"
            )
        d = {k: z[k] for k in z.files}
    dim, n = int(head["dim"]), int(head["count"])
    lss, temps = [], []
    for i in range(n):
        shp = tuple(int(v) for v in d["phi_shape"][i][:dim])
        off = int(d["phi_offset"][i])
        phi = d["phi_flat"][off : off + int(np.prod(shp))].reshape(shp)
        ls = LevelSet(phi, d["origin"][i], float(d["spacing"][i]))
        lss.append(ls)
        body = ls.translated(d["body_shift"][i])
        no, nc = int(d["node_offset"][i]), int(d["node_count"][i])
        ishape = (1, 1) if dim == 2 else (3, 3)
        temps.append(
            GrainTemplate(
                dim=dim,
                levelset=body,
                nodes=d["node_flat"][no : no + nc],
                node_weights=d["node_weight_flat"][no : no + nc],
                volume=float(d["volume"][i]),
                inertia=d["inertia"][i][: ishape[0], : ishape[1]],
                principal_moments=d["principal_moments"][i][:dim],
                principal_axes=d["principal_axes"][i][:dim, :dim],
                radius=float(d["radius"][i]),
                kind="levelset",
                disc_radius=float("nan"),
                name=head.get("names", [""] * n)[i],
            )
        )
    descs = None
    if any(k.startswith("desc.") for k in d):
        off = d.get("desc.corner_offsets")
        descs = []
        for i in range(n):
            row = {}
            for fld in fields(Descriptors):
                name = fld.name
                col = d[f"desc.{name}"]
                row[name] = col[off[i] : off[i + 1]] if name in _RAGGED else col[i]
            descs.append(Descriptors.from_dict(row))
    return CloneLibrary(
        levelsets=lss, descriptors=descs, meta=head.get("meta", {}), version=version, templates=temps
    )


def save_clones(
    path, clones, *, dtype=None, extra_meta: dict | None = None, template_kw: dict | None = None
) -> str:
    """Save a :class:`rve.grains.CloneSet`: its level sets, descriptors and generating settings
    (method, knobs, seed, mesh), plus the target / embryo roundness and polishing rounds.
    template_kw: passed to ``GrainTemplate.from_levelset`` (e.g. ``max_node_spacing_fraction``
    = 0.2 for fewer surface nodes than the default 0.08 d) and recorded in the meta."""
    meta = dict(clones.meta())
    meta["target_roundness"] = np.asarray(clones.target_roundness).tolist()
    meta["embryo_roundness"] = np.asarray(clones.embryo_roundness).tolist()
    meta["polish_rounds"] = np.asarray(clones.polish_rounds).tolist()
    if extra_meta:
        meta.update(extra_meta)
    if template_kw:
        meta["template_kw"] = dict(template_kw)
    return save_library(
        path, clones.levelsets, clones.descriptors, meta, dtype=dtype, template_kw=template_kw
    )
