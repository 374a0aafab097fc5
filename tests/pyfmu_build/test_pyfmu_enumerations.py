"""Enumeration variables: the declared types in the modelDescription, get/set as Integers with the item's
value, the slave reading item names, refused values; and the InitialUnknowns' dependencies."""

from __future__ import annotations

import textwrap
import zipfile

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from pyfmu_test_support import SLAVE_FILES, open_slave

from pyfmu_build import build_fmu
from pyfmu_build.builder import BuildError, load_slave_class


@pytest.fixture
def modes(unzipped):
    slave = open_slave(unzipped["Modes"])
    yield slave
    slave.freeInstance()


def _initialise(slave):
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()


def test_the_model_description_declares_each_type_once_and_the_variables_by_it(fmus):
    with zipfile.ZipFile(fmus["Modes"]) as archive:
        xml = archive.read("modelDescription.xml").decode()
    assert xml.count('<SimpleType name="Mode">') == 1 and xml.count('<SimpleType name="Shape">') == 1
    assert '<Item name="slow" value="1"/>' in xml and '<Item name="off" value="3"/>' in xml
    assert '<Enumeration declaredType="Mode" start="2"/>' in xml  # mode: "fast"
    assert '<Enumeration declaredType="Mode" start="3"/>' in xml  # fallback: 3, given by value
    # FMI 2.0's order: CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories
    assert xml.index("</CoSimulation>") < xml.index("<TypeDefinitions>") < xml.index("<LogCategories>")
    model = read_model_description(str(fmus["Modes"]))
    by_name = {v.name: v for v in model.modelVariables}
    for name, type_name, items, start in (("mode", "Mode", ["slow", "fast", "off"], "2"),
                                          ("fallback", "Mode", ["slow", "fast", "off"], "3"),
                                          ("shape", "Shape", ["square", "round"], "1"),
                                          ("echoed", "Shape", ["square", "round"], None)):
        variable = by_name[name]
        assert variable.type == "Enumeration" and variable.declaredType.name == type_name, name
        assert [(i.name, i.value) for i in variable.declaredType.items] == [
            (item, str(value)) for value, item in enumerate(items, start=1)], name
        assert variable.start == start, name
    assert by_name["mode"].variability == "fixed" and by_name["shape"].variability == "discrete"
    # value references: Enumerations are numbered with the Integers, after the Reals
    assert [by_name[n].valueReference for n in ("u", "y", "mode", "fallback", "shape", "echoed", "spoil", "picked")] \
        == list(range(8))


def test_the_host_sets_the_items_value_and_the_slave_reads_its_name(modes):
    vr = modes.vr
    modes.setInteger([vr["mode"], vr["shape"]], [1, 2])
    modes.setupExperiment(startTime=0.0)
    modes.enterInitializationMode()
    assert modes.getInteger([vr["mode"], vr["fallback"], vr["shape"], vr["echoed"]]) == [1, 3, 2, 2]
    assert modes.getString([vr["picked"]]) == [b"slow/off/round"] and modes.getReal([vr["y"]]) == [0.5]
    modes.exitInitializationMode()
    modes.setInteger([vr["shape"]], [1])
    modes.doStep(0.0, 0.1)
    assert modes.getInteger([vr["echoed"]]) == [1] and modes.getString([vr["picked"]]) == [b"slow/off/square"]


@pytest.mark.parametrize("values", [[0, 1], [1, 4], [1, -7]])
def test_a_value_that_is_no_item_is_refused_and_nothing_is_set(modes, values):
    vr = modes.vr
    with pytest.raises(FMICallException):
        modes.setInteger([vr["shape"], vr["mode"]], values)
    bad_name, bad = ("shape", values[0]) if values[0] != 1 else ("mode", values[1])
    type_text = ("Shape (1 = square, 2 = round)" if bad_name == "shape"
                 else "Mode (1 = slow, 2 = fast, 3 = off)")
    assert (f"fmi2SetInteger: {bad} is not a value of the Enumeration {type_text}, the type of '{bad_name}' "
            f"(value reference {vr[bad_name]}); nothing was set") in modes.recorder.text()
    _initialise(modes)  # the start values stand, both of them
    assert modes.getInteger([vr["shape"], vr["mode"]]) == [1, 2]


def test_a_slave_assigning_a_name_its_type_lacks_is_an_error_naming_the_variable(modes):
    _initialise(modes)
    modes.setBoolean([modes.vr["spoil"]], [True])
    with pytest.raises(FMICallException):
        modes.doStep(0.0, 0.1)
    assert ("the slave's variable 'echoed' holds 'triangle', not an item name of the Enumeration "
            "Shape (1 = square, 2 = round)") in modes.recorder.text()


def test_an_enumeration_survives_the_fmu_state_and_its_serialization(modes):
    vr = modes.vr
    _initialise(modes)
    modes.setInteger([vr["shape"]], [2])
    modes.doStep(0.0, 0.1)
    saved = modes.serializeFMUstate(modes.getFMUstate())
    modes.setInteger([vr["shape"]], [1])
    modes.doStep(0.1, 0.1)
    assert modes.getInteger([vr["echoed"]]) == [1]
    modes.setFMUstate(modes.deSerializeFMUstate(saved))
    assert modes.getInteger([vr["echoed"], vr["shape"]]) == [2, 2]
    modes.doStep(0.1, 0.1)
    assert modes.getString([vr["picked"]]) == [b"fast/off/round"]


