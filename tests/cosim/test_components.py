"""Component, the one FMPy host: a single .fmu file, parameters from text, and the one logger path that the
co-simulation and ``quav-ftc fmu-test``'s runner share."""

from __future__ import annotations

import ctypes
import math
import re
from pathlib import Path

import pytest
from fmpy.fmi2 import defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.logging import addLoggerProxy

from quav_ftc.cosim.components import Component, settable_variable
from quav_ftc.cosim.regression import FmuRunError, check_fmu, read_trace, write_trace
from quav_ftc.cosim.system import Parameter, ParameterBinding
from quav_ftc.cosim.values import parse_value, typed_text

TRACES = Path(__file__).resolve().parents[1] / "fmus" / "data"
FMI2_ERROR = 3


def _initialise(component: Component) -> None:
    component.fmu.setupExperiment(startTime=0.0)
    component.fmu.enterInitializationMode()
    component.fmu.exitInitializationMode()


def _refused_step(component: Component, name: str, value: float) -> None:
    """Set the input ``name`` to ``value`` through the raw calls and step: the FMU refuses and logs why."""
    vrs = component.real_references([name], "input", "test")
    status = component.set_real(component.handle, vrs, ctypes.c_size_t(1), (ctypes.c_double * 1)(value))
    component.check(status, "fmi2SetReal")
    assert component.do_step(component.handle, ctypes.c_double(0.0), ctypes.c_double(1e-3), 1) == FMI2_ERROR


def _logged(component: Component) -> str:
    return "\n".join(text for _, text in component.log)


def _install_foreign_logger(messages: list) -> fmi2CallbackFunctions:
    """Give FMPy's process-wide logger proxy another Python logger, as any other FMPy user in the process may."""
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, instance, status, category, text: messages.append(text))
    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    addLoggerProxy(ctypes.byref(callbacks))
    return callbacks  # the caller keeps it alive while the proxy may call it


def test_cosimulation_components_and_an_fmu_test_run_each_keep_their_own_messages(quadrotor_fmus, tmp_path):
    plant_fmu = quadrotor_fmus["QuadrotorPlant"]
    inputs = read_trace(TRACES / "plant_paper_inputs.csv")
    inputs.columns["rho_Z"][3] = 1.25
    bad_inputs = write_trace(tmp_path / "inputs.csv", inputs.time, inputs.columns)
    # fmu-test names its instance after the file, QuadrotorPlant: a co-simulation component of the same
    # name must still keep its own messages (the router tells instances apart by their environment)
    plant = Component("QuadrotorPlant", plant_fmu, logging_on=False)
    controller = Component("Controller", quadrotor_fmus["FaultTolerantController"], logging_on=False)
    foreign = []
    try:
        _initialise(plant)
        _initialise(controller)
        _refused_step(plant, "rho_theta", 1.5)
        kept_alive = _install_foreign_logger(foreign)
        # the runner's instantiation makes the router the proxy's logger again
        with pytest.raises(FmuRunError) as failure:
            check_fmu(plant_fmu, bad_inputs, TRACES / "plant_paper_reference.csv")
        _refused_step(controller, "psi_ref_dot", math.nan)
    finally:
        plant.free()
        controller.free()
    del kept_alive
    assert "failed during the step from t=0.003" in str(failure.value)
    assert "rho_Z = 1.25" in str(failure.value) and "rho_theta" not in str(failure.value)
    assert "input rho_theta = 1.5 at t=0.0 is outside [0, 1]" in _logged(plant)
    assert "rho_Z" not in _logged(plant) and "psi_ref_dot" not in _logged(plant)
    assert "input psi_ref_dot = nan at t=0.0 is not finite" in _logged(controller)
    assert "rho_" not in _logged(controller)
    assert foreign == []


def test_a_single_fmu_file_is_extracted_and_its_directory_removed_when_freed(quadrotor_fmus):
    component = Component("Plant", quadrotor_fmus["QuadrotorPlant"])
    directory = Path(component.fmu.unzipDirectory)
    assert (directory / "modelDescription.xml").is_file()
    component.free()
    component.free()  # a second free does nothing (freeing the instance twice would crash)
    assert not directory.exists()


