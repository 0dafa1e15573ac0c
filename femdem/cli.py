"""The ``femdem`` command line: one entry point, subcommands.

::

    femdem rve SCENE.toml [--out DIR] [--restart] [--no-progress] [--yes]   standalone RVE test
    femdem run SCENE.toml [--restart] [--no-progress] [--yes]               FE² solve (DOLFINx;
                                                                            also under mpiexec)
    femdem demo [--smoke] [--no-plot]                        examples/fe2_demo.py, else the 2D
                                                             RVE biaxial example
    femdem clone PARENTS --n N --out LIB [--method thesis|pca] [--seed S] [--spacing G]
    femdem morphology FILE [--spacing G] [--csv OUT]
    femdem version            (also femdem --version)

Every scene key is described in docs/scenes.md. Every heavy import is done inside its subcommand,
so ``femdem rve`` works without DOLFINx and ``femdem --version`` starts at once.

Every failure ends with one plain message on stderr, ``femdem: error: <what, where, what to do>``,
and a non-zero exit status, never a traceback (``FEMDEM_TRACEBACK=1`` shows one): 2 for a bad
input (scene, arguments, checkpoint that does not fit), 1 for a run that failed (no convergence,
disk full, ...), 130 when interrupted. Under ``mpiexec`` one rank prints and every rank exits: an
error every rank sees (validation, convergence) is printed by rank 0; an error on one rank only
is printed by that rank, which then aborts the job so that no rank waits forever.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

# rve.presets.PRESETS's names, spelled out so that `femdem --help` needs no numpy (a test holds them equal)
PRESET_NAMES = ("fast", "balanced", "accurate")

EXIT_SCENE = 2
EXIT_MISSING = 1
EXIT_RUN = 1
REPO = Path(__file__).resolve().parent.parent
SCENES_DOC = "docs/scenes.md"
#: environment variables that carry the MPI rank / size before mpi4py is imported
_RANK_VARS = ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK")
_SIZE_VARS = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE")
#: seconds a rank other than 0 waits before printing an error of its own (rank 0 may abort first)
_PEER_WAIT = 2.0


class CommandError(Exception):
    """A plain message and an exit status (bad arguments found by a subcommand)."""

    collective = True

    def __init__(self, message: str, code: int = EXIT_SCENE):
        super().__init__(message)
        self.code = code


def _env_int(names, default):
    for n in names:
        v = os.environ.get(n)
        if v is not None and v.strip().isdigit():
            return int(v)
    return default


def mpi_rank() -> int:
    mpi = sys.modules.get("mpi4py.MPI")
    return mpi.COMM_WORLD.rank if mpi is not None else _env_int(_RANK_VARS, 0)


def mpi_size() -> int:
    mpi = sys.modules.get("mpi4py.MPI")
    return mpi.COMM_WORLD.size if mpi is not None else _env_int(_SIZE_VARS, 1)


def _err(msg: str) -> None:
    print(f"femdem: error: {msg}", file=sys.stderr, flush=True)


def _say(msg: str) -> None:
    """Rank 0 prints (stdout, flushed: a batch job's log shows it at once)."""
    if mpi_rank() == 0:
        print(msg, flush=True)


def _scene_errors() -> tuple:
    from rve.util.cost import CostError
    from rve.util.validation import SceneError

    return SceneError, CostError


def classify(exc: BaseException) -> tuple[int, str, bool]:
    """(exit status, message, raised on every rank alike) of an exception that ends a command."""
    from rve.util.files import DiskFullError, is_disk_full

    if isinstance(exc, CommandError):
        return exc.code, str(exc), True
    if isinstance(exc, _scene_errors()):
        return EXIT_SCENE, str(exc), True
    name = type(exc).__name__
    if name == "CheckpointError":
        return EXIT_SCENE, str(exc), True
    if name == "ConvergenceError":
        return EXIT_RUN, str(exc), True
    if isinstance(exc, DiskFullError):
        return EXIT_RUN, exc.strerror or str(exc), bool(getattr(exc, "collective", False))
    if is_disk_full(exc):
        where = f" {exc.filename!r}" if getattr(exc, "filename", None) else ""
        return (
            EXIT_RUN,
            (
                f"disk full while writing{where}; free space (or choose another output folder) and run "
                "again (with --restart to continue from the last checkpoint)"
            ),
            False,
        )
    if isinstance(exc, MemoryError):
        return (
            EXIT_RUN,
            (
                "out of memory; make the scene smaller (fewer cells, points or grains) or run it on a "
                "machine with more memory"
            ),
            False,
        )
    if isinstance(exc, PermissionError):
        return (
            EXIT_RUN,
            (
                f"permission denied: {exc.filename!r}; choose a folder you may write to "
                "(output.dir, or --out for femdem rve)"
            ),
            False,
        )
    if isinstance(exc, OSError):
        what = exc.strerror or str(exc)
        return EXIT_RUN, f"{what}: {exc.filename!r}" if exc.filename else what, False
    if name in ("OverlapError", "CellTooSmallError") or isinstance(exc, RuntimeError):
        return EXIT_RUN, f"the run stopped: {exc}", False
    return (
        EXIT_RUN,
        (
            f"internal error ({name}: {exc}); this is a bug in femdem: please report it with the "
            "output of the same command run with FEMDEM_TRACEBACK=1"
        ),
        False,
    )


def _report(exc: BaseException, command: str) -> int:
    """Print the one message of ``exc`` (one rank) and return its exit status (see the module doc)."""
    if isinstance(exc, KeyboardInterrupt):
        if mpi_rank() == 0:
            _err("interrupted")
        return 130
    code, msg, collective = classify(exc)
    size, rank = mpi_size(), mpi_rank()
    if size > 1 and not collective:
        if rank != 0:
            time.sleep(_PEER_WAIT)  # if rank 0 failed too, its abort ends this rank before it prints
        _err(f"{msg} (rank {rank} of {size}, femdem {command})")
        mpi = sys.modules.get("mpi4py.MPI")
        if mpi is not None:
            mpi.COMM_WORLD.Abort(code)
        return code
    if rank == 0:
        _err(msg)
    return code


# ------------------------------------------------------------------------------------------------
# checks shared by the scene subcommands
# ------------------------------------------------------------------------------------------------
def check_output_dirs(dirs: list, scene_file: str | None, allow_outside: bool) -> list[str]:
    """The absolute output folders of ``dirs`` ((field, path) pairs), made, after refusing one
    that cannot be written or that lies outside both the scene's folder and the working directory
    without ``--allow-outside`` (all are checked before any is made)."""
    from rve.util.files import output_dir_problem

    for field, path in dirs:
        problem = output_dir_problem(path, create=False)
        if problem:
            raise CommandError(f"{field} = {path!r}: {problem}")
        _inside(field, path, scene_file, allow_outside)
    for field, path in dirs:
        problem = output_dir_problem(path)
        if problem:
            raise CommandError(f"{field} = {path!r}: {problem}")
    return [os.path.abspath(p) for _, p in dirs]


def _inside(field: str, path: str, scene_file: str | None, allow_outside: bool) -> None:
    full = Path(os.path.abspath(path))
    homes = [Path.cwd().resolve()]
    if scene_file:
        homes.append(Path(os.path.abspath(scene_file)).parent.resolve())
    real = Path(os.path.realpath(full))
    if not allow_outside and not any(real == h or h in real.parents for h in homes):
        raise CommandError(
            f"{field} = {path!r} is {str(real)!r}, outside the scene's folder and the working "
            f"directory; a scene file should not choose where to write elsewhere: pass "
            f"--allow-outside to write there (or set another {field})"
        )


def _estimate_and_check(est, args, flag: str) -> None:
    from rve.util.cost import check
    from rve.util.jitcache import COMPILING_MESSAGE, kernels_cached

    _say(f"estimate: {est.summary()}")
    check(est, yes=args.yes, flag=flag)
    if getattr(args, "_uses_dem", True) and not kernels_cached():
        _say(COMPILING_MESSAGE)


# ------------------------------------------------------------------------------------------------
def cmd_rve(args) -> int:
    from rve.runner import estimate_rve_scene, run_rve_scene
    from rve.scene import load_rve_scene

    sc = load_rve_scene(args.scene, preset=args.preset)
    (out,) = check_output_dirs(
        [("--out" if args.out else "output.dir", args.out or sc.output.dir)], args.scene, args.allow_outside
    )
    _estimate_and_check(estimate_rve_scene(sc), args, "rve.long_run")
    res = run_rve_scene(
        sc,
        out_dir=out,
        progress=not args.no_progress,
        restart=args.restart,
        log=print if args.no_progress else None,
    )
    c = res.columns
    last = len(c["stage"]) - 1
    print(
        f"{res.scene.name}: {res.packing['n']} grains, {len(res.scene.path)} stages, "
        f"{int(c['increment'][last])} increments in {res.timings.get('total', 0.0):.1f} s"
    )
    print(
        f"  final: p = {c['p'][last]:.6g}, q/p = {c['q_over_p'][last]:.4g}, "
        f"friction angle = {c['friction_angle'][last]:.2f} deg, void ratio = {c['void_ratio'][last]:.4f}"
    )
    print(f"  output: {res.out_dir}" + (f" (CSV {os.path.basename(res.csv)})" if res.csv else ""))
    return 0


def cmd_run(args) -> int:
    from femdem.estimate import estimate_scene
    from femdem.scene import load_scene

    sc = load_scene(args.scene, preset=args.preset)  # validation first: pure Python, no DOLFINx needed
    dirs = [("output.dir", sc.output.dir)] + (
        [("checkpoint.dir", sc.checkpoint.dir)] if sc.checkpoint.dir else []
    )
    if mpi_rank() == 0:
        check_output_dirs(dirs, args.scene, args.allow_outside)
    else:  # rank 0 makes the folders; every rank refuses alike
        for field, path in dirs:
            _inside(field, path, args.scene, args.allow_outside)
    args._uses_dem = any(m.model == "dem" for m in sc.materials.values())
    _estimate_and_check(estimate_scene(sc), args, "scene.long_run")
    try:
        from femdem.solver import run_scene
    except ImportError as exc:
        _err(
            f"`femdem run` needs the FE² solver and DOLFINx ({exc}); install them with "
            "`pip install femdem[fem]` (or conda-forge dolfinx >= 0.10)"
        )
        return EXIT_MISSING
    import logging

    if mpi_rank() == 0:
        logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stdout, force=True)
    res = run_scene(sc, restart=args.restart, progress=not args.no_progress)
    steps = len(res.history) - 1
    _say(
        f"{res.scene}: {steps} load steps"
        + (f"; CSV {res.csv_path}" if res.csv_path else "")
        + (f"; fields {res.xdmf_path}" if res.xdmf_path else "")
    )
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
        out = fe2.main(plot_result=not args.no_plot)
        return int(out) if isinstance(out, int) else 0
    ex = _load_example("rve_biaxial_2d")
    if ex is None:
        raise CommandError(
            f"no demo found: neither examples/fe2_demo.py nor examples/rve_biaxial_2d.py under "
            f"{REPO}; reinstall femdem from its source tree",
            EXIT_MISSING,
        )
    print(
        "femdem demo: examples/fe2_demo.py is not there; running the 2D RVE biaxial example "
        "(examples/rve_biaxial_2d.py)"
    )
    out = ex.run(ex.setup(), progress=True)
    print(
        f"peak mobilized friction angle: {out['peak_friction_angle']:.2f} deg "
        f"(results in {out['result'].out_dir})"
    )
    if not args.no_plot:
        ex.plot(out, show=True)
    return 0


