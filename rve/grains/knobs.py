"""The knobs of the cloning algorithm (thesis Sec. 4.4: seven, plus a few further settings)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .radial_mesh import RadialMesh

__all__ = ["METHODS", "INTERPOLATIONS", "PCA_MODELS", "PCA_VARIANCE_DEFAULT", "CloningKnobs"]

METHODS = ("thesis", "pca")
INTERPOLATIONS = ("linear", "cubic")
PCA_MODELS = ("v1", "v2", "v3")
PCA_VARIANCE_DEFAULT = {"v1": 0.95, "v2": 0.8, "v3": 0.8}


@dataclass(frozen=True)
class CloningKnobs:
    """The seven knobs of the cloning algorithm (thesis Sec. 4.4), plus a few settings.

    1. ``cells_across`` (24): cells of the clone's construction grid across its shortest extent.
    2. ``mesh`` (None: 16 x (8 + poles) in 3D for "thesis", 48 x (24 + poles) for "pca",
       64 angles in 2D): the radial mesh used both to extract the parents' radius distributions
       and to develop the embryo.
    3. ``truncation`` (2.5): width of the per-mesh-point radius sampling (the thesis'
       development; method "pca": its residual), in standard deviations; draws beyond are redrawn.
    4. ``output_cells`` (None: the construction grid): cells across the shortest extent of the
       clone's stored level set (its accuracy).
    5. ``roundness_points`` (None: contour spacing g/2 in 2D, all marching-cubes vertices in 3D):
       surface points used to compute roundness at each polishing round;
       ``roundness_smoothing`` (None: :data:`rve.grains.SMOOTHING_DEFAULT`, 0.15 of r_in) the
       corner smoothing of that roundness, of the parents' and of the clones' (one definition
       throughout, so that the mutation report compares like with like).
    6. ``attack`` (0.5): polishing intensity, ``dt = attack g^2 / (2 dim)``; 0 < attack <= 1.
    7. ``polish_iterations`` (2): Laplacian steps per roundness-matching round.

    Not thesis knobs: ``max_rounds`` (60) cap on matching rounds; ``interpolation`` ("linear")
    of the radial surface between mesh points, in angle ("linear" | "cubic");
    ``pca_model`` (None: "v3" in 3D, "v1" in 2D) the model of method "pca" (see the module
    docstring): "v1" PCA of log R (size and shape together), random bootstrap picks; "v2" the size
    split off before the PCA, balanced bootstrap picks, proportions restored after the residual;
    "v3" as v2, with the diameter and proportions sampled jointly with the scores and matched;
    ``pca_variance`` (None: 0.95 for "v1", 0.8 for "v2" and "v3") share of the variance (v1: of log R; v2:
    of its shape part) carried by the jointly sampled principal components; ``pca_bandwidth``
    (0.3) kernel width of the PC-score sampler in standard deviations; ``dtype`` ("float64" |
    "float32") of the stored level sets.
    """

    cells_across: int = 24
    mesh: RadialMesh | None = None
    truncation: float = 2.5
    output_cells: int | None = None
    roundness_points: int | None = None
    roundness_smoothing: float | None = None
    attack: float = 0.5
    polish_iterations: int = 2
    max_rounds: int = 60
    interpolation: str = "linear"
    pca_variance: float | None = None
    pca_bandwidth: float = 0.3
    pca_model: str | None = None
    dtype: str = "float64"

    def __post_init__(self):
        def _int(name, v, lo, none_ok=False):
            if v is None and none_ok:
                return
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
                allowed = f"an integer >= {lo}" + (" or None" if none_ok else "")
                raise ValueError(f"CloningKnobs.{name}: {v!r}; allowed: {allowed}")

        _int("cells_across", self.cells_across, 6)
        if self.mesh is not None and not isinstance(self.mesh, RadialMesh):
            raise ValueError(f"CloningKnobs.mesh: {self.mesh!r}; allowed: None or a RadialMesh")
        t = self.truncation
        if (
            isinstance(t, bool)
            or not isinstance(t, (int, float, np.floating))
            or not (np.isfinite(t) and t >= 0.5)
        ):
            raise ValueError(
                f"CloningKnobs.truncation: {t!r}; allowed: a finite value >= 0.5 (standard deviations)"
            )
        _int("output_cells", self.output_cells, 6, none_ok=True)
        _int("roundness_points", self.roundness_points, 16, none_ok=True)
        rs = self.roundness_smoothing
        if rs is not None and (
            isinstance(rs, bool)
            or not isinstance(rs, (int, float, np.floating))
            or not (np.isfinite(rs) and rs >= 0)
        ):
            raise ValueError(
                f"CloningKnobs.roundness_smoothing: {rs!r}; allowed: None or a finite value >= 0"
            )
        a = self.attack
        if isinstance(a, bool) or not isinstance(a, (int, float, np.floating)) or not (0.0 < a <= 1.0):
            raise ValueError(
                f"CloningKnobs.attack: {a!r}; allowed: 0 < attack <= 1 (stability of the smoother)"
            )
        _int("polish_iterations", self.polish_iterations, 1)
        _int("max_rounds", self.max_rounds, 0)
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"CloningKnobs.interpolation: {self.interpolation!r}; allowed: {INTERPOLATIONS}")
        pv = self.pca_variance
        if pv is not None and (
            isinstance(pv, bool) or not isinstance(pv, (int, float, np.floating)) or not (0.0 < pv <= 1.0)
        ):
            raise ValueError(f"CloningKnobs.pca_variance: {pv!r}; allowed: None or 0 < pca_variance <= 1")
        hb = self.pca_bandwidth
        if (
            isinstance(hb, bool)
            or not isinstance(hb, (int, float, np.floating))
            or not (np.isfinite(hb) and hb >= 0)
        ):
            raise ValueError(f"CloningKnobs.pca_bandwidth: {hb!r}; allowed: a finite value >= 0")
        if self.pca_model is not None and self.pca_model not in PCA_MODELS:
            raise ValueError(
                f"CloningKnobs.pca_model: {self.pca_model!r}; allowed: None or one of {PCA_MODELS}"
            )
        if self.dtype not in ("float64", "float32"):
            raise ValueError(f"CloningKnobs.dtype: {self.dtype!r}; allowed: 'float64' or 'float32'")

    def mesh_for(self, dim: int, method: str = "thesis") -> RadialMesh:
        """The radial mesh: ``mesh`` if set, else the thesis' 16 x (8 + poles) (3D, method
        "thesis"), 48 x (24 + poles) (3D, method "pca"), 64 angles (2D)."""
        if self.mesh is None:
            m = RadialMesh(3, 48, 24) if (dim == 3 and method == "pca") else RadialMesh.default(dim)
        else:
            m = self.mesh
        if m.dim != dim:
            raise ValueError(f"CloningKnobs.mesh: {m.name} is {m.dim}D; the parents are {dim}D")
        return m

    def pca_model_for(self, dim: int) -> str:
        """The PCA model used for grains of dimension dim: ``pca_model``, else "v3" in 3D, "v1" in 2D."""
        return self.pca_model if self.pca_model is not None else ("v3" if dim == 3 else "v1")

    def pca_variance_for(self, model: str) -> float:
        """``pca_variance``, else the model's default (v1 0.95, v2 and v3 0.8)."""
        return float(self.pca_variance) if self.pca_variance is not None else PCA_VARIANCE_DEFAULT[model]

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        m = d.pop("mesh")
        d["mesh"] = None if m is None else [m.dim, m.n_azimuth, m.n_polar]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> CloningKnobs:
        d = dict(d)
        m = d.pop("mesh", None)
        if m is not None:
            m = RadialMesh(int(m[0]), int(m[1]), int(m[2]))
        for k in ("cells_across", "output_cells", "roundness_points", "polish_iterations", "max_rounds"):
            if d.get(k) is not None:
                d[k] = int(d[k])
        return cls(mesh=m, **d)
