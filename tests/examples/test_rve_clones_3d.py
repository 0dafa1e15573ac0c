"""examples/rve_clones_3d.py at its smoke size: a 3D RVE of PCA clones.

Clones -> elongation filter -> clone library (.npz) with coarse surface nodes -> periodic packing
-> isotropic consolidation -> short drained triaxial compression.
"""

from pathlib import Path

import numpy as np

from example_runs import seed_scatter

#: a value outside mean +- K sd of the measured seed scatter (tests/examples/seed_scatter.json) is a
#: 1-in-2000 draw of a normal scatter: a changed response, not a seed
K = 3.5


def test_library_holds_the_filtered_clones_with_coarse_nodes(example):
    ex = example("rve_clones_3d")
    cfg, out = ex.config, ex.out
    lib = out["library"]
    assert Path(lib["path"]).exists()
    assert len(lib["library"].templates) == cfg["n_templates"]
    assert np.all(lib["kept"].elongation <= cfg["max_elongation"])
    assert lib["library"].meta["template_kw"] == {"max_node_spacing_fraction": cfg["node_spacing"]}
    # coarse nodes: a few hundred per grain, not the thousands of the 0.08 d default
    assert 50 < lib["nodes"].max() < 600


def test_consolidated_then_sheared_with_physical_strength(example):
    ex = example("rve_clones_3d")
    cfg, out = ex.config, ex.out
    cons, sh = out["consolidation"], out["shear"]
    assert cons["p"] > 0 and abs(cons["p"] / cfg["pressure"] - 1) < cfg["consolidation_tol"] + 1e-9
    assert cons["coordination"] > 3
    for k in ("s_xx", "s_yy", "s_zz", "p", "q"):
        assert np.all(np.isfinite(sh[k])), k
    assert np.all(sh["p"] > 0)
    assert sh["s_zz"][-1] < sh["s_xx"][-1]  # compression along z is the major stress
    # the peak and the servo's lateral error within the measured seed scatter (not picked)
    n, (m, sd), (lm, lsd) = seed_scatter("rve_clones_3d")
    assert n >= 10
    assert m - K * sd < out["phi_peak"] < m + K * sd, (out["phi_peak"], m, sd)
    assert out["lateral_stress_error"] < lm + K * lsd, (out["lateral_stress_error"], lm, lsd)


def test_summary_plot(example, tmp_path):
    ex = example("rve_clones_3d")
    out = ex.out
    fig = ex.module.plot(out, str(tmp_path / "c.png"))
    assert (tmp_path / "c.png").stat().st_size > 0
    assert np.allclose(fig.axes[0].lines[0].get_ydata(), out["shear"]["q"] / out["shear"]["p"])
