"""quav-ftc: fault-tolerant quadrotor control with a fixed-time ESO (Liu et al., Mathematics 2022).

The core library (:mod:`quav_ftc.core`) holds the plant, observers, control laws,
controllers, scenarios, metrics and the reference simulator; it imports nothing from FMI.
Everything else (FMUs, the SSP master, the analysis, the CLI) is built on it.
"""

__version__ = "0.1.0"
