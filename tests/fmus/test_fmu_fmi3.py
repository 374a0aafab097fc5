"""The three quadrotor FMUs as FMI 3.0 co-simulation FMUs, alone in FMPy's FMU3Slave (no master of ours).

The Controller has a periodic input clock at its preset's sample time; ticked by hand (event mode,
``fmi3SetClock``, ``fmi3UpdateDiscreteStates``, step mode) on the inputs an FMI 2.0 closed-loop run
gave its FMI 2.0 build, it returns that run's outputs bit for bit, and ``fmi3DoStep`` between
ticks leaves them unchanged.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3IntervalQualifier, fmi3ValueReference
from fmpy.validation import validate_fmu

from quav_ftc.cosim.master import CoSimulation
from quav_ftc.fmus.build import CONTROLLER_FMU, FMU_SLAVES

STEPS, STEP = 60, 1e-3


@pytest.mark.parametrize("name", list(FMU_SLAVES))
def test_fmi3_fmu_validates(fmi3_fmus, name):
    assert validate_fmu(str(fmi3_fmus[name])) == []
    model = read_model_description(str(fmi3_fmus[name]), validate=False)
    assert model.fmiVersion == "3.0"
    clocks = [v.name for v in model.modelVariables if v.type == "Clock"]
    assert clocks == (["sample_clock"] if name == CONTROLLER_FMU else [])


def test_controller_ticked_by_hand_returns_the_fmi2_runs_samples(fmi3_fmus, quadrotor_ssp, tmp_path):
    with CoSimulation(quadrotor_ssp) as cosim:  # defaults: table1, cc2, constant fault
        run = cosim.run(stop_time=STEPS * STEP, step_size=STEP)
        inputs = [d for d in cosim.system.components if d.name == "Controller"][0].inputs
        drivers = {(c.end_element, c.end_connector): f"{c.start_element}.{c.start_connector}"
                   for c in cosim.system.connections}
    outputs = [n[len("Controller."):] for n in run.names if n.startswith("Controller.")]
    model = read_model_description(str(fmi3_fmus[CONTROLLER_FMU]), validate=False)
    vr = {v.name: v.valueReference for v in model.modelVariables}
    fmu = FMU3Slave(guid=model.guid, unzipDirectory=extract(str(fmi3_fmus[CONTROLLER_FMU]), str(tmp_path / "c")),
                    modelIdentifier=model.coSimulation.modelIdentifier, instanceName="Controller")
    fmu.instantiate(eventModeUsed=True)
    try:
        fmu.enterInitializationMode(startTime=0.0)
        in_vrs = [vr[n] for n in inputs]
        fmu.setFloat64(in_vrs, [run.column(drivers[("Controller", n)])[0] for n in inputs])
        fmu.exitInitializationMode()  # now in event mode: the first tick is at the start time
        interval, qualifier = (ctypes.c_double * 1)(), (fmi3IntervalQualifier * 1)()
        fmu.getIntervalDecimal((fmi3ValueReference * 1)(vr["sample_clock"]), interval, qualifier)
        assert interval[0] == STEP and qualifier[0] != 0
        out_vrs = [vr[n] for n in outputs]
        expected = run.values[:, [run.names.index(f"Controller.{n}") for n in outputs]]
        for k in range(STEPS):
            if k:
                fmu.enterEventMode()
            fmu.setFloat64(in_vrs, [run.column(drivers[("Controller", n)])[k] for n in inputs])
            fmu.setClock([vr["sample_clock"]], [fmi3Boolean(True)])
            assert fmu.updateDiscreteStates()[0] is False  # no further event iteration needed
            fmu.enterStepMode()
            sampled = np.array(fmu.getFloat64(out_vrs))
            np.testing.assert_array_equal(sampled, expected[k], err_msg=f"row {k}")
            fmu.doStep(k * STEP, STEP)
            np.testing.assert_array_equal(np.array(fmu.getFloat64(out_vrs)), sampled)  # held until the next tick
        fmu.terminate()
    finally:
        fmu.freeInstance()
