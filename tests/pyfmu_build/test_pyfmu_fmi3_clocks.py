"""Clocks (pyfmu_build.clocks): a slave's periodic input clock in FMI 3.0 co-simulation with event mode, the
controller FMU's sample clock against its FMI 2.0 build and its FMI 3.0 build with the clock as steps
(``clocks="step"``), and what the builder refuses."""

from __future__ import annotations

import math
import subprocess
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmi3_support import (
    Recorder3,
    compile_c_host3,
    fmpy3_outputs,
    interval,
    open_slave3,
    tick,
    unzip,
)
from fmi_tools import run_tool
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave, fmi3Float64, fmi3ValueReference
from fmpy.validation import validate_fmu
from pyfmu_test_support import SLAVES

from pyfmu_build import Clock, Real, Slave, String, build_fmu
from pyfmu_build.builder import BuildError
from pyfmu_build.cli import main as pyfmu_build_main

ROOT = Path(__file__).resolve().parents[2]
CONTROLLER = ROOT / "fmu_src" / "fault_tolerant_controller.py"
CHANGED, UNCHANGED = 2, 1  # fmi3IntervalChanged, fmi3IntervalUnchanged


def refused(slave, call, *args):
    with pytest.raises(FMICallException) as caught:
        getattr(slave, call)(*args)
    assert caught.value.status == 3
    return slave.recorder.messages[-1][2]


def write_slave(directory: Path, body: str, name: str = "clocked") -> Path:
    path = directory / f"{name}.py"
    path.write_text("from pyfmu_build import Clock, Integer, Real, Slave, String\n\n\n" + textwrap.dedent(body))
    return path


def write_ticker(directory: Path) -> Path:
    """A slave whose clock has no FMI 2.0 choice (fmi2=None): it must be built with the clock."""
    return write_slave(directory, '''
        class Ticker(Slave):
            y = Real(causality="output")
            beat = Clock(0.5, clocks=("y",))

            def step(self, time, step_size):
                self.y = time
        ''')


# ---------------------------------------------------------------------------- the modelDescription
def test_clock_and_clocked_outputs_in_the_model_description(fmus3):
    description = read_model_description(str(fmus3["Sampler"]))
    by_name = {v.name: v for v in description.modelVariables}
    clock = by_name["tick"]
    assert (clock.type, clock.causality, clock.intervalVariability) == ("Clock", "input", "constant")
    assert clock.valueReference == 5  # after u, y, level, ticks and the time (4)
    for name in ("y", "ticks"):
        assert by_name[name].variability == "discrete" and [c.name for c in by_name[name].clocks] == ["tick"]
    assert by_name["level"].clocks in (None, []) and by_name["level"].variability == "continuous"
    outputs = {u.variable.name: [v.name for v in u.dependencies or []] for u in description.outputs}
    # a tick runs step, which reads the inputs set in Event Mode: the clock and every input
    assert outputs == {"y": ["tick", "u"], "ticks": ["tick", "u"], "level": []}
    assert "y" not in [u.variable.name for u in description.initialUnknowns]


def test_interval_decimal_is_written_for_a_constant_clock(fmus3):
    with zipfile.ZipFile(fmus3["Sampler"]) as archive:
        xml = archive.read("modelDescription.xml").decode()
    assert ('<Clock name="tick" valueReference="5" description="the sample instants" causality="input" '
            'intervalVariability="constant" intervalDecimal="0.01"/>') in xml


# ---------------------------------------------------------------------------- ticking in event mode
def test_outputs_change_only_at_ticks(unzipped3):
    slave = open_slave3(unzipped3["Sampler"], event_mode=True)
    vr, clock = slave.vr, slave.vr["tick"]
    slave.enterInitializationMode(startTime=0.0)
    slave.setFloat64([vr["u"]], [1.5])
    slave.exitInitializationMode()  # into Event Mode: the tick at the start time
    assert interval(slave, clock) == (0.01, CHANGED)
    assert interval(slave, clock) == (0.01, UNCHANGED)
    assert slave.getFloat64([vr["y"]]) == [0.0] and slave.getInt32([vr["ticks"]]) == [0]
    tick(slave, clock, first=True)
    assert slave.getFloat64([vr["y"]]) == [2 * 1.5 + 0.01] and slave.getInt32([vr["ticks"]]) == [1]
    t = 0.0
    for k in range(1, 6):
        # between ticks: inputs change, steps of any size pass, the clocked outputs hold
        for _ in range(4):
            slave.setFloat64([vr["u"]], [float(k)])
            slave.doStep(t, 0.0025)
            t += 0.0025
            assert slave.getInt32([vr["ticks"]]) == [k] and slave.getFloat64([vr["level"]]) == [float(k - 1) or 1.5]
        tick(slave, clock)
        assert slave.getFloat64([vr["y"]]) == [2.0 * k + 0.01] and slave.getInt32([vr["ticks"]]) == [k + 1]
    # an event without the clock, or a second update in the same event, is no tick
    slave.enterEventMode()
    slave.updateDiscreteStates()
    slave.setClock([clock], [True])
    slave.updateDiscreteStates()
    slave.updateDiscreteStates()
    slave.setClock([clock], [False])
    slave.updateDiscreteStates()
    slave.enterStepMode()
    assert slave.getInt32([vr["ticks"]]) == [7]
    slave.terminate()
    slave.freeInstance()


