"""RVE scene validation (rve.scene.schema): every bad value names its field, its value and what is
allowed; defaults; the time-step limit."""

import pytest

from rve.scene import SceneError, load_rve_scene

from scene_tables import _ellipse

BAD = [
    ({"rve": {"dim": 4}}, r"rve\.dim = 4; allowed: 2 or 3"),
    ({"rve": {"dim": True}}, r"rve\.dim = True"),
    ({"rve": {"mode": "torus"}}, r"rve\.mode = 'torus'; allowed: one of 'periodic', 'box'"),
    ({"rve": {"seed": -1}}, r"rve\.seed = -1"),
    ({"solver": {}}, r"solver: unknown section"),
    ({"grains": {"nn": 3}}, r"grains\.nn: unknown key 'nn'"),
    ({"grains": {"n": 1}}, r"grains\.n = 1; allowed: an integer >= 2"),
    ({"grains": {"density": -2.0}}, r"grains\.density = -2\.0"),
    ({"grains": {"templates": [{"shape": "blob"}]}}, r"grains\.templates\[0\]\.shape = 'blob'"),
    (
        {"grains": {"templates": [{"shape": "sphere"}]}},
        r"grains\.templates\[0\]\.shape = 'sphere'; allowed: for dim 2",
    ),
    ({"grains": {"templates": [{"shape": "ellipse", "a": 1.0}]}}, r"grains\.templates\[0\]\.b is missing"),
    (
        {"grains": {"templates": [_ellipse(b=-1.0)]}},
        r"grains\.templates\[0\]\.b = -1\.0; allowed: a finite number > 0",
    ),
    ({"grains": {"templates": [_ellipse(colour="red")]}}, r"grains\.templates\[0\]\.colour: unknown key"),
    ({"grains": {"templates": [{"shape": "polygon"}]}}, r"grains\.templates\[0\]\.vertices is missing"),
    ({"grains": {"templates": [{"shape": "polygon", "sides": 2}]}}, r"grains\.templates\[0\]\.sides = 2"),
    (
        {"grains": {"templates": [{"shape": "polygon", "vertices": [[0, 0], [1, 0]]}]}},
        r"grains\.templates\[0\]\.vertices = .*allowed: a list of >= 3 points",
    ),
    (
        {"grains": {"templates": [{"shape": "superellipse", "a": 1, "b": 1, "n": 0.5}]}},
        r"grains\.templates\[0\]\.n = 0\.5",
    ),
    (
        {"grains": {"templates": [{"shape": "image", "file": "nowhere.npy"}]}},
        r"grains\.templates\[0\]\.file = 'nowhere\.npy'; allowed: an existing file",
    ),
    (
        {
            "grains": {"templates": [{"shape": "disc", "fraction": 0.3}, _ellipse(fraction=0.3)]},
            "contact": {"law": "volumetric"},
        },
        r"grains\.templates\[\*\]\.fraction = \[0\.3, 0\.3\]; allowed: fractions summing to 1",
    ),
    (
        {
            "grains": {"templates": [{"shape": "disc", "fraction": 1.0}, _ellipse()]},
            "contact": {"law": "node"},
        },
        r"grains\.templates = .*a fraction on every template or on none",
    ),
    ({"grains": {"sizes": {"kind": "uniform", "low": 2e-3, "high": 1e-3}}}, r"grains\.sizes\.high = 0\.001"),
    ({"grains": {"sizes": {"kind": "weibull"}}}, r"grains\.sizes\.kind = 'weibull'"),
    ({"grains": {"sizes": {"kind": "lognormal", "mean": 1e-3}}}, r"grains\.sizes\.std is missing"),
    (
        {"grains": {"sizes": {"kind": "grading", "sizes": [1e-3, 2e-3], "passing": [0.2, 0.9]}}},
        r"grains\.sizes\.passing = \[0\.2, 0\.9\]",
    ),
    (
        {"grains": {"templates": [_ellipse()]}, "contact": {"law": "linear"}},
        r"contact\.law = 'linear'; allowed: 'volumetric' or 'node' for level-set grains",
    ),
    (
        {"grains": {"templates": [_ellipse()]}, "contact": {"law": "hertz"}},
        r"contact\.law = 'hertz'; allowed: 'volumetric' or 'node' for level-set grains",
    ),
    ({"contact": {"law": "jkr"}}, r"contact\.law = 'jkr'; allowed: one of"),
    ({"contact": {"mu": -1}}, r"contact\.mu = -1; allowed: a finite number >= 0"),
    ({"contact": {"restitution": 0}}, r"contact\.restitution = 0"),
    ({"engine": {"local_damping": 1.5}}, r"engine\.local_damping = 1\.5"),
    ({"engine": {"dt_safety": 2}}, r"engine\.dt_safety = 2"),
    # above the packing stability limit (rve.integrate.stable_timestep): refused before any grain is built
    (
        {"engine": {"dt_safety": 0.4}},
        r"engine\.dt_safety = 0\.4; allowed: 0 < value <= 0\.31, the packing "
        r"stability limit .* 2D grains at local_damping 0\.3 and restitution 0\.5",
    ),
    (
        {"rve": {"dim": 3}, "engine": {"dt_safety": 0.3}},
        r"engine\.dt_safety = 0\.3; allowed: 0 < value <= 0\.259",
    ),
    (
        {"contact": {"restitution": 0.1}},
        r"engine\.dt_safety \(the default\) = 0\.2; allowed: 0 < value <= 0\.121",
    ),
    (
        {"engine": {"dt_safety": 0.25, "local_damping": 0.7}, "contact": {"restitution": 0.3}},
        r"engine\.dt_safety = 0\.25; allowed: 0 < value <= 0\.206, "
        r".* local_damping 0\.7 and restitution 0\.3",
    ),
    ({"packing": {"pressure": 0}}, r"packing\.pressure = 0; allowed: a finite number > 0"),
    ({"packing": {"compaction_mu": "low"}}, r"packing\.compaction_mu = 'low'"),
    ({"packing": {"initial_solid_fraction": 0.9}}, r"packing\.initial_solid_fraction = 0\.9"),
    (
        {"packing": {"aspect": [1, 2, 3]}},
        r"packing\.aspect = \[1, 2, 3\]; allowed: a list of positive numbers of length 2",
    ),
    ({"rve": {"mode": "box"}, "packing": {"shear_free": True}}, r"packing\.shear_free = True"),
    ({"cell": {"tangent": "secant"}}, r"cell\.tangent = 'secant'"),
    ({"cell": {"steps_per_increment": 0}}, r"cell\.steps_per_increment = 0; allowed: an integer >= 1"),
    ({"cell": {"servo_gain": 1.5}}, r"cell\.servo_gain = 1\.5"),
    (
        {"cell": {"max_servo_strain": 0}},
        r"cell\.max_servo_strain = 0; allowed: a finite number > 0 and < 0\.5",
    ),
    (
        {"cell": {"max_servo_strain": 0.5}},
        r"cell\.max_servo_strain = 0\.5; allowed: a finite number > 0 and < 0\.5",
    ),
    ({"cell": {"max_servo_strain": "small"}}, r"cell\.max_servo_strain = 'small'; allowed: a finite number"),
    (
        {"cell": {"max_servo_strain_rate": 0}},
        r"cell\.max_servo_strain_rate = 0; allowed: a finite number > 0",
    ),
    ({"cell": {"relax": 1}}, r"cell\.relax = 1; allowed: true or false"),
    ({"cell": {"bogus": 1}}, r"cell\.bogus: unknown key"),
    ({"path": [{"kind": "oedometer", "strain": 0.01}]}, r"path\[0\]\.kind = 'oedometer'"),
    (
        {"path": [{"kind": "triaxial", "strain": 0.01}]},
        r"path\[0\]\.kind = 'triaxial'; allowed: 'biaxial' in 2D",
    ),
    ({"path": [{"kind": "biaxial"}]}, r"path\[0\]\.strain is missing"),
    (
        {"path": [{"kind": "biaxial", "strain": 0.01}, {"kind": "biaxial", "strain": 0.01, "confining": -5}]},
        r"path\[1\]\.confining = -5",
    ),
    ({"path": [{"kind": "biaxial", "strain": 0.01, "increments": 0}]}, r"path\[0\]\.increments = 0"),
    (
        {"path": [{"kind": "biaxial", "strain": 0.01, "axis": "z"}]},
        r"path\[0\]\.axis = 'z'; allowed: one of 'x', 'y'",
    ),
    (
        {"path": [{"kind": "isotropic", "pressure": 1e5, "strain": 0.01}]},
        r"path\[0\]: kind 'isotropic' needs exactly one",
    ),
    ({"path": [{"kind": "custom", "strain": {"zz": 0.01}}]}, r"path\[0\]\.strain\.zz = 0\.01"),
    ({"path": [{"kind": "custom", "stress": [1.0, 2.0]}]}, r"path\[0\]\.stress = \[1\.0, 2\.0\]"),
    (
        {
            "rve": {"mode": "box"},
            "packing": {"shear_free": False},
            "path": [{"kind": "simple_shear", "strain": 0.01}],
        },
        r"path\[0\]\.kind = 'simple_shear'; allowed: a normal-strain path in rve\.mode = 'box'",
    ),
    (
        {
            "path": [
                {"kind": "biaxial", "strain": 0.01, "name": "a"},
                {"kind": "biaxial", "strain": 0.01, "name": "a"},
            ]
        },
        r"path\[1\]\.name = 'a'",
    ),
    ({"output": {"vtu_surface": "mesh"}}, r"output\.vtu_surface = 'mesh'"),
    ({"output": {"every": 0}}, r"output\.every = 0"),
    ({"output": {"diagnostics": ["no_such_diagnostic"]}}, r"output\.diagnostics(\[0\])? = "),
    ({"output": {"diagnostics": "p"}}, r"output\.diagnostics = 'p'; allowed: a list"),
    (
        {"rve": {"dim": 3}, "output": {"diagnostics": ["dilation_angle"]}},
        r"output\.diagnostics = \['dilation_angle'\]",
    ),
]