_GRAIN_FILES = "a labelled image / volume (.npy, .npz, .tif) or a clone library (.npz)"


def _read_grains(path: str, spacing: float):
    """Level sets of a clone library (rve.clonelib .npz) or of a labelled image / volume."""
    from rve.clonelib import is_library

    if is_library(path):
        from rve.clonelib import load_library

        return list(load_library(path).levelsets), "library"
    from rve.parents import load_labels

    return list(load_labels(path, spacing=spacing).values()), "labels"


def _check_spacing(spacing: float) -> None:
    import math

    if not (math.isfinite(spacing) and spacing > 0):
        raise CommandError(f"--spacing = {spacing!r}; allowed: a finite voxel size > 0")


def _grains(arg: str, path: str, spacing: float):
    """(grains, kind) read by :func:`_read_grains`; a plain message when the file does not fit."""
    _check_spacing(spacing)
    if os.path.isdir(path):
        raise CommandError(f"{arg} = {path!r} is a folder; allowed: {_GRAIN_FILES}")
    if not os.path.isfile(path):
        raise CommandError(f"{arg} = {path!r}: no such file; allowed: {_GRAIN_FILES}")
    try:
        return _read_grains(path, spacing)
    except ImportError as exc:
        raise CommandError(f"reading {path!r} needs rve.parents ({exc})", EXIT_MISSING) from None
    except (ValueError, OSError, KeyError, TypeError, EOFError) as exc:
        raise CommandError(f"{arg} = {path!r} could not be read ({exc}); allowed: {_GRAIN_FILES}") from None


