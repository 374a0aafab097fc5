"""Shared by the pyfmu_build benchmark scripts: open an extracted FMU in FMPy, initialised."""

from __future__ import annotations

from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave


def open_initialised(unzipped: Path, instance_name: str) -> tuple[FMU2Slave, dict[str, int]]:
    """An FMU2Slave in step mode (start time 0) and its name -> value reference map."""
    description = read_model_description(str(unzipped))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=str(unzipped),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName=instance_name)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, {v.name: v.valueReference for v in description.modelVariables}


def close(slave: FMU2Slave) -> None:
    """Terminate, free and unload."""
    slave.terminate()
    slave.freeInstance()
    slave.freeLibrary()
