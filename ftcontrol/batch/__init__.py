"""Batches of many runs (Monte Carlo, sweeps): plan, execution, files and result tables.

* `ftcontrol.batch.montecarlo`: `monte_carlo` (public as ``ftcontrol.monte_carlo``).
* `ftcontrol.batch.sweep`: `sweep` (public as ``ftcontrol.sweep``).
* `ftcontrol.batch.plan`: the configuration, its chunks, each run's initial state.
* `ftcontrol.batch.worker`: what a worker does with one chunk (`run_chunk`).
* `ftcontrol.batch.executors`: where the chunks run (in process, a process pool, Dask).
* `ftcontrol.batch.progress`: the runs-per-second progress bar.
* `ftcontrol.batch.results`: `BatchResult`, the one-row-per-run table.
* `ftcontrol.batch.lock`: one batch per directory at a time (an exclusive lock file
  holding the owner's PID; a lock left by a dead process is taken over).
* `ftcontrol.batch.store`: the chunk files, the manifest with each chunk's SHA-256,
  resume and overwrite rules.
"""
