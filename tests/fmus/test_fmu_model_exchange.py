"""The plant as a Model Exchange FMU: its 12 states and their derivatives from the core's equations, integrated by
FMPy (CVode) and fmusim against the core's solve_ivp ground truth (quav_ftc.core.simulator.simulate_continuous_plant),
as FMI 2.0 and FMI 3.0 Model Exchange FMUs.

Tolerances and errors (docs/fmus.md, "Model Exchange"): FMPy's CVode at relative tolerance 1e-10 (absolute 1e-10,
FMPy's rtol x nominal), the inputs of a closed-loop run held over each 1 ms sample (1000 input events in 1 s), stays
within 2e-6 of the ground truth in every state (measured 4.7e-7 with the paper coupling, FMI 2.0 and 3.0 alike,
2.6e-7 with the rigid-body one); fmusim's CVode at 1e-8 with constant inputs over 1 s stays within 2e-6 (measured
2.0e-7).
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import subprocess

import fmpy
import numpy as np
import pytest
from fmi_tools import run_tool
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from quav_ftc.core.plant import Plant
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.simulator import simulate, simulate_continuous_plant
from quav_ftc.core.vocabulary import CONTROL_NAMES, STATE_NAMES
from quav_ftc.fmus.interface import DISTURBANCE_NAMES, EFFECTIVENESS_NAMES

INPUT_NAMES = (*CONTROL_NAMES, *EFFECTIVENESS_NAMES, *DISTURBANCE_NAMES)
COUPLING_VALUE = {"paper": 1, "rigid_body": 2}
#: FMPy's CVode relative tolerance for the closed-loop comparison, and the bound on the states' error.
RTOL, BOUND = 1e-10, 2e-6


def _open_model(directory):
    """An instantiated FMU2Model with FMPy's default logger (it prints each message: read them with capsys)."""
    description = read_model_description(str(directory))
    model = FMU2Model(guid=description.guid, unzipDirectory=str(directory),
                      modelIdentifier=description.modelExchange.modelIdentifier, instanceName="plant_me")
    model.instantiate()
    model.vr = {variable.name: variable.valueReference for variable in description.modelVariables}
    return model


def _continuous_time(model, coupling="paper", state=None):
    model.setInteger([model.vr["coupling"]], [COUPLING_VALUE[coupling]])
    for name, value in zip(STATE_NAMES, state if state is not None else []):
        model.setReal([model.vr[f"initial_{name}"]], [value])
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    model.exitInitializationMode()
    model.newDiscreteStates()
    model.enterContinuousTimeMode()


def _derivatives(model, x, inputs) -> list:
    model.setReal([model.vr[name] for name in INPUT_NAMES], list(inputs))
    model.setContinuousStates((ctypes.c_double * 12)(*x), 12)
    dx = (ctypes.c_double * 12)()
    model.getDerivatives(dx, 12)
    return list(dx)


@pytest.mark.parametrize("fmus", ["quadrotor_fmus", "fmi3_fmus"])
def test_the_plant_fmu_offers_model_exchange_with_12_states(request, fmus):
    fmu = request.getfixturevalue(fmus)["QuadrotorPlant"]
    assert validate_fmu(str(fmu)) == []
    result = subprocess.run(["fmpy", "validate", str(fmu)], capture_output=True, text=True)
    assert "No problems found" in result.stdout, result.stdout + result.stderr
    description = read_model_description(str(fmu))
    assert description.modelExchange.modelIdentifier == "QuadrotorPlant"
    assert description.numberOfEventIndicators in (0, None)  # FMI 3.0 has no such attribute
    assert [(d.variable.name, d.variable.derivative.name) for d in description.derivatives] == [
        (f"der({name})", name) for name in STATE_NAMES]
    units = {variable.name: variable.unit for variable in description.modelVariables}
    assert (units["der(X)"], units["der(X_dot)"], units["der(theta_dot)"]) == ("m/s", "m/s2", "rad/s2")


@pytest.mark.parametrize("coupling", ["paper", "rigid_body"])
def test_derivatives_are_the_core_plants_bit_for_bit(unzipped_fmus, coupling):
    model = _open_model(unzipped_fmus["QuadrotorPlant"])
    _continuous_time(model, coupling)
    rng = np.random.default_rng(14)
    plant = Plant(get_preset("paper").plant, coupling)
    for _ in range(20):
        x = rng.normal(size=12)
        u, rho, forces = rng.normal(scale=5.0, size=7), rng.uniform(0.0, 1.0, size=6), rng.normal(size=6)
        got = _derivatives(model, x.tolist(), [*u, *rho, *forces])
        assert got == plant.derivatives(x, u, rho, forces).tolist()
    model.terminate()
    model.freeInstance()


def _closed_loop(preset_name: str, duration: float = 1.0):
    preset = get_preset(preset_name)
    result = simulate(dataclasses.replace(paper_scenario("time_varying"), duration=duration), preset, "cc2")
    return preset, result, simulate_continuous_plant(result, preset)


def _held_input_rows(result) -> list:
    """(time, inputs) rows holding each sample's inputs until the next sample: two rows at every jump."""
    held = np.hstack([result.control, result.effectiveness, result.disturbance])
    t = result.t
    rows = []
    for k in range(t.size - 1):
        if k > 0:
            rows.append((t[k], *held[k - 1]))
        rows.append((t[k], *held[k]))
    rows.append((t[-1], *held[t.size - 2]))
    return rows


@pytest.mark.parametrize("fmus, preset_name", [("quadrotor_fmus", "paper"), ("quadrotor_fmus", "rigid_body"),
                                               ("fmi3_fmus", "paper")])