def test_outside_an_fmu_the_slave_holds_names_and_takes_a_host_value_by_name_or_value():
    slave = load_slave_class(SLAVE_FILES["Modes"])()
    assert (slave.mode, slave.fallback, slave.shape, slave.echoed) == ("fast", "off", "square", "square")
    slave.apply_host_values(mode=1, shape="round")
    assert (slave.mode, slave.shape) == ("slow", "round") and slave.set_by_host() == {"mode", "shape"}
    with pytest.raises(ValueError, match=r"Modes.mode: 4 is not an item of the Enumeration Mode "
                                         r"\(1 = slow, 2 = fast, 3 = off\)"):
        slave.apply_host_values(mode=4)
    with pytest.raises(ValueError, match="'fastest' is not an item"):
        slave.apply_host_values(mode="fastest")
    slave.setup(0.0)
    assert slave.y == 0.5 and slave.echoed == "round"


def test_initial_dependencies_list_the_declared_inputs_and_every_exact_variable(fmus):
    model = read_model_description(str(fmus["Modes"]))
    unknowns = {u.variable.name: [v.name for v in u.dependencies] for u in model.initialUnknowns}
    exact = ["mode", "fallback", "picked"]
    assert unknowns == {"y": ["u", *exact], "echoed": [*exact[:2], "shape", "picked"]}
    assert all(u.dependenciesKind == ["dependent"] * len(u.dependencies) for u in model.initialUnknowns)


def _slave(tmp_path, body: str):
    path = tmp_path / "enum_slave.py"
    path.write_text(textwrap.dedent(body))
    return path


def test_initial_dependencies_default_to_the_output_dependencies_or_to_everything(tmp_path):
    fmu = build_fmu(_slave(tmp_path, """
        from pyfmu_build import Slave, Real
        class Probe(Slave):
            gain = Real(2.0, causality="parameter")
            a = Real(causality="input")
            b = Real(causality="input")
            declared = Real(causality="output")
            inherited = Real(causality="output")
            unknown = Real(causality="output")
            derived = Real(causality="calculatedParameter")
            output_dependencies = {"declared": (), "inherited": ("b",)}
            initial_dependencies = {"declared": ("a",), "derived": ()}
            def setup(self, start_time):
                self.declared = self.inherited = self.unknown = self.a
                self.derived = 2 * self.gain
            def step(self, time, step_size):
                pass
        """), tmp_path / "out")
    with zipfile.ZipFile(fmu) as archive:
        xml = archive.read("modelDescription.xml").decode()
    # indices: gain 1, a 2, b 3, declared 4, inherited 5, unknown 6, derived 7
    assert '<Unknown index="4" dependencies="1 2" dependenciesKind="dependent dependent"/>' in xml
    assert '<Unknown index="5" dependencies="1 3" dependenciesKind="dependent dependent"/>' in xml
    assert '<Unknown index="6"/>' in xml.split("<InitialUnknowns>")[1]
    assert '<Unknown index="7" dependencies="1" dependenciesKind="dependent"/>' in xml


@pytest.mark.parametrize("declaration, message", [
    ('m = Enumeration(items=(), declared_type="M", causality="parameter")', "needs at least one item"),
    ('m = Enumeration(items=("a", "a"), declared_type="M", causality="parameter")', "item 'a' is listed twice"),
    ('m = Enumeration(items=("a", " b"), declared_type="M", causality="parameter")', "item ' b' must be"),
    ('m = Enumeration("c", items=("a", "b"), declared_type="M", causality="parameter")',
     r"start: 'c' is not an item of the Enumeration M \(1 = a, 2 = b\)"),
    ('m = Enumeration(3, items=("a", "b"), declared_type="M", causality="parameter")', "start: 3 is not an item"),
    ('m = Enumeration(items=("a",), declared_type="no type", causality="parameter")', "declared_type 'no type'"),
    ('m = Enumeration(items=("a",), declared_type="M", causality="input", variability="continuous")',
     "only Real variables can be continuous"),
    (('m = Enumeration(items=("a", "b"), declared_type="M", causality="parameter")\n'
      '    n = Enumeration(items=("a", "c"), declared_type="M", causality="parameter")'),
     r"the Enumeration type 'M' has the items \['a', 'b'\] \(as declared by m\), not \['a', 'c'\]"),
    ('m = Enumeration(items=("a",), declared_type="y", causality="parameter")',
     "the Enumeration type name 'y' is the name of a variable"),
    ('initial_dependencies = {"m": ()}\n    m = Enumeration(items=("a",), declared_type="M", causality="parameter")',
     r"initial_dependencies: key 'm' must be an initial unknown"),
    (('initial_dependencies = {"y": ("m",)}\n'
      '    m = Enumeration(items=("a",), declared_type="M", causality="parameter")'),
     (r"initial_dependencies\['y'\]: 'm' must be an input attribute \(causality 'parameter'\); the parameters are "
      "listed by the builder")),
])
def test_bad_enumerations_and_initial_dependencies_are_refused_when_the_class_is_defined(tmp_path, declaration,
                                                                                         message):
    body = ("from pyfmu_build import Slave, Real, Enumeration\n"
            "class A(Slave):\n"
            f"    {declaration}\n"
            "    y = Real(causality=\"output\")\n"
            "    def step(self, time, step_size):\n"
            "        pass\n")
    with pytest.raises(BuildError, match=message):
        build_fmu(_slave(tmp_path, body), tmp_path / "out")