def test_a_host_without_event_mode_is_refused_with_the_reason(unzipped3):
    with pytest.raises(Exception, match="Failed to instantiate"):
        open_slave3(unzipped3["Sampler"], event_mode=False)
    # the same instantiation with a logger, to read the reason
    description = read_model_description(str(unzipped3["Sampler"]))
    slave = FMU3Slave(guid=description.guid, unzipDirectory=str(unzipped3["Sampler"]), modelIdentifier="Sampler",
                      instanceName="x")
    recorder = Recorder3()
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(eventModeUsed=False, logMessage=recorder.callback)
    assert recorder.text() == (
        "fmi3InstantiateCoSimulation: this FMU has the input clock 'tick', which a host ticks in Event Mode only "
        "(FMI 3.0 requires eventModeUsed = true for an FMU with clocks); instantiate it with eventModeUsed = true, or "
        "use its FMI 2.0 build, where every fmi2DoStep is a sample")
    slave.freeLibrary()


def test_a_host_in_event_mode_that_never_ticks_is_warned_once(unzipped3):
    slave = open_slave3(unzipped3["Sampler"], event_mode=True)
    slave.enterInitializationMode(startTime=0.0)
    slave.setFloat64([slave.vr["u"]], [1.0])
    slave.exitInitializationMode()
    slave.enterStepMode()
    for k in range(5):
        slave.doStep(k * 0.01, 0.01)  # fmi3Warning the first time: FMPy does not raise
    warnings = [message for status, _, message in slave.recorder.messages if status == 1]
    assert warnings == ["fmi3DoStep: the clock 'tick' was due at t = 0 (interval 0.01) but the host did not tick it; a "
                        "host ticks an input clock in Event Mode (fmi3EnterEventMode, fmi3SetClock, "
                        "fmi3UpdateDiscreteStates), and until it does the clocked outputs hold their values (reported "
                        "once)"]
    assert slave.getFloat64([slave.vr["y"]]) == [0.0] and slave.getInt32([slave.vr["ticks"]]) == [0]
    slave.terminate()
    slave.freeInstance()


def test_fmusim_with_the_clocked_fmu(fmus3, tmp_path):
    """fmusim 0.0.39 ticks no input clock: without event mode it is refused, with it warned."""
    arguments = ("--interface-type", "cs", "--stop-time", "0.05", "--output-interval", "0.01", "--output-file",
                 str(tmp_path / "out.csv"), str(fmus3["Sampler"]))
    refused_run = run_tool("fmusim", *arguments)
    assert refused_run.returncode != 0 and "which a host ticks in Event Mode only" in refused_run.stdout
    warned = run_tool("fmusim", "--event-mode-used", *arguments)
    assert "the clock 'tick' was due at t = 0 (interval 0.01) but the host did not tick it" in warned.stdout


def test_clock_calls_with_wrong_references_or_states_are_errors(unzipped3):
    slave = open_slave3(unzipped3["Sampler"], event_mode=True)
    clock = slave.vr["tick"]
    assert refused(slave, "setClock", [clock], [True]) == "fmi3SetClock is not allowed in state Instantiated"
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    assert "value reference 0 is not a clock; this FMU's only clock is 'tick' (value reference 5)" in refused(
        slave, "setClock", [0], [True])
    assert "'tick' is an input clock, which the host sets (fmi3SetClock)" in refused(slave, "getClock", [clock])
    # (FMPy's setIntervalDecimal passes lists to ctypes: the low-level call)
    assert "fmi3SetIntervalDecimal is not supported" in refused(
        slave, "fmi3SetIntervalDecimal", slave.component, (fmi3ValueReference * 1)(clock), 1, (fmi3Float64 * 1)(0.02))
    slave.enterStepMode()
    assert refused(slave, "setClock", [clock], [True]) == "fmi3SetClock is not allowed in state StepMode"
    slave.terminate()
    slave.freeInstance()


