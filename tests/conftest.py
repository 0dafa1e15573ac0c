import os
import sys

os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".numba_cache"))
# the slow reference implementations (tests/naive.py) are importable from every test folder
sys.path.append(os.path.dirname(os.path.abspath(__file__)))


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``make test``: ``-n 2 --dist loadgroup``) every test file is one group,
    run whole by one worker, so module-scoped fixtures (packings, example runs) are built once;
    all of tests/examples is one group, as its example runs are session fixtures shared across its
    files and some examples write under results/. Without xdist the mark is inert."""
    import pytest

    root = os.path.dirname(os.path.abspath(__file__))
    for item in items:
        rel = os.path.relpath(str(item.path), root).replace(os.sep, "/")
        item.add_marker(pytest.mark.xdist_group("examples" if rel.startswith("examples/") else rel))
