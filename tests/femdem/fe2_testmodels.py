"""Small material-point models used by the FE² tests (not part of the package).

- ``CubicElastic``: s = D e + c e^3 (componentwise on Voigt strain), tangent D + diag(3 c e^2):
  a hyperelastic (potential W = e.De/2 + c sum e_i^4/4), mildly nonlinear model for Newton-rate
  tests.
- ``BrittleNaN``: linear elastic, but returns NaN when |de|_max of a step exceeds ``threshold``
  (forces the step-cut logic).
- ``NoisyElastic``: linear elastic plus a deterministic, non-smooth stress noise of relative size
  ``eta`` (a hash of the strain): like a DEM RVE, same input gives the same output, but Newton
  cannot converge below the noise.
- ``SoftTangent``: the cubic model of ``CubicElastic`` that reports ``scale`` x its true tangent
  (a too-soft tangent overshoots: the line search must rescue it).
- ``Crashing``: linear elastic that raises after ``Crashing.crash_after`` commits (global knob)
  to simulate an interrupted run.
"""

from __future__ import annotations

import numpy as np

from femdem import materials
from femdem.materials import LinearElastic, Param


class CubicElastic(LinearElastic):
    PARAMS = LinearElastic.PARAMS[:2] + (Param("c", "float", default=0.0, doc="cubic coefficient"),)

    def __init__(self, dim, n_points, E, nu, c=0.0, context=None):
        super().__init__(dim, n_points, E, nu, context=context)
        self.c = float(c)

    def update(self, strain_increment):
        eps = self.strain + np.asarray(strain_increment, dtype=float)
        self._trial = eps
        stress = eps @ self.D.T + self.c * eps**3
        tangent = np.broadcast_to(self.D, (self.n_points, self.nv, self.nv)).copy()
        idx = np.arange(self.nv)
        tangent[:, idx, idx] += 3.0 * self.c * eps**2
        return stress, tangent


class BrittleNaN(LinearElastic):
    PARAMS = LinearElastic.PARAMS[:2] + (Param("threshold", "float", default=1e-3),)
    calls = 0

    def __init__(self, dim, n_points, E, nu, threshold=1e-3, context=None):
        super().__init__(dim, n_points, E, nu, context=context)
        self.threshold = float(threshold)

    def update(self, strain_increment):
        BrittleNaN.calls += 1
        s, t = super().update(strain_increment)
        big = np.abs(strain_increment).max(axis=1) > self.threshold if self.n_points else []
        s[big] = np.nan
        return s, t


class NoisyElastic(LinearElastic):
    PARAMS = LinearElastic.PARAMS[:2] + (Param("eta", "float", default=1e-3),)

    def __init__(self, dim, n_points, E, nu, eta=1e-3, context=None):
        super().__init__(dim, n_points, E, nu, context=context)
        self.eta = float(eta)

    def update(self, strain_increment):
        s, t = super().update(strain_increment)
        eps = self.strain + np.asarray(strain_increment, dtype=float)
        # a deterministic pseudo-random factor in [-1, 1] per point: changes completely for any
        # change of the strain above ~1e-12
        phase = np.sin(1e12 * eps.sum(axis=1) + 0.1) * 43758.5453
        noise = 2.0 * (phase - np.floor(phase)) - 1.0
        mag = np.abs(s).max(axis=1, keepdims=True)
        return s + self.eta * mag * noise[:, None], t


class SoftTangent(CubicElastic):
    PARAMS = CubicElastic.PARAMS + (Param("scale", "float", default=0.3),)

    def __init__(self, dim, n_points, E, nu, c=0.0, scale=0.3, context=None):
        super().__init__(dim, n_points, E, nu, c=c, context=context)
        self.scale = float(scale)

    def update(self, strain_increment):
        s, t = super().update(strain_increment)
        return s, self.scale * t


class Crashing(LinearElastic):
    PARAMS = LinearElastic.PARAMS[:2]
    crash_after: int | None = None
    commits = 0

    def commit(self):
        Crashing.commits += 1
        if Crashing.crash_after is not None and Crashing.commits > Crashing.crash_after:
            raise RuntimeError("simulated crash")
        super().commit()


def register_all():
    materials.register("cubic_test", CubicElastic, overwrite=True)
    materials.register("brittle_nan_test", BrittleNaN, overwrite=True)
    materials.register("crashing_test", Crashing, overwrite=True)
    materials.register("noisy_test", NoisyElastic, overwrite=True)
    materials.register("soft_tangent_test", SoftTangent, overwrite=True)


register_all()