def test_state_round_trips_across_ticks_are_bit_identical(unzipped3):
    slave = open_slave3(unzipped3["Sampler"], event_mode=True)
    vr, clock = slave.vr, slave.vr["tick"]
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    slave.enterStepMode()

    def run(start, count):
        values = []
        for k in range(start, start + count):
            slave.enterEventMode()
            slave.setFloat64([vr["u"]], [math.sin(k)])
            tick(slave, clock, first=True)
            slave.doStep(k * 0.01, 0.01)
            values.append(slave.getFloat64([vr["y"]])[0])
        return np.array(values).tobytes()

    run(0, 3)
    data = slave.serializeFMUState(slave.getFMUState())
    after = run(3, 10)
    slave.setFMUState(slave.deserializeFMUState(data))
    assert run(3, 10) == after
    # a state taken in Event Mode restores into Event Mode, the clock to be set anew
    slave.enterEventMode()
    in_event = slave.getFMUState()
    slave.enterStepMode()
    slave.setFMUState(in_event)
    slave.setClock([clock], [True])
    slave.updateDiscreteStates()
    slave.enterStepMode()
    assert slave.getInt32([vr["ticks"]]) == [14]
    slave.terminate()
    slave.freeInstance()


def test_c_host_ticks_the_clock_like_fmpy(unzipped3, tmp_path):
    host = compile_c_host3(tmp_path)
    directory = unzipped3["Sampler"]
    description = read_model_description(str(directory))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    result = subprocess.run([str(host), str(directory), "Sampler", description.guid, "30", "0.01", str(vr["u"]),
                             f"{vr['y']},{vr['level']}", str(vr["tick"])], capture_output=True, text=True,
                            env={"PATH": "/usr/bin:/bin"}, timeout=120)
    assert result.returncode == 0, result.stderr
    assert "replay identical" in result.stdout
    values = [float(line.split()[2]) for line in result.stdout.splitlines() if line.startswith("output ")]
    assert values == fmpy3_outputs(directory, 30, ["u"], ["y", "level"], 0.01, clock="tick")
    assert values[0] == 2 * ((29 % 5) * 0.5) + 0.01


# ---------------------------------------------------------------------------- the controller FMU
@pytest.fixture(scope="module")
def controllers(tmp_path_factory):
    """The controller FMU built for FMI 2.0, FMI 3.0 and FMI 3.0 with the clock as steps ("3 step"), extracted."""
    out = tmp_path_factory.mktemp("controller")
    built = {version: build_fmu(CONTROLLER, out / f"v{version}", fmi_version=version) for version in (2, 3)}
    built["3 step"] = build_fmu(CONTROLLER, out / "v3step", fmi_version=3, clocks="step")
    return {version: (fmu, unzip(fmu, out / f"u{version}".replace(" ", ""))) for version, fmu in built.items()}


def test_controller_fmi3_has_a_fixed_sample_clock(controllers):
    fmu, _ = controllers[3]
    assert validate_fmu(str(fmu)) == []
    description = read_model_description(str(fmu))
    by_name = {v.name: v for v in description.modelVariables}
    assert by_name["sample_clock"].intervalVariability == "fixed"
    outputs = [u.variable for u in description.outputs]
    assert len(outputs) == 33 and all([c.name for c in v.clocks] == ["sample_clock"] for v in outputs)
    # the FMI 2.0 build has no clock
    assert "sample_clock" not in {v.name for v in read_model_description(str(controllers[2][0])).modelVariables}