def _check_new_file(arg: str, path: str, suffix: str | None = None) -> None:
    from rve.util.files import output_dir_problem

    if os.path.isdir(path):
        raise CommandError(
            f"{arg} = {path!r} is a folder; allowed: a file name" + (f" ending in {suffix}" if suffix else "")
        )
    problem = output_dir_problem(os.path.dirname(os.path.abspath(path)))
    if problem:
        raise CommandError(f"{arg} = {path!r}: its folder {problem}")


def cmd_clone(args) -> int:
    from rve import clonelib, cloning
    from rve.util.cost import Estimate, check

    _check_new_file("--out", args.out, ".npz")
    parents, kind = _grains("PARENTS", args.parents, args.spacing)
    if len(parents) < 2:
        raise CommandError(
            f"PARENTS = {args.parents!r}: {len(parents)} grain(s) found; allowed: at least 2 parents"
        )
    per = max(p.phi.nbytes for p in parents) * 4  # the clone's grid, its template and work arrays
    est = Estimate(bytes=per * args.n, lines=[f"{args.n} clones of about {per / 4e3:.3g} kB grids"])
    _say(f"estimate: {est.summary()}")
    check(est, yes=args.yes, flag="--yes")
    print(f"{len(parents)} parents ({parents[0].dim}D, from {kind}); cloning {args.n} ({args.method}) ...")
    cs = cloning.clone(parents, args.n, method=args.method, seed=args.seed, progress=not args.no_progress)
    out = clonelib.save_clones(
        args.out, cs, extra_meta={"parents": os.path.abspath(args.parents), "n_parents": len(parents)}
    )
    print(f"library: {out} ({len(cs.levelsets)} grains)")
    if hasattr(cloning, "mutation_report"):
        try:
            rep = cloning.mutation_report(parents, cs)
            print(rep.table() if hasattr(rep, "table") else rep)
        except Exception as exc:  # noqa: BLE001 - the report is a courtesy
            print(f"(mutation report not available: {exc})")
    return 0


