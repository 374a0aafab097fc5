"""Fault campaigns: sweep faults, disturbances, initial errors, B0 mismatch and controllers over
many runs, on this machine or a Dask cluster, and summarise robustness per controller.

Modules: :mod:`.spec` (the campaign file and its expansion into runs), :mod:`.rows` (a run's
scenario and preset), :mod:`.execute` (one run, as a worker does it), :mod:`.batches` (lockstep
batches of core runs, with forks: the default unit of work), :mod:`.table` (the results
table on disk), :mod:`.runner` (Dask), :mod:`.summary` and :mod:`.plots` (outputs),
and :mod:`.replay` (one run again from its run file).
"""
