"""The paper's job as a library: the reproduce runs, their tables, the claim-by-claim check, the
figures, and the ``simulate`` job that files a co-simulated run the same way.

Modules: :mod:`.reproduce` (runs and tables of ``quav-ftc reproduce``), :mod:`.claims` (the
section-4 claims), :mod:`.plots` (the figures), :mod:`.simulate` (one co-simulated run's outputs).
"""
