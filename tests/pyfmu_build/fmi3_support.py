"""Helpers of the FMI 3.0 pyfmu_build tests: the slaves built as FMI 3.0 FMUs, opening one in FMPy's FMU3Slave
with a recording logger, the FMI 3.0 C host (tests/pyfmu_build/fmi3_c_host.c) and ticking a clock."""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi3 import FMU3Slave, fmi3Float64, fmi3IntervalQualifier, fmi3LogMessageCallback, fmi3ValueReference
from pyfmu_test_support import SLAVE_FILES, SLAVES

from pyfmu_build.builder import fmi2_header_dir

FMI3_SLAVE_FILES = {name: SLAVE_FILES[name] for name in ("Lag", "Modes", "TwinA", "TwinB", "Faulty")}
FMI3_SLAVE_FILES["Sampler"] = SLAVES / "sampler.py"
C_HOST3_SOURCE = Path(__file__).resolve().parent / "fmi3_c_host.c"


class Recorder3:
    """An FMI 3.0 logMessage callback that records (status, category, message)."""

    def __init__(self):
        self.messages: list[tuple[int, str, str]] = []
        self.callback = fmi3LogMessageCallback(self._log)

    def _log(self, environment, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))

    def text(self) -> str:
        return "\n".join(message for _, _, message in self.messages)


def unzip(fmu: Path, target: Path) -> Path:
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(target)
    return target


def open_slave3(unzipped_dir: Path, instance_name: str = "instance", event_mode: bool = False,
                logging_on: bool = False) -> FMU3Slave:
    """An instantiated FMU3Slave with ``.recorder`` (its log) and ``.vr`` (name -> value reference)."""
    description = read_model_description(str(unzipped_dir))
    slave = FMU3Slave(guid=description.guid, unzipDirectory=str(unzipped_dir),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName=instance_name)
    recorder = Recorder3()
    slave.instantiate(loggingOn=logging_on, eventModeUsed=event_mode, logMessage=recorder.callback)
    slave.recorder = recorder
    slave.vr = {variable.name: variable.valueReference for variable in description.modelVariables}
    return slave


def interval(slave: FMU3Slave, clock: int) -> tuple[float, int]:
    """``(interval, qualifier)`` of the clock from fmi3GetIntervalDecimal."""
    intervals, qualifiers = (fmi3Float64 * 1)(), (fmi3IntervalQualifier * 1)()
    slave.fmi3GetIntervalDecimal(slave.component, (fmi3ValueReference * 1)(clock), 1, intervals, qualifiers)
    return intervals[0], qualifiers[0]


def tick(slave: FMU3Slave, clock: int, first: bool = False) -> None:
    """One tick of the input clock at the current time: into Event Mode (unless ``first``, right after
    initialisation), activate, update, back to Step Mode. Set the inputs before with ``first`` or in between."""
    if not first:
        slave.enterEventMode()
    slave.setClock([clock], [True])
    slave.updateDiscreteStates()
    slave.enterStepMode()


def compile_c_host3(out: Path) -> Path:
    """tests/pyfmu_build/fmi3_c_host.c compiled into ``out`` (no warnings allowed)."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    binary = out / "fmi3_c_host"
    result = subprocess.run([compiler, "-std=c11", "-O2", "-Wall", "-Wextra", f"-I{fmi2_header_dir()}",
                             str(C_HOST3_SOURCE), "-o", str(binary), "-ldl"], capture_output=True, text=True)
    if result.returncode != 0 or result.stderr:
        raise RuntimeError(result.stderr)
    return binary


def host3_pattern(step: int, count: int) -> list[float]:
    """The inputs the C host sets before step ``step`` (c_host.c's pattern)."""
    return [((step + k) % 5) * 0.5 for k in range(count)]


def fmpy3_outputs(unzipped_dir: Path, steps: int, inputs, outputs, h: float, clock: str | None = None) -> list:
    """The C host's sequence driven through FMU3Slave in this process: the outputs after the last step."""
    slave = open_slave3(unzipped_dir, "fmpy_host", event_mode=clock is not None)
    try:
        slave.enterInitializationMode(startTime=0.0)
        slave.exitInitializationMode()
        vrs_in = [slave.vr[name] for name in inputs]
        for step in range(steps):
            if clock is not None and step > 0:
                slave.enterEventMode()
            slave.setFloat64(vrs_in, host3_pattern(step, len(vrs_in)))
            if clock is not None:
                tick(slave, slave.vr[clock], first=True)
            slave.doStep(step * h, h)
        values = slave.getFloat64([slave.vr[name] for name in outputs])
        slave.terminate()
    finally:
        slave.freeInstance()
    return values


__all__ = ["FMI3_SLAVE_FILES", "Recorder3", "compile_c_host3", "fmpy3_outputs", "host3_pattern", "interval",
           "open_slave3", "tick", "unzip"]