def test_controller_fmi3_step_build_has_no_clock_and_validates(controllers):
    fmu, _ = controllers["3 step"]
    assert validate_fmu(str(fmu)) == []
    done = subprocess.run(["fmpy", "validate", str(fmu)], capture_output=True, text=True, timeout=120)
    assert "No problems found" in done.stdout, done.stdout + done.stderr
    description = read_model_description(str(fmu))
    assert description.fmiVersion == "3.0"
    assert [v.name for v in description.modelVariables if v.type == "Clock"] == []
    clocked = read_model_description(str(controllers[3][0]))
    # the same variables and value references, the outputs not clocked (nor discrete), the time where it was
    assert ([(v.name, v.valueReference) for v in description.modelVariables]
            == [(v.name, v.valueReference) for v in clocked.modelVariables if v.type != "Clock"])
    outputs = [u.variable for u in description.outputs]
    assert len(outputs) == 33 and all(not v.clocks and v.variability == "continuous" for v in outputs)
    with zipfile.ZipFile(fmu) as archive:
        assert "clocks=step" in archive.read("resources/pyfmu_record.txt").decode().splitlines()


def test_controller_ticks_equal_its_fmi2_and_fmi3_step_builds_bit_for_bit(controllers):
    description = read_model_description(str(controllers[2][0]))
    inputs = [v.name for v in description.modelVariables if v.causality == "input"]
    outputs = [v.name for v in description.modelVariables if v.causality == "output"]
    fmi3 = open_slave3(controllers[3][1], "c3", event_mode=True)
    # the step build runs in a host without event mode (as ecos instantiates), each doStep one sample
    stepped = open_slave3(controllers["3 step"][1], "c3step", event_mode=False)
    fmi2 = FMU2Slave(guid=description.guid, unzipDirectory=str(controllers[2][1]),
                     modelIdentifier="FaultTolerantController", instanceName="c2")
    fmi2.instantiate()
    vr3, vr2 = fmi3.vr, {v.name: v.valueReference for v in description.modelVariables}

    def measured(t):
        return [0.2 * math.sin(3 * t + k) for k in range(len(inputs))]

    fmi3.enterInitializationMode(startTime=0.0)
    stepped.enterInitializationMode(startTime=0.0)
    fmi2.setupExperiment(startTime=0.0)
    fmi2.enterInitializationMode()
    fmi3.setFloat64([vr3[n] for n in inputs], measured(0.0))
    stepped.setFloat64([stepped.vr[n] for n in inputs], measured(0.0))
    fmi2.setReal([vr2[n] for n in inputs], measured(0.0))
    fmi3.exitInitializationMode()
    stepped.exitInitializationMode()
    fmi2.exitInitializationMode()
    sample, qualifier = interval(fmi3, vr3["sample_clock"])
    assert (sample, qualifier) == (1e-3, CHANGED)  # the default preset's sample time
    assert fmi3.getFloat64([vr3[n] for n in outputs]) == fmi2.getReal([vr2[n] for n in outputs])
    assert stepped.getFloat64([stepped.vr[n] for n in outputs]) == fmi2.getReal([vr2[n] for n in outputs])
    for k in range(300):
        t = k * sample
        if k:
            fmi3.enterEventMode()
        fmi3.setFloat64([vr3[n] for n in inputs], measured(t))
        tick(fmi3, vr3["sample_clock"], first=True)
        held = fmi3.getFloat64([vr3[n] for n in outputs])
        fmi3.doStep(t, sample / 2)
        fmi3.setFloat64([vr3[n] for n in inputs], measured(t + sample / 2))  # ignored until the next tick
        fmi3.doStep(t + sample / 2, sample / 2)
        assert fmi3.getFloat64([vr3[n] for n in outputs]) == held
        fmi2.setReal([vr2[n] for n in inputs], measured(t))
        fmi2.doStep(t, sample)
        assert np.array(held).tobytes() == np.array(fmi2.getReal([vr2[n] for n in outputs])).tobytes(), k
        stepped.setFloat64([stepped.vr[n] for n in inputs], measured(t))
        stepped.doStep(t, sample)
        assert np.array(held).tobytes() == np.array(stepped.getFloat64([stepped.vr[n] for n in outputs])).tobytes(), k
    assert stepped.recorder.messages == []
    for slave in (fmi3, stepped, fmi2):
        slave.terminate()
        slave.freeInstance()


