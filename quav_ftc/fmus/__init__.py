"""The FMU side of the quadrotor: the interface (names, units), the parameter mapping from core
presets and scenarios to FMU parameters, and the build of the three FMUs.

Modules: :mod:`.interface` (variable names, units and descriptions), :mod:`.parameters` (the one
core-to-FMU parameter mapping, used by the slaves and the SSP parameter sets alike),
:mod:`.build` (building the slaves of ``fmu_src/`` with pyfmu_build).
"""