@pytest.mark.parametrize("scene, message", BAD, ids=[m.split(" ")[0].replace("\\", "") for _, m in BAD])
def test_bad_values_name_the_field(scene, message):
    with pytest.raises(SceneError, match=message) as e:
        load_rve_scene(scene)
    assert isinstance(e.value, ValueError)
    assert "allowed" in str(e.value) or "missing" in str(e.value)


def test_toml_file_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[rve]\ndim = 2\n[contact]\nmu = -0.2\n")
    with pytest.raises(SceneError, match=r"contact\.mu = -0\.2"):
        load_rve_scene(bad)
    broken = tmp_path / "broken.toml"
    broken.write_text("[rve\ndim = 2\n")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_rve_scene(broken)
    with pytest.raises(SceneError, match="an existing TOML file"):
        load_rve_scene(tmp_path / "missing.toml")


def test_defaults_and_automatic_stiffness():
    sc = load_rve_scene({})
    assert (sc.dim, sc.mode, sc.n, sc.name) == (2, "periodic", 100, "rve")
    assert sc.law.law == "linear" and sc.law.kn == pytest.approx(1000 * 100e3)  # ratio x p (2D)
    assert sc.law.kt == sc.law.kn and sc.law.mu == 0.5
    assert sc.packing["initial_solid_fraction"] == 0.5 and sc.packing["shear_free"]
    assert sc.engine["local_damping"] == 0.3 and sc.engine["dt"] is None
    assert sc.output.dir.endswith("rve") and sc.path == ()
    s3 = load_rve_scene(
        {"rve": {"dim": 3}, "grains": {"templates": [{"shape": "ellipsoid", "a": 1, "b": 0.8, "c": 0.6}]}}
    )
    assert s3.law.law == "volumetric"
    assert s3.law.kn == pytest.approx(1000 * 100e3 / 1e-3)  # ratio x p / d
    assert s3.packing["initial_solid_fraction"] == 0.15


