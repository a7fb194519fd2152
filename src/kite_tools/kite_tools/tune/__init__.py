"""`kite tune`: set-points per wind by Optuna on Dask, a gain schedule and its validation (docs/sweep.md)."""
