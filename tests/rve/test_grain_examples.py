"""examples/rve_clones_3d.py and cloning_synthetic.py at their smoke size (moved to tests/examples next)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _example():
    spec = importlib.util.spec_from_file_location("rve_clones_3d", ROOT / "examples" / "rve_clones_3d.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    ex = _example()
    cfg = ex.setup(smoke=True, out_dir=str(tmp_path_factory.mktemp("clones3d")))
    return ex, cfg, ex.run(cfg)


def test_library_holds_the_filtered_clones_with_coarse_nodes(smoke):
    _, cfg, out = smoke
    lib = out["library"]
    assert Path(lib["path"]).exists()
    assert len(lib["library"].templates) == cfg["n_templates"]
    assert np.all(lib["kept"].elongation <= cfg["max_elongation"])
    assert lib["library"].meta["template_kw"] == {"max_node_spacing_fraction": cfg["node_spacing"]}
    # coarse nodes: a few hundred per grain, not the thousands of the 0.08 d default
    assert 50 < lib["nodes"].max() < 600


def test_consolidated_then_sheared_with_physical_strength(smoke):
    ex, cfg, out = smoke
    cons, sh = out["consolidation"], out["shear"]
    assert cons["p"] > 0 and abs(cons["p"] / cfg["pressure"] - 1) < cfg["consolidation_tol"] + 1e-9
    assert cons["coordination"] > 3
    for k in ("s_xx", "s_yy", "s_zz", "p", "q"):
        assert np.all(np.isfinite(sh[k])), k
    assert np.all(sh["p"] > 0)
    assert out["lateral_stress_error"] < 0.1
    assert sh["s_zz"][-1] < sh["s_xx"][-1]  # compression along z is the major stress
    lo, hi = ex.SMOKE_RANGE
    assert lo <= out["phi_peak"] <= hi, out["phi_peak"]


def test_summary_plot(smoke, tmp_path):
    ex, _, out = smoke
    fig = ex.plot(out, str(tmp_path / "c.png"))
    assert (tmp_path / "c.png").stat().st_size > 0
    assert np.allclose(fig.axes[0].lines[0].get_ydata(), out["shear"]["q"] / out["shear"]["p"])


def test_example_cloning_synthetic_smoke():
    spec = importlib.util.spec_from_file_location("cloning_synthetic", ROOT / "examples" / "cloning_synthetic.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    res = mod.run(mod.setup(smoke=True))
    assert res["aspect_ratio_mean_error_pca"] < 0.08
    assert res["pca"]["report"].n_clones == 40
