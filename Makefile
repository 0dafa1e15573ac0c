# femdem: the two commands of the README are `make demo` and `make test`; both run `make setup`.
PY      := .venv/bin/python
MPIEXEC := .venv/bin/mpiexec
export NUMBA_CACHE_DIR ?= $(CURDIR)/.numba_cache
# one numba thread per MPI rank in the MPI suite, so ranks x threads never oversubscribe the cores
SMOKE ?= 1

.PHONY: setup demo test test-serial test-mpi bench clean

setup:
	@bash tools/setup_venv.sh

demo: setup
	$(PY) -m femdem.cli demo

test: setup test-serial test-mpi

test-serial:
	$(PY) -m pytest -q -x tests --ignore=tests/mpi

test-mpi:
	NUMBA_NUM_THREADS=1 $(MPIEXEC) -n 2 $(PY) -m pytest -q -x -p no:cacheprovider tests/mpi

bench: setup
	$(PY) benchmarks/bench_engine.py

clean:
	rm -rf .numba_cache .pytest_cache build *.egg-info
