"""Batches of many runs (Monte Carlo, sweeps): their files and who may write them.

* `ftcontrol.batch.lock`: one batch per directory at a time (an exclusive lock file
  holding the owner's PID; a lock left by a dead process is taken over).
* `ftcontrol.batch.store`: the chunk files, the manifest with each chunk's SHA-256,
  resume and overwrite rules.

Planning, executors and the result tables are in `ftcontrol.execution`,
`ftcontrol.montecarlo`, `ftcontrol.sweeps` and `ftcontrol.batch_results`.
"""
