"""A generic SSP/FMPy co-simulation master: it knows FMI and SSP, not quadrotors.

Modules: :mod:`.system` (reading an .ssp: the SSD, its bindings and parameter sets),
:mod:`.ssp_files` (writing SSD/SSV texts and archives), :mod:`.values` (typed parameter values),
:mod:`.components` (the one FMPy host of an FMU, with its log), :mod:`.master` (the fixed-step
Gauss-Seidel/Jacobi master), :mod:`.regression` (one FMU against a recorded reference trace).
"""