def test_cell_max_servo_strain():
    assert load_rve_scene({}).knobs.max_servo_strain == 3e-2  # CellKnobs' default
    sc = load_rve_scene({"cell": {"max_servo_strain": 1e-3, "servo_gain": 0.1}})
    assert sc.knobs.max_servo_strain == 1e-3 and sc.knobs.servo_gain == 0.1


@pytest.mark.parametrize(
    "dim, restitution, local_damping, limit, shape",
    [
        (2, 0.5, 0.3, 0.31, "disc"),
        (3, 0.5, 0.3, 0.259, "sphere"),
        (2, 0.1, 0.3, 0.121, "disc"),
        (2, 1.0, 0.0, 0.353, "disc"),
        (3, 0.3, 0.7, 0.172, "sphere"),
        # level-set grains: the volumetric law's own damping ratio (F ~ delta^2 in 2D) is lower
        (2, 0.1, 0.3, 0.132, "ellipse"),
    ],
)
def test_dt_safety_limit_is_the_engines(dim, restitution, local_damping, limit, shape):
    """The scene accepts dt_safety up to exactly the engine's max_dt_safety (the table in
    docs/tradeoffs.md) and refuses 0.001 above it; the engine builds the limit value."""
    from rve.packing import generate
    from rve.scene import max_dt_safety
    from rve.scene.builder import build_bank

    base = {
        "rve": {"dim": dim},
        "grains": {"n": 4, "templates": [_ellipse() if shape == "ellipse" else {"shape": shape}]},
        "contact": {"restitution": restitution},
    }
    sc = load_rve_scene({**base, "engine": {"dt_safety": limit, "local_damping": local_damping}})
    assert max_dt_safety(dim, local_damping, sc.law, levelset=shape == "ellipse") == limit
    cell = generate(
        build_bank(sc),
        sc.packing_spec(),
        sc.law,
        density=sc.density,
        mode=sc.mode,
        **{k: v for k, v in sc.engine.items() if v is not None},
    )
    assert cell.sim.max_dt_safety == limit and cell.sim.dt == pytest.approx(limit * cell.sim.dt_critical)
    with pytest.raises(
        SceneError, match=rf"engine\.dt_safety = {limit + 0.001:g}; allowed: 0 < value <= {limit:g}"
    ):
        load_rve_scene(
            {**base, "engine": {"dt_safety": round(limit + 0.001, 3), "local_damping": local_damping}}
        )


