"""Helpers of the FMU tests: open an extracted FMU in FMPy with a recording logger."""

from __future__ import annotations

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from quav_ftc.cosim.regression import FmuLogger


def open_fmu(unzipped_dir, instance_name: str = "test"):
    """An instantiated ``FMU2Slave`` with ``.vr`` (name -> value reference) and ``.logger``."""
    description = read_model_description(str(unzipped_dir))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=str(unzipped_dir),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName=instance_name)
    slave.logger = FmuLogger()
    slave.instantiate(callbacks=slave.logger.callbacks)
    slave.vr = {variable.name: variable.valueReference for variable in description.modelVariables}
    slave.description = description
    return slave


def refs(slave, names) -> list:
    return [slave.vr[name] for name in names]


def initialise(slave, start_time: float = 0.0, reals=None, strings=None) -> None:
    """setupExperiment, parameters (before init), enter/exit initialisation."""
    for name, value in (strings or {}).items():
        slave.setString([slave.vr[name]], [value])
    for name, value in (reals or {}).items():
        slave.setReal([slave.vr[name]], [value])
    slave.setupExperiment(startTime=start_time)
    slave.enterInitializationMode()
    slave.exitInitializationMode()


def logged(slave) -> str:
    return "\n".join(text for _, text in slave.logger.messages)
