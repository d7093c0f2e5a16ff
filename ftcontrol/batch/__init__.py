"""Batches of many runs (Monte Carlo, sweeps): plan, execution, files and result tables.

* `ftcontrol.batch.montecarlo`: `monte_carlo` (public as ``ftcontrol.monte_carlo``).
* `ftcontrol.batch.sweep`: `sweep` (public as ``ftcontrol.sweep``).
* `ftcontrol.batch.executors`: the chunk plan, the per-chunk work and where it runs
  (in process, a process pool, Dask).
* `ftcontrol.batch.results`: `BatchResult`, the one-row-per-run table.
* `ftcontrol.batch.lock`: one batch per directory at a time (an exclusive lock file
  holding the owner's PID; a lock left by a dead process is taken over).
* `ftcontrol.batch.store`: the chunk files, the manifest with each chunk's SHA-256,
  resume and overwrite rules.
"""
