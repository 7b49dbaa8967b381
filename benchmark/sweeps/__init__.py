"""Sweeps: one sequence, many detector configurations, a table and a plot in ``results/sweeps/``.

Three kinds of sweep file, told apart by their tables (``files.sweep_kind``): a parameter grid
(``grid``), the fixed-point detector's word lengths (``fixed_point``) and its designs x search
sizes with synthesis counts (``hardware``). What they share is in ``common`` (the pydantic base
of a sweep file, the grid expansion, the Pareto front, reading a published table; the progress
is ``core.progress.Ticks``); their plots are in ``plots``; ``files`` loads and runs a sweep file of any kind.
"""
