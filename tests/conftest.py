import os
import sys

os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".numba_cache"))
# the slow reference implementations (tests/naive.py) are importable from every test folder
sys.path.append(os.path.dirname(os.path.abspath(__file__)))


#: tests/examples files that read more than one example: grouped with the first, whose group the
#: others join (each example then runs once per suite, on one worker)
EXAMPLE_GROUPS = {"rve_scene_examples": "rve_biaxial_2d", "rve_triaxial_3d": "rve_biaxial_2d"}


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist (``make test``: ``-n 2 --dist loadgroup``) every test file is one group,
    run whole by one worker, so module-scoped fixtures (packings, cells) are built once. In
    tests/examples, where each example's smoke run is a session fixture read by several files,
    the group is the example (test_smoke_numbers.py's case for it and test_<example>.py): each
    example runs once, and the examples spread over the workers. Without xdist the mark is inert."""
    import pytest

    root = os.path.dirname(os.path.abspath(__file__))
    for item in items:
        rel = os.path.relpath(str(item.path), root).replace(os.sep, "/")
        group = rel
        if rel.startswith("examples/"):
            callspec = getattr(item, "callspec", None)
            name = callspec.params.get("name") if callspec else None
            name = name or os.path.splitext(os.path.basename(rel))[0].removeprefix("test_")
            group = "example:" + EXAMPLE_GROUPS.get(name, name)
        item.add_marker(pytest.mark.xdist_group(group))


def pytest_configure(config):
    # the grouping mark of pytest-xdist, known also when it is not loaded (XDIST=0: -p no:xdist)
    config.addinivalue_line("markers", "xdist_group(name): run the tests of one group on one xdist worker")