def cmd_morphology(args) -> int:
    from rve import morphology

    if args.smoothing is not None and not (math.isfinite(args.smoothing) and args.smoothing >= 0):
        raise CommandError(
            f"--smoothing = {args.smoothing!r}; allowed: a finite value >= 0 (a fraction of each "
            "grain's inscribed radius; docs/morphology.md)"
        )
    if args.csv:
        _check_new_file("--csv", args.csv, ".csv")
    grains, kind = _grains("FILE", args.file, args.spacing)
    if not grains:
        raise CommandError(
            f"FILE = {args.file!r}: no grain found; allowed: a file with at least one labelled grain"
        )
    descs = [morphology.describe(g, smoothing=args.smoothing) for g in grains]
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

        from rve.util.files import atomic_write

        def write(fh):
            cw = csv.writer(fh)
            cw.writerow(head)
            cw.writerows(rows)

        atomic_write(args.csv, write, what="the CSV")
        print(f"CSV: {args.csv}")
    return 0


def _version_text() -> str:
    import femdem

    return f"femdem {femdem.__version__}"


def cmd_version(args) -> int:
    import importlib.util
    import platform

    print(_version_text())
    print(f"python {platform.python_version()}")
    from importlib.metadata import packages_distributions, version

    dists = packages_distributions()
    for mod in ("numpy", "scipy", "numba", "meshio", "gmsh", "dolfinx"):
        if importlib.util.find_spec(mod) is None:
            print(f"{mod}: not installed")
            continue
        try:  # the distribution's name may differ from the module's (dolfinx wheels, conda)
            print(f"{mod} {version(dists.get(mod, [mod])[0])}")
        except Exception:  # noqa: BLE001
            print(f"{mod}: installed")
    return 0


