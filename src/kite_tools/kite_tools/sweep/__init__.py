"""`kite sweep`: many deterministic batch runs of a scenario over axes of its keys, on Dask (docs/sweep.md).

cases.py (the runs and their ids), runner.py (one run on a worker: a row), engine.py (Dask: local cluster or a
scheduler's address, progress bar), table.py (journal and CSV), plots.py (power curve, slack / stall / crash,
cycle time), core.py (run_sweep: resume, interrupt, write).
"""
