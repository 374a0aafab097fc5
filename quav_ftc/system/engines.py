"""The same .ssp run by other engines: FMPy's ``simulate_ssp``, ecos (ecospy), libcosim (libcosimpy) and
OMSimulator (OpenModelica's SSP engine, a program given by its path).

Each runner returns the plant's 12 states on the communication grid as an :class:`EngineStates`
with rows labelled by ``t_k = k h``, so they compare row by row with
:class:`~quav_ftc.cosim.master.CoSimulationRun` (docs/cosim.md reports how far each is from
ours and why). ecospy and libcosimpy are optional (``pip install -e '.[test]'``).
"""

from __future__ import annotations

import csv
import os
import shutil
import stat
import subprocess
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Parameter, ParameterSet
from lxml import etree

from quav_ftc.core.vocabulary import STATE_NAMES
from quav_ftc.cosim.system import (
    NS,
    OMS_ANNOTATION,
    OMS_NAMESPACE,
    SSD_NAME,
    read_system,
)

#: The parameter set every engine is told to apply (the one the SSD binds).
BOUND_SET = "default"


@dataclass
class EngineStates:
    """Plant states of one engine run: ``states[i]`` at ``t[i]``; ``labels`` are the engine's own times."""
    engine: str
    t: np.ndarray
    states: np.ndarray
    labels: np.ndarray
    #: What the engine printed (its log), for the engines run as a program.
    log: str = ""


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


def omsimulator_step_size(ssp) -> float:
    """The step of the SSD's OMSimulator annotation (``org.openmodelica`` / ``oms:FixedStepMaster``).

    Raises
    ------
    ValueError
        The system has no such annotation (OMSimulator then refuses to import it).
    """
    with zipfile.ZipFile(ssp) as zf:
        root = etree.fromstring(zf.read(SSD_NAME))
    oms = {"oms": OMS_NAMESPACE}
    for annotation in root.findall("ssd:System/ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") == OMS_ANNOTATION:
            master = annotation.find("oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster", oms)
            if master is not None and master.get("stepSize") is not None:
                return float(master.get("stepSize"))
    raise ValueError(f"{ssp}:{SSD_NAME}: the system has no {OMS_ANNOTATION} annotation with an oms:FixedStepMaster "
                     "stepSize: OMSimulator cannot import it")