# ------------------------------------------------------------------------------------------------
def _scene_flags(p) -> None:
    p.add_argument(
        "--preset",
        choices=PRESET_NAMES,
        default=None,
        help="numerical preset (docs/tradeoffs.md) for the knobs the scene leaves unset",
    )
    p.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar: a start-up summary and one log line per step instead (batch jobs)",
    )
    p.add_argument("--yes", action="store_true", help="go ahead with a run estimated to take hours")
    p.add_argument(
        "--allow-outside",
        action="store_true",
        help="let the scene write outside its own folder and the working directory",
    )


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="femdem",
        description="Multiscale FEM x LS-DEM for granular media.",
        epilog=f"Every scene key (type, unit, default, allowed values, presets): {SCENES_DOC} "
        f"({REPO / SCENES_DOC}). Example scenes: scenes/.",
    )
    ap.add_argument("--version", action="version", version=_version_text())
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser(
        "rve",
        help="run a standalone RVE test scene (TOML)",
        epilog=f"Scene keys: {SCENES_DOC}, section 'RVE scenes'.",
    )
    p.add_argument("scene", help=f"RVE scene TOML file (keys: {SCENES_DOC})")
    p.add_argument("--out", default=None, help="output folder (default: the scene's output.dir)")
    p.add_argument("--restart", action="store_true", help="continue from the last stage checkpoint")
    _scene_flags(p)
    p.set_defaults(func=cmd_rve)

    p = sub.add_parser(
        "run",
        help="run an FE² scene (needs DOLFINx; also under mpiexec)",
        epilog=f"Scene keys: {SCENES_DOC}, section 'FE² scenes'; outputs: {SCENES_DOC}, section 'Outputs'.",
    )
    p.add_argument("scene", help=f"FE² scene TOML file (keys: {SCENES_DOC})")
    p.add_argument("--restart", action="store_true", help="continue from the latest checkpoint")
    _scene_flags(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("demo", help="run the demo (examples/fe2_demo.py, else the 2D RVE biaxial example)")
    p.add_argument("--smoke", action="store_true", help="tiny size (FEMDEM_SMOKE=1)")
    p.add_argument("--no-plot", action="store_true", help="no plot at the end")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("clone", help="clone grains from parents into a grain library")
    p.add_argument("parents", help=_GRAIN_FILES)
    p.add_argument("--n", type=int, required=True, help="number of clones")
    p.add_argument("--out", required=True, help="clone library to write (rve.clonelib .npz; e.g. lib.npz)")
    p.add_argument("--method", choices=("thesis", "pca"), default="thesis", help="cloning method (thesis)")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument("--spacing", type=float, default=1.0, help="voxel size of the parents' image (1.0)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--yes", action="store_true", help="go ahead with a run estimated to take hours")
    p.set_defaults(func=cmd_clone)

    p = sub.add_parser("morphology", help="morphological descriptors of the grains in a file")
    p.add_argument("file", help=_GRAIN_FILES)
    p.add_argument("--spacing", type=float, default=1.0, help="voxel size (1.0)")
    p.add_argument("--csv", default=None, help="also write the table to this CSV file")
    p.add_argument(
        "--smoothing",
        type=float,
        default=None,
        help="corner smoothing, a fraction of each grain's inscribed radius (0.15; docs/morphology.md)",
    )
    p.set_defaults(func=cmd_morphology)

    p = sub.add_parser("version", help="print the versions")
    p.set_defaults(func=cmd_version)
    return ap


#: subcommands that run on one process only
SERIAL = ("rve", "demo", "clone", "morphology", "version")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "clone" and args.n < 1:
        _err(f"--n = {args.n}; allowed: an integer >= 1")
        return EXIT_SCENE
    if args.command in SERIAL and mpi_size() > 1:
        if mpi_rank() == 0:
            _err(
                f"`femdem {args.command}` runs on one process; run it without mpiexec "
                "(only `femdem run` is parallel)"
            )
        return EXIT_SCENE
    try:
        return int(args.func(args) or 0)
    except (Exception, KeyboardInterrupt) as exc:
        if os.environ.get("FEMDEM_TRACEBACK"):
            raise
        return _report(exc, args.command)


if __name__ == "__main__":
    sys.exit(main())
