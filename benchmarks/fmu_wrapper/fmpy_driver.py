"""Shared by the pyfmu_build benchmark scripts: open an extracted FMU in FMPy, initialised (FMI 2.0 or 3.0)."""

from __future__ import annotations

from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave


def open_initialised(unzipped: Path, instance_name: str) -> tuple[FMU2Slave | FMU3Slave, dict[str, int]]:
    """An FMU2Slave, or for an FMI 3.0 FMU an FMU3Slave without event mode, in step mode (start time 0), and its
    name -> value reference map."""
    description = read_model_description(str(unzipped))
    fmi3 = description.fmiVersion == "3.0"
    slave = (FMU3Slave if fmi3 else FMU2Slave)(guid=description.guid, unzipDirectory=str(unzipped),
                                               modelIdentifier=description.coSimulation.modelIdentifier,
                                               instanceName=instance_name)
    slave.instantiate()
    if fmi3:
        slave.enterInitializationMode(startTime=0.0)
    else:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, {v.name: v.valueReference for v in description.modelVariables}


def close(slave: FMU2Slave | FMU3Slave) -> None:
    """Terminate, free and unload."""
    slave.terminate()
    slave.freeInstance()
    slave.freeLibrary()

