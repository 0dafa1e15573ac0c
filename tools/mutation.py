"""Mutation score and line coverage of the pure-Python modules, each against its own tests.

    python tools/mutation.py                       # every module: the table (docs/testing.md's)
    python tools/mutation.py voigt criteria        # some of them
    python tools/mutation.py --survivors voigt     # also print each surviving mutant's diff
    python tools/mutation.py --write               # every module, and rewrite docs/testing.md's table
    python tools/mutation.py --coverage-only       # line coverage alone (fast)
    python tools/mutation.py --cached --write      # the table from each module's last run, coverage rerun

Mutation testing (mutmut, the ``mutation`` extra of pyproject.toml: ``pip install -e .[mutation]``):
each module in :data:`MODULES` is copied with the package and the tests into a scratch folder,
mutmut generates its mutants (operators, constants, comparisons, arguments, return values...) and
runs the module's own test files against each (``nice -n 10``, one mutant at a time unless
``--jobs``: the machine is shared). *Killed* = some test failed or timed out; *survived* = every
test passed. The score is killed / (killed + survived); mutants no test reaches count as survived.

Line coverage (coverage.py) of the same module by the same tests, with ``NUMBA_DISABLE_JIT=1``
where a module holds numba kernels (:data:`KERNELS`: the naive-twin tests run the kernels as
Python so that their lines are seen).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PY = sys.executable

#: key -> (module file, its own test files)
MODULES = {
    "voigt": ("femdem/voigt.py", ["tests/femdem/test_voigt_unit.py"]),
    "homogenize": ("rve/homogenize.py", ["tests/rve/test_homogenize_unit.py"]),
    "criteria": ("rve/diagnostics/criteria.py", ["tests/rve/diagnostics/test_criteria_unit.py"]),
    "descriptors": ("rve/grains/descriptors.py", ["tests/rve/grains/test_descriptors_unit.py"]),
    "radii": ("rve/grains/radii.py", ["tests/rve/grains/test_radii_unit.py"]),
    "report": ("rve/grains/report.py", ["tests/rve/grains/test_report_unit.py"]),
    "sampling": (
        "rve/grains/sampling.py",
        [
            "tests/rve/grains/test_sampling.py",
            "tests/rve/grains/test_cloning_3d_goals.py::"
            "test_kernel_bootstrap_keeps_means_and_covariance_and_pairs_antithetically",
        ],
    ),
    # the one scene reader of both packages (issue 15): femdem/validate.py only re-exports it, so its
    # mutants are scored against the unit tests of both packages' readers
    "rve-validation": (
        "rve/util/validation.py",
        ["tests/rve/test_validation_unit.py", "tests/femdem/test_validate_unit.py"],
    ),
    "newton": (
        "femdem/newton.py",
        ["tests/femdem/test_newton_decisions.py", "tests/femdem/test_newton_decisions_edges.py"],
    ),
}

#: modules scored on some of their functions only (the rest needs DOLFINx objects; the FE² tests
#: exercise it): key -> function names
ONLY = {
    "newton": [
        "tolerances",
        "best_residual",
        "trailing_growth",
        "on_failure",
        "after_iterate",
        "first_increment",
        "next_load",
        "after_attempt",
        "Tolerances.ratio",
    ]
}

#: numba kernel modules: line coverage with NUMBA_DISABLE_JIT=1 (mutmut cannot mutate through @njit).
#: Empty: with the JIT disabled rve.engine does not import (rve/engine/step.py builds its serial
#: twins from the kernels' ``.py_func``, which plain functions lack), so no kernel row is measured;
#: the kernels are checked against their naive twins instead (docs/testing.md).
KERNELS: dict = {}

#: each module's last result (so that --cached can assemble the table from runs made one at a time)
CACHE = os.path.join(tempfile.gettempdir(), "femdem-mutation-results")


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def scratch_copy(dest):
    """The package, the tests and pyproject.toml under dest (no caches, no results)."""
    ignore = shutil.ignore_patterns("__pycache__", ".pytest_cache", "*.pyc", "mutants")
    for d in ("femdem", "rve", "tests"):
        shutil.copytree(os.path.join(ROOT, d), os.path.join(dest, d), ignore=ignore)
    shutil.copy(os.path.join(ROOT, "pyproject.toml"), dest)


def mutmut_config(source, tests):
    """Both packages copied whole into mutmut's tree (so that every import resolves there), the one
    module mutated."""
    return (
        "\n[tool.mutmut]\n"
        'source_paths = ["femdem", "rve"]\n'
        f"only_mutate = [{json.dumps(source)}]\n"
        f"pytest_add_cli_args_test_selection = {json.dumps(tests)}\n"
        'pytest_add_cli_args = ["-p", "no:cacheprovider", "-p", "no:xdist"]\n'
    )


def mutmut_bin():
    exe = os.path.join(os.path.dirname(PY), "mutmut")
    if not os.path.exists(exe):
        sys.exit("tools/mutation.py: mutmut is not installed; allowed: pip install -e '.[mutation]'")
    return exe


def run_mutmut(key, source, tests, survivors=False, keep=None, jobs=1, only=None):
    """(killed, survived, other, the survivors' names and diffs) of one module."""
    work = keep or tempfile.mkdtemp(prefix=f"femdem-mutation-{key}-")
    if os.path.exists(os.path.join(work, "femdem")):
        shutil.rmtree(work)
        os.makedirs(work)
    scratch_copy(work)
    with open(os.path.join(work, "pyproject.toml"), "a") as f:
        f.write(mutmut_config(source, tests))
    env = dict(
        os.environ, NUMBA_CACHE_DIR=os.environ.get("NUMBA_CACHE_DIR", os.path.join(ROOT, ".numba_cache"))
    )
    exe = mutmut_bin()
    t0 = time.time()
    r = subprocess.run(
        ["nice", "-n", "10", exe, "run", "--max-children", str(jobs)],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    if r.returncode != 0:
        log(r.stdout[-3000:] + r.stderr[-3000:])
        raise RuntimeError(f"mutmut run failed for {source} (scratch folder {work})")
    res = subprocess.run(
        [exe, "results", "--all", "true"], cwd=work, env=env, capture_output=True, text=True
    ).stdout
    status = dict(re.findall(r"^\s*(\S+): (\S+.*)$", res, flags=re.M))
    if only:  # the mutants of these functions / methods alone (mutmut names them x_<name>__mutmut_<k>)
        keep = tuple(f"x_{f}__mutmut_" for f in only) + tuple(
            f"xǁ{f.replace('.', 'ǁ')}__mutmut_" for f in only
        )
        status = {n: s for n, s in status.items() if any(t in n for t in keep)}
    counts = {}
    for s in status.values():
        counts[s] = counts.get(s, 0) + 1
    killed = counts.get("killed", 0) + counts.get("timeout", 0)
    survived = counts.get("survived", 0) + counts.get("no tests", 0)
    other = sum(v for k, v in counts.items() if k not in ("killed", "timeout", "survived", "no tests"))
    names = sorted((n for n, s in status.items() if s in ("survived", "no tests")), key=_natural)
    diffs = {}
    if survivors:
        for n in names:
            out = subprocess.run([exe, "show", n], cwd=work, env=env, capture_output=True, text=True).stdout
            diffs[n] = "\n".join(ln for ln in out.splitlines() if ln[:2] in ("- ", "+ "))
    log(
        f"{source}: {killed} killed ({counts.get('timeout', 0)} of them by timeout), {survived} survived "
        f"({counts.get('no tests', 0)} of them reached by no test), {other} other "
        f"({time.time() - t0:.0f} s; {work})"
    )
    if keep is None:
        shutil.rmtree(work, ignore_errors=True)
    return killed, survived, other, diffs or dict.fromkeys(names, "")


def _natural(name):
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def line_coverage(source, tests, jit=True):
    """Percentage of the module's statements the tests execute (coverage.py)."""
    with tempfile.TemporaryDirectory() as d:
        data = os.path.join(d, ".coverage")
        env = dict(os.environ, COVERAGE_FILE=data)
        env.setdefault("NUMBA_CACHE_DIR", os.path.join(ROOT, ".numba_cache"))
        if not jit:
            env["NUMBA_DISABLE_JIT"] = "1"
        mod = os.path.join(ROOT, source)
        r = subprocess.run(
            [
                "nice",
                "-n",
                "10",
                PY,
                "-m",
                "coverage",
                "run",
                f"--include={mod}",
                "-m",
                "pytest",
                "-q",
                "-p",
                "no:cacheprovider",
                "-p",
                "no:xdist",
                *tests,
            ],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
        )
        if r.returncode not in (0, 1):
            log(r.stdout[-2000:] + r.stderr[-2000:])
        out = subprocess.run(
            [PY, "-m", "coverage", "report", f"--include={mod}", "--format=total"],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
        ).stdout.strip()
        try:
            return float(out.splitlines()[-1])
        except (ValueError, IndexError):
            log(f"coverage of {source}: no data ({out!r})")
            return float("nan")


def table(rows):
    lines = [
        "| module | own tests | mutants | killed | survived | mutation score | line coverage |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        if r.get("killed") is None:
            m = k = s = score = "-"
        else:
            tot = r["killed"] + r["survived"]
            m, k, s = str(tot), str(r["killed"]), str(r["survived"])
            score = f"{100.0 * r['killed'] / tot:.0f} %" if tot else "-"
        tests = ", ".join(os.path.relpath(t, "tests") for t in r["tests"])
        lines.append(f"| `{r['source']}` | {tests} | {m} | {k} | {s} | {score} | {r['coverage']:.0f} % |")
    return "\n".join(lines)


def write_doc(text):
    if ROOT not in sys.path:
        sys.path.insert(0, ROOT)
    from rve.util.docblock import replace_doc_block

    replace_doc_block(os.path.join(ROOT, "docs", "testing.md"), "mutation", text)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("modules", nargs="*", help=f"keys of MODULES (default all): {', '.join(MODULES)}")
    ap.add_argument("--survivors", action="store_true", help="print the surviving mutants' diffs")
    ap.add_argument("--coverage-only", action="store_true", help="line coverage only, no mutation run")
    ap.add_argument("--write", action="store_true", help="rewrite the table in docs/testing.md (all modules)")
    ap.add_argument("--kernels", action="store_true", help="the kernel rows' line coverage alone")
    ap.add_argument("--keep", help="scratch folder to keep (one module)")
    ap.add_argument(
        "--cached",
        action="store_true",
        help=f"take the mutation counts of modules not run now from their last run ({CACHE})",
    )
    ap.add_argument("--jobs", type=int, default=1, help="mutants run at once (default 1: a shared machine)")
    a = ap.parse_args(argv)
    keys = [] if a.kernels else (a.modules or list(MODULES))
    bad = [k for k in keys if k not in MODULES]
    if bad:
        ap.error(f"module {bad[0]!r}: unknown; allowed: {sorted(MODULES)}")
    if a.write and (a.modules or a.coverage_only):
        ap.error("--write regenerates the whole table: no module, no --coverage-only (--cached reuses runs)")
    load0 = os.getloadavg()
    rows, survivors = [], {}
    for k in keys:
        src, tests = MODULES[k]
        row = {"source": src, "tests": tests, "killed": None}
        cache = os.path.join(CACHE, f"{k}.json")
        if a.cached and os.path.exists(cache):
            with open(cache) as f:
                row.update(json.load(f))
            survivors[src] = row.pop("survivors")
            log(f"{src}: mutation counts of the run of {row['date']} ({cache})")
        elif not a.coverage_only:
            row["killed"], row["survived"], _, survivors[src] = run_mutmut(
                k, src, tests, a.survivors, a.keep, a.jobs, ONLY.get(k)
            )
            os.makedirs(CACHE, exist_ok=True)
            with open(cache, "w") as f:
                json.dump(
                    {
                        "killed": row["killed"],
                        "survived": row["survived"],
                        "survivors": survivors[src],
                        "date": time.strftime("%Y-%m-%d %H:%M"),
                    },
                    f,
                    indent=1,
                )
        if "coverage" not in row:
            row["coverage"] = line_coverage(src, tests)
            if os.path.exists(cache):
                with open(cache) as f:
                    saved = json.load(f)
                with open(cache, "w") as f:
                    json.dump({**saved, "coverage": row["coverage"]}, f, indent=1)
        rows.append(row)
    if not a.modules:
        for key, (src, tests) in KERNELS.items():
            cache = os.path.join(CACHE, f"{key.split()[0]}-kernel.json")
            if a.cached and os.path.exists(cache):
                with open(cache) as f:
                    cov = json.load(f)["coverage"]
            else:
                cov = line_coverage(src, tests, False)
                os.makedirs(CACHE, exist_ok=True)
                with open(cache, "w") as f:
                    json.dump({"coverage": cov, "date": time.strftime("%Y-%m-%d %H:%M")}, f)
            rows.append({"source": src, "tests": tests, "killed": None, "coverage": cov})
    text = table(rows)
    note = "; counts of each module's last run" if a.cached else ""
    head = (
        f"Measured {time.strftime('%Y-%m-%d')} by `python tools/mutation.py` (mutmut, each module against "
        f"its own tests; load {load0[0]:.1f} at the start{note})."
    )
    print(head + "\n\n" + text)
    for src, names in survivors.items():
        if names:
            print(f"\nsurviving mutants of {src}:")
            for n, diff in names.items():
                print(
                    f"  {n}" + (("\n" + "\n".join("      " + ln for ln in diff.splitlines())) if diff else "")
                )
    if a.write:
        write_doc(head + "\n\n" + text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
