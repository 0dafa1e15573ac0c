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

test: setup lint test-serial test-mpi

test-serial:
	$(PY) -m pytest -q -x $(if $(filter 0,$(XDIST)),-p no:xdist,-n $(XDIST) --dist loadgroup) --durations=15 \
		tests --ignore=tests/mpi

test-mpi:
	NUMBA_NUM_THREADS=1 $(MPIEXEC) -n 2 $(PY) -m pytest -q -x -p no:cacheprovider tests/mpi

# ruff ([tool.ruff] in pyproject.toml) over the whole tree: formatting, then the lint rules
lint: setup
	$(PY) -m ruff format --check --quiet .
	$(PY) -m ruff check --quiet .

# mutation score and line coverage of the pure-Python modules (docs/testing.md); needs the
# `mutation` extra: $(PY) -m pip install -e '.[mutation]'
mutation: setup
	$(PY) tools/mutation.py

bench: setup
	$(PY) benchmarks/bench_engine.py

clean:
	rm -rf .numba_cache .pytest_cache build *.egg-info
