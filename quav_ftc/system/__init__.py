"""The quadrotor SSP system on top of the generic master (:mod:`quav_ftc.cosim`).

Modules: :mod:`.quadrotor` (the installed system description, results as a SimulationResult),
:mod:`.archive` (the FMUs and the .ssp archive, a user's parameter sets checked), :mod:`.run`
(running an .ssp into a SimulationResult: the one way, for ``simulate`` and the campaign's
``fmu`` backend), :mod:`.engines` (the same archive in other SSP engines, for comparisons),
:mod:`.conformance` (reference traces, their tolerances in every host, the cross-check evidence).
"""