def run_omsimulator(ssp, stop_time: float, step_size: float, workdir, executable="OMSimulator",
                    timeout: float = 600, variant: str | None = None, options=()) -> EngineStates:
    """The ``OMSimulator`` program on the archive as it is, a host without Python (its environment is only
    ``PATH=/usr/bin:/bin``); its CSV result (12 significant digits) read back, its log in ``log``.
    ``executable`` is a path or a name on the caller's PATH; OMSimulator runs in ``workdir``.

    OMSimulator's ``oms-ma`` master is Jacobi with an initialisation pass. It takes the communication
    step from the SSD's ``oms:FixedStepMaster`` (``--stepSize`` does not apply to an .ssp), so
    ``step_size`` must be that step (:func:`omsimulator_step_size`); the stop time is ``--stopTime``
    (its default is 1 s, not the DefaultExperiment's). It writes every time point twice (before and
    after it updates the inputs, the plant states equal in both) and counts time as ``t += h``; the
    first row of each ``k = round(t / h)`` is kept, so a last step of a few 1e-11 s, which that clock
    can add at the stop time, is dropped. A non-zero exit status raises RuntimeError with the log's end.

    ``variant``: the name of an SSP variant of the archive (``<set>.ssd`` in its root, one per shipped
    parameter set but ``default``, :func:`quav_ftc.system.quadrotor.variant_names`), run instead of
    SystemStructure.ssd: OMSimulator then runs a Lua script (``omsimulator.lua`` in ``workdir``) that
    imports the archive, ``oms_activateVariant(model, variant)`` and simulates it, stopping with exit
    status 1 at the first call that does not return oms_status_ok. None: the archive's own
    SystemStructure.ssd (the ``default`` set), run as ``OMSimulator ARCHIVE --stopTime= --resultFile=``.

    ``options``: more OMSimulator command-line flags (``"--directionalDerivatives=false"``, docs/cosim.md), with
    ``variant=None`` only.
    """
    options = tuple(options)
    if options and variant is not None:
        raise ValueError("run_omsimulator: options apply to the archive's own SystemStructure.ssd (variant=None)")
    expected = omsimulator_step_size(ssp)
    if abs(expected - step_size) > 1e-12 * step_size:
        raise ValueError(f"{ssp}: OMSimulator steps at the SSD's oms:FixedStepMaster stepSize {expected!r}, "
                         f"not {step_size!r}")
    program = shutil.which(str(executable))  # a path, else a name looked up on the caller's PATH
    if program is None:
        raise FileNotFoundError(f"{executable}: no such program")
    result = Path(workdir).resolve() / "omsimulator.csv"
    if variant is None:
        command = [str(Path(program).resolve()), str(Path(ssp).resolve()), f"--stopTime={stop_time!r}",
                   f"--resultFile={result}", *map(str, options)]
    else:
        script = Path(workdir).resolve() / "omsimulator.lua"
        script.write_text(omsimulator_variant_script(ssp, variant, stop_time, result))
        command = [str(Path(program).resolve()), str(script)]
    result.unlink(missing_ok=True)  # a result of an earlier run is not this run's
    done = subprocess.run(command, cwd=workdir, env={"PATH": "/usr/bin:/bin"}, capture_output=True, text=True,
                          timeout=timeout)
    log = done.stdout + done.stderr
    # OMSimulator exits with 0 when the model fails to initialise; it then writes no result
    if done.returncode != 0 or not result.is_file():
        raise RuntimeError(f"{' '.join(command)} failed ({done.returncode}, result file written: "
                           f"{result.is_file()}): {log[-3000:]}")
    with open(result) as handle:
        rows = list(csv.reader(handle, skipinitialspace=True))
    header = rows[0]
    columns = []
    for name in STATE_NAMES:
        found = [i for i, column in enumerate(header) if column.endswith(f".Plant.{name}")]
        if len(found) != 1:
            raise RuntimeError(f"{result}: expected one column *.Plant.{name}, found {len(found)}")
        columns.append(found[0])
    kept, labels, seen = [], [], set()
    for row in rows[1:]:
        label = float(row[0])
        k = int(round(label / step_size))
        if k not in seen:
            seen.add(k)
            kept.append([float(row[i]) for i in columns])
            labels.append(label)
    labels = np.array(labels)
    k = np.rint(labels / step_size).astype(int)
    return EngineStates("OMSimulator", k * step_size, np.array(kept), labels, log)


def _lua_string(text) -> str:
    return '"' + str(text).replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def omsimulator_variant_script(ssp, variant: str, stop_time: float, result_file) -> str:
    """The Lua script :func:`run_omsimulator` gives OMSimulator to run the archive's variant ``variant``.

    ``oms_importFile`` loads SystemStructure.ssd and lists every other root .ssd as a variant;
    ``oms_activateVariant(model, name)`` makes the variant the model, named ``name``.
    """
    calls = [f"oms_setResultFile(model, {_lua_string(result_file)})", f"oms_setStopTime(model, {stop_time!r})",
             "oms_instantiate(model)", "oms_initialize(model)", "oms_simulate(model)", "oms_terminate(model)",
             "oms_delete(model)"]
    lines = ["local function check(status, call)",
             "  if status ~= 0 then print('error: ' .. call .. ' returned ' .. tostring(status)); os.exit(1) end",
             "end",
             f"local imported, status = oms_importFile({_lua_string(Path(ssp).resolve())})",
             "check(status, 'oms_importFile')",
             f"check(oms_activateVariant(imported, {_lua_string(variant)}), 'oms_activateVariant')",
             f"local model = {_lua_string(variant)}"]
    lines += [f"check({call}, {_lua_string(call.split('(')[0])})" for call in calls]
    return "\n".join(lines) + "\n"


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
