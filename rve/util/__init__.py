"""Bottom layer shared by ``rve`` and ``femdem``: atomic files, messages, the numba cache probe.

Pure Python (numpy at most); nothing here imports the engine.
"""
