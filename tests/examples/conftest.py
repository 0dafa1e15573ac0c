"""Each example runs once per session at its smoke size; every test of it reads that run."""

import pytest

from example_runs import run_example


@pytest.fixture(scope="session")
def example(tmp_path_factory):
    runs = {}

    def get(name):
        if name not in runs:
            runs[name] = run_example(name, tmp_path_factory.mktemp(name))
        return runs[name]

    return get
