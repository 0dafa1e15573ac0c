"""What the FE² solver writes and reads back: fields, the reaction CSV and plot, checkpoints.

- :mod:`femdem.io.history`: the history columns and one row per load step;
- :mod:`femdem.io.run_files`: the files of one run (folder, fields, CSV, plot) in the order the
  load stepping writes them;
- :mod:`femdem.io.progress`: the start-up summary, the progress bar and the step lines;
- :mod:`femdem.io.cell_fields`: cell averages of stress, strain and the models' diagnostics;
- :mod:`femdem.io.fields`: crash-safe XDMF fields, one HDF5 file per written step and an index
  rewritten atomically (readable after a kill at any moment, one time series across restarts);
- :mod:`femdem.io.output`: ``reactions.csv`` (atomic) and ``reactions.png``;
- :mod:`femdem.io.state`: a run's checkpoint and restart; :mod:`femdem.io.checkpoint`: per-rank
  atomic checkpoints with a fallback to the previous one; :mod:`femdem.io.restart`: the physics
  a restart may not change;
- :mod:`femdem.io.localization`: shear-band measures of the cell strains;
- :mod:`femdem.io.collective`: a write on one rank (or every rank) whose failure every rank sees.
"""