# ---------------------------------------------------------------------------- what the builder refuses
def test_a_clock_without_an_fmi2_choice_is_refused_for_fmi2(tmp_path, capsys):
    path = write_ticker(tmp_path)
    message = (f"{path}: Ticker.beat (Clock 'beat') cannot be expressed in FMI 2.0, which has no clocks; build with "
               "fmi_version=3 (--fmi-version 3), or declare the clock with fmi2='step' to let every fmi2DoStep be a "
               "sample")
    with pytest.raises(BuildError) as caught:
        build_fmu(path, tmp_path)
    assert str(caught.value) == message
    assert pyfmu_build_main([str(path), "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip() == f"pyfmu-build: error: {message}"
    assert build_fmu(path, tmp_path, fmi_version=3).is_file()


def test_fmi2_step_leaves_the_clock_out_and_samples_every_step(tmp_path):
    build_dir = tmp_path
    fmu = build_fmu(SLAVES / "sampler.py", build_dir)
    description = read_model_description(str(fmu))
    assert "tick" not in {v.name for v in description.modelVariables}
    directory = unzip(fmu, build_dir / "u")
    slave = FMU2Slave(guid=description.guid, unzipDirectory=str(directory), modelIdentifier="Sampler",
                      instanceName="s2")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    vr = {v.name: v.valueReference for v in description.modelVariables}
    slave.setReal([vr["u"]], [1.0])
    slave.doStep(0.0, 0.25)
    assert slave.getReal([vr["y"]]) == [2.25] and slave.getInteger([vr["ticks"]]) == [1]
    slave.terminate()
    slave.freeInstance()


def test_fmi3_step_leaves_the_clock_out_for_a_host_without_event_mode(tmp_path, capsys):
    assert pyfmu_build_main([str(SLAVES / "sampler.py"), "--out", str(tmp_path), "--fmi-version", "3",
                             "--clocks", "step"]) == 0
    fmu = Path(capsys.readouterr().out.strip())
    assert validate_fmu(str(fmu)) == []
    by_name = {v.name: v for v in read_model_description(str(fmu)).modelVariables}
    assert "tick" not in by_name and by_name["time"].valueReference == 4  # where the clocked build has it
    assert not by_name["y"].clocks and by_name["y"].variability == "continuous"
    slave = open_slave3(unzip(fmu, tmp_path / "u"), "s3", event_mode=False)
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    slave.setFloat64([slave.vr["u"]], [1.0])
    slave.doStep(0.0, 0.25)  # one sample of the host's step, as in FMI 2.0 (y = 2 u + the step size)
    assert slave.getFloat64([slave.vr["y"]]) == [2.25] and slave.getInt32([slave.vr["ticks"]]) == [1]
    slave.doStep(0.25, 0.5)
    assert slave.getFloat64([slave.vr["y"]]) == [2.5] and slave.getInt32([slave.vr["ticks"]]) == [2]
    assert slave.recorder.messages == []  # no missed tick: the runtime reports no clock to the wrapper
    slave.terminate()
    slave.freeInstance()


def test_the_clocks_option_is_checked(tmp_path, capsys):
    path = write_ticker(tmp_path)
    with pytest.raises(BuildError, match=r"clocks must be one of \('clock', 'step'\) \(or None: the FMI version's "
                                         r"default\), not 'ticks'$"):
        build_fmu(path, tmp_path, fmi_version=3, clocks="ticks")
    with pytest.raises(BuildError, match=r"clocks='clock' \(--clocks clock\) needs fmi_version=3 "
                                         r"\(--fmi-version 3\): FMI 2.0 has no clocks"):
        build_fmu(path, tmp_path, clocks="clock")
    message = (f"{path}: Ticker.beat (Clock 'beat') cannot be left out (clocks='step'): it is not declared with "
               "fmi2='step', the slave's statement that every doStep may be a sample; build with the clock "
               "(clocks='clock', the default), or declare it with fmi2='step'")
    with pytest.raises(BuildError) as caught:
        build_fmu(path, tmp_path, fmi_version=3, clocks="step")
    assert str(caught.value) == message
    assert pyfmu_build_main([str(path), "--out", str(tmp_path), "--fmi-version", "3", "--clocks", "step"]) == 2
    assert capsys.readouterr().err.strip() == f"pyfmu-build: error: {message}"
    with pytest.raises(SystemExit) as refused_option:
        pyfmu_build_main([str(path), "--out", str(tmp_path), "--clocks", "ticks"])
    assert refused_option.value.code == 2
    assert "--clocks: invalid choice: 'ticks'" in capsys.readouterr().err
    assert not list(tmp_path.glob("*.fmu"))


def test_states_and_a_clock_are_refused_for_fmi3_unless_the_clock_is_steps(tmp_path):
    path = write_slave(tmp_path, '''
        class Decay(Slave):
            x = Real(1.0, causality="output", initial="exact")
            der_x = Real(causality="local", name="der(x)")
            tick = Clock(0.1, clocks=(), fmi2="step")
            state_derivatives = {"x": "der_x"}
            output_dependencies = {"x": ()}

            def setup(self, start_time):
                self.derivatives(start_time)

            def derivatives(self, time):
                self.der_x = -self.x

            def step(self, time, step_size):
                self.x *= math.exp(-step_size)
                self.derivatives(time + step_size)
        ''', name="decay")
    path.write_text("import math\n" + path.read_text())  # for step
    with pytest.raises(BuildError, match=r"Decay declares continuous states \(state_derivatives\) and the clock "
                                         r"'tick'.*or build with clocks='step' or fmi_version=2$"):
        build_fmu(path, tmp_path, fmi_version=3)
    fmu = build_fmu(path, tmp_path, fmi_version=3, clocks="step")
    assert validate_fmu(str(fmu)) == []
    description = read_model_description(str(fmu))
    assert description.modelExchange is not None and "tick" not in {v.name for v in description.modelVariables}


@pytest.mark.parametrize("declaration, message", [
    ("Clock(0.0)", r"Bad.beat \(Clock 'beat'\): interval must be a positive finite number of seconds or a method "
                   r"name, not 0.0"),
    ("Clock(float('nan'))", "interval must be a positive finite number"),
    ("Clock('nowhere')", r"interval 'nowhere' names no method of Bad"),
    ("Clock(1.0, causality='output')", r"causality must be 'input' \(the host ticks the clock\), not 'output'"),
    ("Clock(1.0, clocks=('u',))", r"clocks: 'u' must be a Real, Integer, Enumeration or Boolean output attribute "
                                  r"\(causality 'input'\)"),
    ("Clock(1.0, clocks=('label',))", r"clocks: 'label' must be .* \(a String\)"),
    ("Clock(1.0, clocks=('nothing',))", r"clocks: 'nothing' .* \(not a declared variable\)"),
    ("Clock(1.0, clocks='y')", "clocks must be a tuple of output attribute names, not 'y'"),
    ("Clock(1.0, fmi2='drop')", r"fmi2 must be one of \(None, 'step'\), not 'drop'"),
])
def test_bad_clock_declarations_name_the_clock(declaration, message):
    namespace = {"Clock": Clock, "Real": Real, "Slave": Slave, "String": String}
    source = ("class Bad(Slave):\n    u = Real(0.0, causality='input')\n    y = Real(causality='output')\n"
              "    label = String('x', causality='output', initial='exact')\n"
              f"    beat = {declaration}\n")
    with pytest.raises(ValueError, match=message):
        exec(compile(source, "<bad slave>", "exec"), namespace)  # the class statement runs the checks


def test_two_clocks_are_refused():
    with pytest.raises(ValueError, match=r"Two: declares the clocks \['a', 'b'\]; pyfmu_build provides one input "
                                         "clock per slave"):
        type("Two", (Slave,), {"y": Real(causality="output"), "a": Clock(1.0), "b": Clock(2.0)})


def test_an_interval_method_is_evaluated_at_the_end_of_initialisation(tmp_path):
    path = write_slave(tmp_path, '''
        class Periodic(Slave):
            period = Real(0.02, causality="parameter")
            y = Real(causality="output")
            beat = Clock("period_of", clocks=("y",))

            def period_of(self):
                return self.period

            def step(self, time, step_size):
                self.y = step_size
        ''', name="periodic")
    directory = unzip(build_fmu(path, tmp_path, fmi_version=3), tmp_path / "u")
    slave = open_slave3(directory, event_mode=True)
    clock = slave.vr["beat"]
    assert interval(slave, clock) == (0.0, 0)  # fmi3IntervalNotYetKnown before initialisation ends
    slave.setFloat64([slave.vr["period"]], [0.05])
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    assert interval(slave, clock) == (0.05, CHANGED)
    tick(slave, clock, first=True)
    assert slave.getFloat64([slave.vr["y"]]) == [0.05]
    slave.terminate()
    slave.freeInstance()
    bad = open_slave3(directory, "bad", event_mode=True)
    bad.setFloat64([bad.vr["period"]], [-1.0])
    bad.enterInitializationMode(startTime=0.0)
    assert refused(bad, "exitInitializationMode") == (
        "fmi3ExitInitializationMode: the interval of the clock 'beat' (Periodic.period_of()) is -1.0, not a positive "
        "finite number of seconds")
    bad.freeInstance()