def test_dt_safety_is_not_checked_when_dt_is_given():
    """The engine uses dt_safety only without dt (an explicit dt is checked by the engine against
    dt_stable)."""
    sc = load_rve_scene({"engine": {"dt": 1e-7, "dt_safety": 0.9}})
    assert sc.engine["dt"] == 1e-7


def test_presets_fit_the_time_step_limit():
    """Every preset's dt_safety is accepted in 2D and 3D at the default damping."""
    for preset in ("fast", "balanced", "accurate"):
        for dim in (2, 3):
            load_rve_scene({"rve": {"dim": dim, "preset": preset}})


def test_hertz_discs_scene():
    """Every engine law is a scene value: Hertz-Mindlin for discs, its modulus from the stiffness
    ratio (k_n = E / (1 - nu^2) = stiffness_ratio x p), and the engine built from it runs that law."""
    from rve.packing import generate
    from rve.scene.builder import build_bank

    sc = load_rve_scene(
        {
            "grains": {"n": 4, "templates": [{"shape": "disc"}]},
            "packing": {"pressure": 50.0},
            "contact": {"law": "hertz", "stiffness_ratio": 2000.0},
        }
    )
    assert sc.law.law == "hertz" and sc.law.kn == pytest.approx(2000.0 * 50.0)
    cell = generate(
        build_bank(sc),
        sc.packing_spec(),
        sc.law,
        density=sc.density,
        mode=sc.mode,
        **{k: v for k, v in sc.engine.items() if v is not None},
    )
    assert cell.sim.law.law == "hertz"
