# femdem: the two commands of the README are `make demo` and `make test`; both run `make setup`.
PY      := .venv/bin/python
MPIEXEC := .venv/bin/mpiexec
export NUMBA_CACHE_DIR ?= $(CURDIR)/.numba_cache
# one numba thread per MPI rank in the MPI suite, so ranks x threads never oversubscribe the cores
SMOKE ?= 1

.PHONY: setup demo test test-serial test-mpi lint bench clean mutation
# the serial suite over this many pytest-xdist workers (tests/conftest.py keeps each test file, and
# all of tests/examples, on one worker); XDIST=0 runs it in one process
XDIST ?= 2

setup:
	@bash tools/setup_venv.sh

demo: setup
	$(PY) -m femdem.cli demo

test: setup test-serial test-mpi

test-serial:
	$(PY) -m pytest -q -x $(if $(filter 0,$(XDIST)),-p no:xdist,-n $(XDIST) --dist loadgroup) --durations=15 \
		tests --ignore=tests/mpi

test-mpi:
	NUMBA_NUM_THREADS=1 $(MPIEXEC) -n 2 $(PY) -m pytest -q -x -p no:cacheprovider tests/mpi

# the files checked so far (ruff, [tool.ruff] in pyproject.toml); the rest of the tree joins them
# after the whole-tree `ruff format` of the next sync point
LINT_PATHS := rve/geometry rve/diagnostics rve/grains rve/loading rve/scene rve/util/validation.py \
	rve/util/smoke.py rve/levelset.py rve/shapes.py rve/template.py rve/ccb.py rve/morphology.py \
	rve/parents.py rve/cloning.py rve/clonelib.py rve/runner.py rve/vtk.py \
	tests/rve/geometry tests/rve/diagnostics tests/rve/grains tests/rve/loading tests/rve/scene tests/examples \
	examples/ch2_critical_state.py examples/ch2_friction_sweep.py examples/ch2_peak_strength.py \
	examples/ch3_morphology_study.py examples/clones_vs_parents.py examples/cloning_synthetic.py \
	examples/image_pipeline.py examples/rve_biaxial_2d.py examples/rve_clones_3d.py examples/rve_triaxial_3d.py

lint: setup
	$(PY) -m ruff check $(LINT_PATHS)
	$(PY) -m ruff format --check $(LINT_PATHS)

# mutation score and line coverage of the pure-Python modules (docs/testing.md); needs the
# `mutation` extra: $(PY) -m pip install -e '.[mutation]'
mutation: setup
	$(PY) tools/mutation.py

bench: setup
	$(PY) benchmarks/bench_engine.py

clean:
	rm -rf .numba_cache .pytest_cache build *.egg-info
