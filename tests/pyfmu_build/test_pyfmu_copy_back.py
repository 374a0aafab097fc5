"""What the wrapper copies back from the slave: after a step only what a step may change, else all."""

from __future__ import annotations

import textwrap
import zipfile

import pytest
from pyfmu_test_support import open_slave

from pyfmu_build import build_fmu
from pyfmu_build.builder import load_slave_class
from pyfmu_build.runtime import Instance

# A slave whose step writes every kind of variable: a calculated parameter following a tunable
# one, locals of three types, and (against FMI) a parameter and an input.
SLAVE = '''
from pyfmu_build import Boolean, Integer, Real, Slave


class Writer(Slave):
    """Step writes outputs, locals, a calculated parameter, and also a parameter and an input."""

    gain = Real(1.0, causality="parameter", variability="tunable")
    offset = Real(0.5, causality="parameter")
    doubled_gain = Real(causality="calculatedParameter", variability="tunable")
    u = Real(0.0, causality="input")
    y = Real(causality="output")
    total = Real(causality="local")
    count = Integer(causality="local", start=0, initial="exact", variability="discrete")
    odd = Boolean(causality="local", start=False, initial="exact", variability="discrete")

    def setup(self, start_time):
        self.doubled_gain = 2.0 * self.gain
        self.y = self.offset
        self.total = 0.0
        self.offset = self.offset + 1.0  # a parameter changed in setup: visible (all values are read)

    def step(self, time, step_size):
        self.doubled_gain = 2.0 * self.gain
        self.y = self.doubled_gain * self.u
        self.total += self.u
        self.count += 1
        self.odd = self.count % 2 == 1
        self.offset = -1.0  # FMI forbids this while stepping; the host keeps its value
        self.u = -2.0       # an input belongs to the host while stepping
'''


@pytest.fixture(scope="module")
def writer(tmp_path_factory):
    root = tmp_path_factory.mktemp("writer")
    (root / "writer.py").write_text(textwrap.dedent(SLAVE))
    fmu = build_fmu(root / "writer.py", root / "out")
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(root / "unzipped")
    return root / "writer.py", root / "unzipped"


def _stepping(unzipped, u: float):
    """The Writer FMU in FMPy, initialised with input u, and its name -> value reference map."""
    slave = open_slave(unzipped)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal([slave.vr["u"]], [u])
    slave.exitInitializationMode()
    return slave, slave.vr


def test_step_written_table_marks_outputs_locals_and_calculated_parameters(writer):
    slave_class = load_slave_class(writer[0])
    instance = Instance(slave_class, str(writer[1] / "resources"), "table", "{guid}")
    written = dict(zip(instance.keys, instance.step_written))
    assert written == {"gain": 0, "offset": 0, "doubled_gain": 1, "u": 0, "y": 1, "total": 1,
                       "count": 1, "odd": 1}


def test_after_a_step_the_host_sees_what_a_step_may_change_and_keeps_its_own_values(writer):
    slave, vr = _stepping(writer[1], u=3.0)
    # after setup every value is read back, the parameter setup changed included
    assert slave.getReal([vr["offset"], vr["doubled_gain"], vr["y"]]) == [1.5, 2.0, 0.5]
    slave.doStep(0.0, 0.1)
    assert slave.getReal([vr["y"], vr["total"], vr["doubled_gain"]]) == [6.0, 3.0, 2.0]
    assert slave.getInteger([vr["count"]]) == [1] and slave.getBoolean([vr["odd"]]) == [True]
    # the step's writes to a parameter and an input are not copied back: the host's values stand
    assert slave.getReal([vr["offset"], vr["u"]]) == [1.5, 3.0]
    slave.setReal([vr["gain"], vr["u"]], [4.0, 1.0])  # a tunable parameter and an input
    slave.doStep(0.1, 0.1)
    assert slave.getReal([vr["doubled_gain"], vr["y"], vr["total"], vr["gain"], vr["u"]]) == [8.0, 8.0, 4.0, 4.0, 1.0]
    assert slave.getInteger([vr["count"]]) == [2] and slave.getBoolean([vr["odd"]]) == [False]
    assert slave.recorder.messages == []
    # fmi2Terminate reads everything back and names the variables the step should not have assigned
    slave.terminate()
    warnings = [text for status, category, text in slave.recorder.messages if category == "logStatusWarning"]
    assert len(warnings) == 2 and all(text.startswith("fmi2Terminate: the slave assigned") for text in warnings)
    assert "'offset' (value reference 1)" in warnings[0] and "'u' (value reference 3)" in warnings[1]
    assert slave.getReal([vr["offset"], vr["u"]]) == [-1.0, -2.0]  # now the host sees the slave's values
    slave.freeInstance()


def test_state_restore_brings_back_every_value_including_parameters(writer):
    slave, vr = _stepping(writer[1], u=1.0)
    slave.doStep(0.0, 0.1)
    state = slave.getFMUstate()
    # the state holds the slave's values, so from here the host sees them (with a warning)
    assert [text.split(":")[0] for _, _, text in slave.recorder.messages] == ["fmi2GetFMUstate"] * 2
    before = slave.getReal(list(range(6)))
    assert before == [1.0, -1.0, 2.0, -2.0, 2.0, 1.0]
    slave.setReal([vr["gain"], vr["u"]], [10.0, 5.0])
    slave.doStep(0.1, 0.1)
    assert slave.getReal(list(range(6))) != before
    slave.setFMUstate(state)
    assert slave.getReal(list(range(6))) == before
    assert slave.getInteger([vr["count"]]) == [1]
    slave.freeFMUstate(state)
    slave.terminate()
    slave.freeInstance()
