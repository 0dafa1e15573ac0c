"""What the FE² solver writes and reads back: fields, the reaction CSV and plot, checkpoints.

- :mod:`femdem.io.fields`: crash-safe XDMF fields, one HDF5 file per written step and an index
  rewritten atomically (readable after a kill at any moment, one time series across restarts);
- :mod:`femdem.io.output`: ``reactions.csv`` (atomic) and ``reactions.png``;
- :mod:`femdem.io.checkpoint`: per-rank atomic checkpoints with a fallback to the previous one;
- :mod:`femdem.io.collective`: a write on one rank (or every rank) whose failure every rank sees.
"""
