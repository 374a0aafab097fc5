"""FMI hosts the tests drive FMUs from: the C host (tests/pyfmu_build/c_host.c, no Python in the
process) and FMPy in this process, both with the C host's input pattern, so their outputs compare
bit for bit."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

C_HOST_SOURCE = Path(__file__).resolve().parent / "pyfmu_build" / "c_host.c"


def compile_c_host(out: Path, header_dir: Path) -> Path:
    """tests/pyfmu_build/c_host.c compiled into ``out`` (no warnings allowed)."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise RuntimeError("no C compiler")
    binary = out / "c_host"
    result = subprocess.run([compiler, "-std=c11", "-O2", "-Wall", "-Wextra", f"-I{header_dir}", str(C_HOST_SOURCE),
                             "-o", str(binary), "-ldl"], capture_output=True, text=True)
    if result.returncode != 0 or result.stderr:
        raise RuntimeError(result.stderr)
    return binary


def value_references(unzipped_dir: Path, names) -> str:
    """The C host's comma-separated value references of ``names`` ("-" for none)."""
    vr = {v.name: v.valueReference for v in read_model_description(str(unzipped_dir)).modelVariables}
    return ",".join(str(vr[n]) for n in names) or "-"


def host_command(c_host, unzipped_dir, steps, inputs, outputs, h=1e-3) -> list[str]:
    description = read_model_description(str(unzipped_dir))
    return [str(c_host), str(unzipped_dir), description.coSimulation.modelIdentifier, description.guid,
            str(steps), repr(h), value_references(unzipped_dir, inputs), value_references(unzipped_dir, outputs)]


def host_outputs(stdout: str) -> dict:
    """``{model identifier or "": [values]}`` from the C host's "output" lines (one FMU: key "")."""
    found: dict = {}
    for line in stdout.splitlines():
        if line.startswith("output "):
            parts = line.split()
            key = parts[1] if len(parts) == 4 else ""
            found.setdefault(key, []).append(float(parts[-1]))
    return found


def fmpy_outputs(unzipped_dir, steps, inputs, outputs, h=1e-3) -> list[float]:
    """The C host's input pattern, driven through FMPy in this process; the outputs after the last step."""
    description = read_model_description(str(unzipped_dir))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=str(unzipped_dir),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="fmpy_host")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        vr = {v.name: v.valueReference for v in description.modelVariables}
        vrs_in = [vr[n] for n in inputs]
        for step in range(steps):
            slave.setReal(vrs_in, [((step + k) % 5) * 0.5 for k in range(len(inputs))])
            slave.doStep(step * h, h)
        values = slave.getReal([vr[n] for n in outputs])
        slave.terminate()
    finally:
        slave.freeInstance()
    return values
