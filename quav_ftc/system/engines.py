"""The same .ssp run by other engines: FMPy's ``simulate_ssp``, ecos (ecospy) and libcosim (libcosimpy).

Each runner returns the plant's 12 states on the communication grid as an :class:`EngineStates`
with rows labelled by ``t_k = k h``, so they compare row by row with
:class:`~quav_ftc.cosim.master.CoSimulationRun` (docs/cosim.md reports how far each is from
ours and why). ecospy and libcosimpy are optional (``pip install -e '.[test]'``).
"""

from __future__ import annotations

import csv
import os
import stat
import subprocess
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Parameter, ParameterSet

from quav_ftc.core.vocabulary import STATE_NAMES
from quav_ftc.cosim.system import read_system

#: The parameter set every engine is told to apply (the one the SSD binds).
BOUND_SET = "default"


@dataclass
class EngineStates:
    """Plant states of one engine run: ``states[i]`` at ``t[i]``; ``labels`` are the engine's own times."""
    engine: str
    t: np.ndarray
    states: np.ndarray
    labels: np.ndarray


def fmpy_parameter_set(ssp):
    """The SSD's own bindings as the ``parameter_set`` argument of :func:`fmpy.ssp.simulation.simulate_ssp`.

    ``simulate_ssp`` ignores the SSD's ParameterBindings; it takes one set with names prefixed by
    the component and cannot set String parameters, so a String binding must equal the FMU's start
    value (true of the ``default`` set: every String there is the paper/cc2/constant default).
    """


    system = read_system(ssp)
    result = ParameterSet(name="bindings")
    with zipfile.ZipFile(ssp) as zf:
        for component in system.components:
            with zf.open(component.source) as fmu:
                starts = {v.name: v.start for v in read_model_description(fmu, validate=False).modelVariables}
            for binding in component.bindings:
                for p in binding.parameters:
                    if p.type == "String":
                        if starts.get(p.name) != p.value:
                            raise ValueError(f"{binding.source}: {component.name}.{p.name} = {p.value!r} differs from "
                                             "the FMU's start value and simulate_ssp cannot set String parameters")
                        continue
                    result.parameters.append(Parameter(name=f"{component.name}.{p.name}", type=p.type, value=p.value))
    return result


def run_fmpy_simulate_ssp(ssp, stop_time: float, step_size: float) -> EngineStates:
    """FMPy's minimal master (Jacobi, no initialisation pass, ``time += h``; anchors in docs/cosim.md).

    Its row labelled ``t`` holds the values after the step from ``t`` to ``t + h``; it is
    relabelled here by its index as ``(i + 1) h``.
    """

    rows = simulate_ssp(str(ssp), stop_time=stop_time, step_size=step_size, parameter_set=fmpy_parameter_set(ssp))
    states = np.column_stack([rows[f"Plant.{name}"] for name in STATE_NAMES])
    return EngineStates("fmpy.simulate_ssp", (np.arange(rows.size) + 1) * step_size, states, rows["time"].copy())


def run_ecospy(ssp, stop_time: float, step_size: float) -> EngineStates:
    """ecos in-process through ecospy, bound set applied by name, states read at full precision each step."""
    from ecospy.EcosSimulation import EcosSimulation  # optional: the test extra

    steps = int(round(stop_time / step_size))
    names = [f"Plant::{name}" for name in STATE_NAMES]
    rows, labels = [], []
    with EcosSimulation(ssp_path=str(ssp), step_size=step_size) as simulation:
        simulation.init(parameter_set=BOUND_SET)
        for k in range(steps + 1):
            if k:
                simulation.step(1)
            rows.append([simulation.get_real(name) for name in names])
            labels.append(simulation.get_time() if hasattr(simulation, "get_time") else k * step_size)
        simulation.terminate()
    return EngineStates("ecos", np.arange(steps + 1) * step_size, np.array(rows), np.array(labels))


def ecos_cli():
    """Path of the ``ecos`` program ecospy ships, made executable (the wheel installs it without the bit)."""
    import ecospy  # optional: the test extra

    binary = Path(ecospy.__file__).parent / "binaries" / "ecos"
    if not binary.is_file():
        raise FileNotFoundError(f"{binary}: ecospy ships no ecos program for this platform")
    if not os.access(binary, os.X_OK):
        binary.chmod(binary.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    return binary


def run_ecos_cli(ssp, stop_time: float, step_size: float, workdir) -> EngineStates:
    """The ``ecos simulate`` program, a host without Python (every ``PYTHON*`` variable removed from its
    environment), on the bound set; its CSV (6 decimals) read back."""

    environment = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON") and k != "LD_PRELOAD"}
    command = [str(ecos_cli()), "simulate", "--path", str(Path(ssp).resolve()), "--stepSize", repr(step_size),
               "--stopTime", repr(stop_time), "--parameterSet", BOUND_SET, "--noParallel"]
    done = subprocess.run(command, cwd=workdir, env=environment, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed ({done.returncode}): {done.stdout[-2000:]}{done.stderr[-2000:]}")
    with open(Path(workdir) / f"{Path(ssp).stem}.csv") as handle:
        rows = list(csv.DictReader(handle, skipinitialspace=True))
    states = np.array([[float(row[f"Plant::{name}[REAL]"]) for name in STATE_NAMES] for row in rows])
    k = np.array([int(row["iterations"]) for row in rows])
    return EngineStates("ecos CLI", k * step_size, states, np.array([float(row["time"]) for row in rows]))


def run_libcosim(ssp, stop_time: float, step_size: float) -> EngineStates:
    """libcosim through libcosimpy: integer-nanosecond clock, the SSD's bindings applied on load."""
    from libcosimpy.CosimExecution import CosimExecution  # optional: the test extra
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # optional
    from libcosimpy.CosimObserver import CosimObserver  # optional

    log_output_level(CosimLogLevel.ERROR)
    step_ns = int(round(step_size * 1e9))
    if step_ns <= 0 or abs(step_ns * 1e-9 - step_size) > 1e-15:
        raise ValueError(f"libcosim steps in whole nanoseconds; {step_size!r} s is not one")
    steps = int(round(stop_time / step_size))
    execution = CosimExecution.from_ssp_file(ssp_path=str(ssp), step_size=step_ns)
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    references = {v.name.decode(): v.reference for v in execution.slave_variables(index["Plant"])}
    wanted = [references[name] for name in STATE_NAMES]
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    rows = []
    for _ in range(steps):
        execution.step(1)
        rows.append(observer.last_real_values(slave_index=index["Plant"], variable_references=wanted))
    t = (np.arange(steps) + 1) * step_size
    return EngineStates("libcosim", t, np.array(rows), t.copy())


def plant_states(run) -> np.ndarray:
    """The 12 plant states of a :class:`~quav_ftc.cosim.master.CoSimulationRun`."""
    return np.column_stack([run.column(f"Plant.{name}") for name in STATE_NAMES])


def difference(engine: EngineStates, run, start_time: float = 0.0) -> float:
    """Max |engine - ours| over every state and the rows both have at ``t >= start_time``."""
    ours = plant_states(run)
    k = np.rint(engine.t / run.meta["step_size"]).astype(int)
    keep = (k < ours.shape[0]) & (engine.t >= start_time - 1e-12)
    return float(np.abs(engine.states[keep] - ours[k[keep]]).max())
