import os
import sys

os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".numba_cache"))
# the slow reference implementations (tests/naive.py) are importable from every test folder
sys.path.append(os.path.dirname(os.path.abspath(__file__)))
