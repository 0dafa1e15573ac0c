"""The ``femdem`` command line: one entry point, subcommands.

::

    femdem rve SCENE.toml [--out DIR] [--restart] [--no-progress]   standalone RVE test (rve.runner)
    femdem run SCENE.toml [--restart] [--no-progress]               FE² solve (femdem.solver, DOLFINx)
    femdem demo [--smoke] [--no-plot]                                examples/fe2_demo.py, else the
                                                                     2D RVE biaxial example
    femdem clone PARENTS --n N --out LIB [--method thesis|pca] [--seed S] [--spacing G]
                                                                     clone grains from a labelled
                                                                     image / volume into a library
    femdem morphology FILE [--spacing G] [--csv OUT]                 descriptors of each grain of a
                                                                     labelled image or a library
    femdem version

Every heavy import is done inside its subcommand, so ``femdem rve`` works without DOLFINx and
``femdem version`` starts at once. A scene that fails validation prints its message (which names
the field, the value and what is allowed) without a traceback and exits with status 2; a missing
optional component exits with status 1 and says what is missing. Also ``python -m femdem.cli``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

# rve.presets.PRESETS's names, spelled out so that `femdem --help` needs no numpy (a test holds them equal)
PRESET_NAMES = ("fast", "balanced", "accurate")

EXIT_SCENE = 2
EXIT_MISSING = 1
REPO = Path(__file__).resolve().parent.parent


def _err(msg: str) -> None:
    print(f"femdem: error: {msg}", file=sys.stderr)


def _scene_errors() -> tuple:
    """The scene-validation exception types that are importable here."""
    from rve.scene import SceneError as RveSceneError

    types = [RveSceneError]
    try:
        from femdem.validate import SceneError as FemSceneError

        types.append(FemSceneError)
    except ImportError:  # pragma: no cover - femdem.validate is pure Python
        pass
    return tuple(types)


# ------------------------------------------------------------------------------------------------
def cmd_rve(args) -> int:
    from rve.runner import run_rve_scene

    try:
        res = run_rve_scene(args.scene, out_dir=args.out, progress=not args.no_progress, restart=args.restart,
                            preset=args.preset)
    except RuntimeError as exc:  # the run failed (consolidation not reached, overlap, ...): say why
        if os.environ.get("FEMDEM_TRACEBACK"):
            raise
        _err(f"{exc} (FEMDEM_TRACEBACK=1 shows the traceback)")
        return 1
    c = res.columns
    last = len(c["stage"]) - 1
    print(f"{res.scene.name}: {res.packing['n']} grains, {len(res.scene.path)} stages, "
          f"{int(c['increment'][last])} increments in {res.timings.get('total', 0.0):.1f} s")
    print(f"  final: p = {c['p'][last]:.6g}, q/p = {c['q_over_p'][last]:.4g}, "
          f"friction angle = {c['friction_angle'][last]:.2f} deg, void ratio = {c['void_ratio'][last]:.4f}")
    print(f"  output: {res.out_dir}" + (f" (CSV {os.path.basename(res.csv)})" if res.csv else ""))
    return 0


def cmd_run(args) -> int:
    try:
        from femdem.scene import load_scene
    except ImportError as exc:  # pragma: no cover
        _err(f"femdem.scene is not available ({exc})")
        return EXIT_MISSING
    load_scene(args.scene, preset=args.preset)  # validation first: pure Python, no DOLFINx needed
    try:
        from femdem.solver import run_scene
    except ImportError as exc:
        _err(f"`femdem run` needs the FE² solver and DOLFINx ({exc}); install them with "
             "`pip install femdem[fem]` (or conda-forge dolfinx >= 0.10)")
        return EXIT_MISSING
    res = run_scene(args.scene, restart=args.restart, progress=not args.no_progress,
                    preset=args.preset)
    csv = getattr(res, "csv_path", None)
    steps = len(getattr(res, "history", [])) - 1
    print(f"{getattr(res, 'scene', args.scene)}: {steps} load steps" + (f"; CSV {csv}" if csv else ""))
    return 0


def _load_example(name: str):
    import importlib.util

    path = REPO / "examples" / f"{name}.py"
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location(f"femdem_example_{name}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def cmd_demo(args) -> int:
    if args.smoke:
        os.environ["FEMDEM_SMOKE"] = "1"
    fe2 = _load_example("fe2_demo")
    if fe2 is not None and hasattr(fe2, "main"):
        out = fe2.main()
        return int(out) if isinstance(out, int) else 0
    ex = _load_example("rve_biaxial_2d")
    if ex is None:
        _err(f"no demo found: neither examples/fe2_demo.py nor examples/rve_biaxial_2d.py under {REPO}")
        return EXIT_MISSING
    print("femdem demo: examples/fe2_demo.py is not there; running the 2D RVE biaxial example "
          "(examples/rve_biaxial_2d.py)")
    out = ex.run(ex.setup(), progress=True)
    print(f"peak mobilized friction angle: {out['peak_friction_angle']:.2f} deg "
          f"(results in {out['result'].out_dir})")
    if not args.no_plot:
        ex.plot(out, show=True)
    return 0


def _read_grains(path: str, spacing: float):
    """Level sets of a clone library (rve.clonelib .npz) or of a labelled image / volume."""
    from rve.clonelib import is_library

    if is_library(path):
        from rve.clonelib import load_library

        return list(load_library(path).levelsets), "library"
    from rve.parents import load_labels

    return list(load_labels(path, spacing=spacing).values()), "labels"


def _grains_or_exit(command: str, arg: str, path: str, spacing: float):
    """(grains, kind) read by :func:`_read_grains`, or the exit code after saying why not."""
    if not os.path.isfile(path):
        _err(f"{arg} = {path!r}: no such file; allowed: a labelled image / volume (.npy, .npz, .tif) "
             "or a clone library (.npz)")
        return EXIT_SCENE
    try:
        return _read_grains(path, spacing)
    except ImportError as exc:
        _err(f"`femdem {command}` needs rve.parents to read {path!r} ({exc})")
        return EXIT_MISSING


def cmd_clone(args) -> int:
    try:
        from rve import cloning, clonelib
    except ImportError as exc:
        _err(f"`femdem clone` needs rve.cloning and rve.clonelib, not available in this installation ({exc})")
        return EXIT_MISSING
    got = _grains_or_exit("clone", "PARENTS", args.parents, args.spacing)
    if isinstance(got, int):
        return got
    parents, kind = got
    if len(parents) < 2:
        _err(f"PARENTS = {args.parents!r}: {len(parents)} grain(s) found; allowed: at least 2 parents")
        return EXIT_SCENE
    print(f"{len(parents)} parents ({parents[0].dim}D, from {kind}); cloning {args.n} ({args.method}) ...")
    cs = cloning.clone(parents, args.n, method=args.method, seed=args.seed, progress=not args.no_progress)
    out = clonelib.save_clones(args.out, cs, extra_meta={"parents": os.path.abspath(args.parents),
                                                         "n_parents": len(parents)})
    print(f"library: {out} ({len(cs.levelsets)} grains)")
    if hasattr(cloning, "mutation_report"):
        try:
            rep = cloning.mutation_report(parents, cs)
            print(rep.table() if hasattr(rep, "table") else rep)
        except Exception as exc:  # noqa: BLE001 - the report is a courtesy
            print(f"(mutation report not available: {exc})")
    return 0


def cmd_morphology(args) -> int:
    try:
        from rve import morphology
    except ImportError as exc:
        _err(f"`femdem morphology` needs rve.morphology, which is not available in this installation ({exc})")
        return EXIT_MISSING
    got = _grains_or_exit("morphology", "FILE", args.file, args.spacing)
    if isinstance(got, int):
        return got
    grains, kind = got
    if not grains:
        _err(f"FILE = {args.file!r}: no grain found")
        return EXIT_SCENE
    try:
        descs = [morphology.describe(g, smoothing=args.smoothing) for g in grains]
    except ValueError as exc:  # a bad --smoothing, named by rve.morphology
        _err(f"--smoothing: {exc}")
        return EXIT_SCENE
    keys = ("equivalent_diameter", "aspect_ratio", "sphericity", "roundness", "regularity", "n_corners")
    rows = [[i] + [float(getattr(d, k)) for k in keys] for i, d in enumerate(descs)]
    head = ["grain"] + list(keys)
    print(f"{len(descs)} grains ({grains[0].dim}D, {kind}) from {args.file}")
    w = [max(len(h), 8) for h in head]

    def line(first, values):
        return "  ".join([f"{first:>{w[0]}}"] + [f"{v:>{w[k + 1]}.5g}" for k, v in enumerate(values)])

    print("  ".join(f"{h:>{w[k]}}" for k, h in enumerate(head)))
    for r in rows:
        print(line(r[0], r[1:]))
    if len(rows) > 1:
        import numpy as np

        a = np.array([r[1:] for r in rows])
        print(line("mean", a.mean(0)))
        print(line("std", a.std(0)))
    if args.csv:
        import csv

        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(head)
            w.writerows(rows)
        print(f"CSV: {args.csv}")
    return 0


def cmd_version(args) -> int:
    import importlib.util
    import platform

    import femdem

    print(f"femdem {femdem.__version__}")
    print(f"python {platform.python_version()}")
    from importlib.metadata import packages_distributions, version

    dists = packages_distributions()
    for mod in ("numpy", "scipy", "numba", "meshio", "dolfinx"):
        if importlib.util.find_spec(mod) is None:
            print(f"{mod}: not installed")
            continue
        try:  # the distribution's name may differ from the module's (dolfinx wheels, conda)
            print(f"{mod} {version(dists.get(mod, [mod])[0])}")
        except Exception:  # noqa: BLE001
            print(f"{mod}: installed")
    return 0


# ------------------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="femdem", description="Multiscale FEM x LS-DEM for granular media.")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser("rve", help="run a standalone RVE test scene (TOML)")
    p.add_argument("scene", help="RVE scene TOML file (schema: rve.scene)")
    p.add_argument("--preset", choices=PRESET_NAMES, default=None,
                   help="numerical preset (docs/tradeoffs.md) for the knobs the scene leaves unset")
    p.add_argument("--out", default=None, help="output folder (default: the scene's output.dir)")
    p.add_argument("--restart", action="store_true", help="continue from the last stage checkpoint")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_rve)

    p = sub.add_parser("run", help="run an FE² scene (needs DOLFINx)")
    p.add_argument("scene", help="FE² scene TOML file (schema: femdem.scene)")
    p.add_argument("--preset", choices=PRESET_NAMES, default=None,
                   help="numerical preset (docs/tradeoffs.md) for the knobs the scene leaves unset")
    p.add_argument("--restart", action="store_true", help="continue from the latest checkpoint")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("demo", help="run the demo (examples/fe2_demo.py, else the 2D RVE biaxial example)")
    p.add_argument("--smoke", action="store_true", help="tiny size (FEMDEM_SMOKE=1)")
    p.add_argument("--no-plot", action="store_true", help="no plot window at the end")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("clone", help="clone grains from parents into a grain library")
    p.add_argument("parents", help="labelled image / volume (.npy, .npz, .tif) or a clone library (.npz)")
    p.add_argument("--n", type=int, required=True, help="number of clones")
    p.add_argument("--out", required=True, help="clone library to write (rve.clonelib .npz; e.g. lib.npz)")
    p.add_argument("--method", choices=("thesis", "pca"), default="thesis", help="cloning method (thesis)")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument("--spacing", type=float, default=1.0, help="voxel size of the parents' image (1.0)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_clone)

    p = sub.add_parser("morphology", help="morphological descriptors of the grains in a file")
    p.add_argument("file", help="labelled image / volume (.npy, .npz, .tif) or a clone library (.npz)")
    p.add_argument("--spacing", type=float, default=1.0, help="voxel size (1.0)")
    p.add_argument("--csv", default=None, help="also write the table to this CSV file")
    p.add_argument("--smoothing", type=float, default=None,
                   help="corner smoothing, a fraction of each grain's inscribed radius (0.15; docs/morphology.md)")
    p.set_defaults(func=cmd_morphology)

    p = sub.add_parser("version", help="print the versions")
    p.set_defaults(func=cmd_version)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if getattr(args, "n", None) is not None and args.command == "clone" and args.n < 1:
        _err(f"--n = {args.n}; allowed: an integer >= 1")
        return EXIT_SCENE
    try:
        return int(args.func(args) or 0)
    except _scene_errors() as exc:
        _err(str(exc))
        return EXIT_SCENE
    except KeyboardInterrupt:
        _err("interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
