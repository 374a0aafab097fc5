"""Shared helpers of the pyfmu_build tests: slave files, a recording logger, opening an FMU in FMPy."""

from __future__ import annotations

import ctypes
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

HERE = Path(__file__).parent
SLAVES = HERE / "slaves"
SLAVE_FILES = {
    "Lag": SLAVES / "lag.py",
    "Oscillators": SLAVES / "oscillators.py",
    "Faulty": SLAVES / "faulty.py",
    "TwinA": SLAVES / "twin_a" / "model.py",
    "TwinB": SLAVES / "twin_b" / "model.py",
    "PackageUser": SLAVES / "package_user" / "user.py",
    "HostSet": SLAVES / "host_set.py",
    "Modes": SLAVES / "modes.py",
    "Interruptible": SLAVES / "interruptible.py",
    "MissingImport": SLAVES / "missing_import.py",
}


class Recorder:
    """fmi2CallbackFunctions whose logger records (status, category, message)."""

    def __init__(self):
        self.messages: list[tuple[int, str, str]] = []
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        libc = ctypes.CDLL(None)
        self._calloc = fmi2CallbackAllocateMemoryTYPE(libc.calloc)
        self._free = fmi2CallbackFreeMemoryTYPE(libc.free)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = self._calloc
        self.callbacks.freeMemory = self._free
        addLoggerProxy(ctypes.byref(self.callbacks))

    def _log(self, environment, instance_name, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))

    def text(self) -> str:
        return "\n".join(message for _, _, message in self.messages)


def open_slave(unzipped_dir: Path, instance_name: str = "instance", logging_on: bool = False):
    """An instantiated FMPy FMU2Slave and its Recorder."""
    description = read_model_description(str(unzipped_dir))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=str(unzipped_dir),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName=instance_name)
    recorder = Recorder()
    slave.instantiate(callbacks=recorder.callbacks, loggingOn=logging_on)
    slave.recorder = recorder
    slave.vr = {variable.name: variable.valueReference for variable in description.modelVariables}
    return slave
