"""Bottom layer shared by ``rve`` and ``femdem``: validation (one reader, one ``SceneError``, one
message style), the Voigt convention, atomic files, cost estimates, the numba cache probe.

Pure Python (numpy at most); nothing here imports the engine.
"""