def test_fmpy_cvode_follows_the_solve_ivp_ground_truth(request, fmus, preset_name):
    fmu = request.getfixturevalue(fmus)["QuadrotorPlant"]  # the FMI 2.0 or the FMI 3.0 build
    preset, result, truth = _closed_loop(preset_name)
    signals = np.array(_held_input_rows(result), dtype=[("time", float), *((name, float) for name in INPUT_NAMES)])
    start = {f"initial_{name}": float(value) for name, value in zip(STATE_NAMES, result.state[0])}
    start["coupling"] = COUPLING_VALUE[preset.coupling]
    t = result.t
    out = fmpy.simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode",
                            stop_time=float(t[-1]), output_interval=float(t[1] - t[0]), relative_tolerance=RTOL,
                            input=signals, output=list(STATE_NAMES), start_values=start)
    # the first row at each sample time (FMPy records an input event's time twice: before and after it)
    rows = np.searchsorted(out["time"], t)
    assert np.allclose(out["time"][rows], t, rtol=0.0, atol=1e-12)
    got = np.column_stack([out[name] for name in STATE_NAMES])[rows]
    error = np.max(np.abs(got - truth))
    assert error < BOUND, f"largest state error {error:.3g} at rtol {RTOL}"
    assert np.max(np.abs(truth[-1] - truth[0])) > 0.1  # the plant moved


def test_fmusim_cvode_follows_solve_ivp_with_constant_inputs(quadrotor_fmus, tmp_path):
    # fmusim 0.0.39 does not restart CVode at an input event (it keeps the integrator's history across the
    # jump), so its run holds the inputs constant: a tilted, spinning vehicle under a thrust, faults and forces
    plant = Plant(get_preset("rigid_body").plant, "rigid_body")
    x0 = [0.1, -0.2, 2.0, 0.05, -0.03, 0.4, 0.3, 0.0, -0.1, 0.2, -0.1, 0.5]
    u = [16.0, 0.0, 0.0, 0.0, 0.5, -0.3, 0.1]
    rho = [0.9, 1.0, 0.8, 1.0, 0.7, 1.0]
    forces = [0.1, 0.0, -0.2, 0.0, 0.05, 0.0]
    argv = ["--interface-type", "me", "--solver", "cvode", "--tolerance", "1e-8", "--stop-time", "1",
            "--output-interval", "0.01", "--output-file", str(tmp_path / "out.csv"),
            "--start-value", "coupling", "2"]
    starts = [*zip(INPUT_NAMES, [*u, *rho, *forces]), *((f"initial_{n}", v) for n, v in zip(STATE_NAMES, x0))]
    for name, value in starts:
        argv += ["--start-value", name, repr(value)]
    for name in STATE_NAMES:
        argv += ["--output-variable", name]
    result = run_tool("fmusim", *argv, str(quadrotor_fmus["QuadrotorPlant"]))
    assert result.returncode == 0, result.stdout + result.stderr
    data = np.genfromtxt(tmp_path / "out.csv", delimiter=",", names=True)
    drive, thrust = plant.held_drive(u, rho, forces)
    truth = solve_ivp(lambda _t, y: np.concatenate([y[6:], plant.accelerations_fast(y, drive, thrust)]), (0.0, 1.0),
                      x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True).sol(data["time"])
    error = max(np.max(np.abs(data[name] - truth[i])) for i, name in enumerate(STATE_NAMES))
    assert error < 2e-6, f"largest state error {error:.3g} at fmusim's tolerance 1e-8"


def test_an_input_out_of_range_refuses_the_derivatives_with_the_reason(unzipped_fmus, capsys):
    model = _open_model(unzipped_fmus["QuadrotorPlant"])
    _continuous_time(model)
    with pytest.raises(FMICallException):
        _derivatives(model, [0.0] * 12, [0.0] * 7 + [1.5] + [1.0] * 5 + [0.0] * 6)
    assert "input rho_X = 1.5 at t=0.0 is outside [0, 1]; the derivatives are refused" in capsys.readouterr().out
    model.reset()
    _continuous_time(model)
    with pytest.raises(FMICallException):
        _derivatives(model, [0.0] * 12, [math.nan] + [0.0] * 6 + [1.0] * 6 + [0.0] * 6)
    assert "input U1 = nan at t=0.0 is not finite; the derivatives are refused" in capsys.readouterr().out
    model.freeInstance()


def test_an_fmu_state_of_the_plant_round_trips_in_model_exchange(unzipped_fmus):
    model = _open_model(unzipped_fmus["QuadrotorPlant"])
    _continuous_time(model, "rigid_body")
    inputs = [16.0, 0.0, 0.0, 0.0, 0.5, -0.3, 0.1, *([1.0] * 6), *([0.0] * 6)]
    x = [0.1, -0.2, 2.0, 0.05, -0.03, 0.4, 0.3, 0.0, -0.1, 0.2, -0.1, 0.5]
    before = _derivatives(model, x, inputs)
    state = model.getFMUstate()
    data = model.serializeFMUstate(state)
    _derivatives(model, [0.0] * 12, [0.0] * 7 + [0.5] * 6 + [1.0] * 6)
    model.setFMUstate(model.deSerializeFMUstate(data))
    dx = (ctypes.c_double * 12)()
    model.getDerivatives(dx, 12)
    assert list(dx) == before
    states = (ctypes.c_double * 12)()
    model.getContinuousStates(states, 12)
    assert list(states) == x
    model.freeFMUstate(state)
    model.terminate()
    model.freeInstance()