def test_a_missing_or_unreadable_fmu_is_one_message_naming_the_file(tmp_path):
    with pytest.raises(ValueError, match=r"missing\.fmu: FMU not found"):
        Component("X", tmp_path / "missing.fmu")
    fake = tmp_path / "fake.fmu"
    fake.write_text("time,x\n0,1\n")
    with pytest.raises(ValueError, match=r"fake\.fmu: not a readable FMU"):
        Component("X", fake)


def test_parameters_from_text_are_read_as_their_variables_type_with_the_ssp_checks(quadrotor_fmus):
    component = Component("Plant", quadrotor_fmus["QuadrotorPlant"], logging_on=False)
    try:
        component.apply_text({"M": "2.5", "coupling": "rigid_body"}, "cli")
        assert component.applied == {"M": "2.5", "coupling": "rigid_body"}
        assert component.effective_value("M") == 2.5
        # an Enumeration by its item's name, set as the item's value; read back by value or by name
        assert component.effective_value("coupling") == 2
        assert component.effective_value("coupling", item_names=True) == "rigid_body"
        for values, message in [
            ({"M": "heavy"}, "cli: parameter 'M': 'heavy' is not a valid Real"),
            ({"J9": "1"}, "cli: parameter 'J9': Plant has no variable of that name"),
            ({"X": "1"}, "cli: parameter 'X': Plant.X is a continuous output, not a settable parameter"),
        ]:
            with pytest.raises(ValueError, match=re.escape(message)):
                component.apply_text(values, "cli")
        with pytest.raises(ValueError, match=re.escape("x.csv: line 1: Plant.U1 is an input, not an output")):
            component.real_references(["U1"], "output", "x.csv: line 1")
    finally:
        component.free()


def test_an_enumeration_takes_an_integer_or_an_item_name_and_refuses_anything_else(quadrotor_fmus):
    component = Component("Controller", quadrotor_fmus["FaultTolerantController"], logging_on=False)
    try:
        variables = component.variables
        assert variables["controller"].type == "Enumeration"
        # the start value, by value and by name
        assert component.effective_value("controller") == 3
        assert component.effective_value("controller", item_names=True) == "cc2"
        for parameter in (Parameter("controller", "Integer", "1"), Parameter("controller", "String", "adrc")):
            assert settable_variable(variables, "Controller", parameter, "set") is variables["controller"]
        for parameter, message in [
            (Parameter("controller", "Integer", "4"), "set: '4' is not an item of the Enumeration Controller: choose "
                                                      "one of adrc (1), cc1 (2), cc2 (3), by name or value"),
            (Parameter("controller", "String", "pid"), "set: 'pid' is not an item of the Enumeration Controller"),
            (Parameter("controller", "Real", "1.0"), "set: given as Real, but Controller.controller is an Enumeration "
                                                     "(Controller): give an Integer, the item's value, or the item's "
                                                     "name"),
            (Parameter("closure", "Boolean", "true"), "given as Boolean, but Controller.closure is an Enumeration"),
        ]:
            with pytest.raises(ValueError, match=re.escape(message)):
                settable_variable(variables, "Controller", parameter, "set")
        # an old parameter set's ssv:String and an ssv:Integer both reach the FMU as fmi2SetInteger
        component.apply(ParameterBinding("old.ssv", (Parameter("controller", "String", "cc1"),
                                                     Parameter("preset", "Integer", "7"))))
        assert component.effective_value("controller") == 2
        assert component.effective_value("preset", item_names=True) == "rigid_body"
        component.apply_text({"closure": "input_gain", "feedback_discretisation": 1}, "cli")
        assert [component.effective_value(n) for n in ("closure", "feedback_discretisation")] == [1, 1]
        _initialise(component)
        assert component.fmu.getInteger([variables[n].valueReference for n in ("controller", "preset", "closure")]) \
            == [2, 7, 1]
    finally:
        component.free()


def test_typed_values_of_enumerations():
    items = {"adrc": 1, "cc1": 2, "cc2": 3}
    assert [parse_value("Enumeration", text, items) for text in ("cc1", " cc2 ", "1", 3)] == [2, 3, 1, 3]
    assert parse_value("Enumeration", "7") == 7  # without the items any integer passes
    for bad in ("cc3", "0", True, 2.0):
        with pytest.raises(ValueError, match="is not an item of the Enumeration Controller: choose one of"):
            parse_value("Enumeration", bad, items, "Controller")
    assert typed_text(3) == ("Integer", "3")  # an item's value is an ssv:Integer
