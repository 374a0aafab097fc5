"""The master on FMI 3.0 co-simulation FMUs: the toy loop with a clocked controller, mixed FMI versions, errors.

The toy loop of toy_system.py, its FMUs built with ``fmi_version=3``; the controller is
tests/cosim/slaves/clocked_gain.py (a periodic input clock), so the SSD needs no sampled annotation.
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from toy_system import CONNECTIONS, components, expected_loop, make_toy_ssp

from quav_ftc.cosim.components import Component
from quav_ftc.cosim.master import CoSimulation
from quav_ftc.cosim.ssp_files import ssd_text


@pytest.fixture(scope="module")
def toy_fmi3_fmus(tmp_path_factory) -> dict:
    """``{key: .fmu}``: the toy FMUs as FMI 3.0 (RampSource, Integrator, ClockedGain, ClockedGainConstant) and
    the clocked gain's FMI 2.0 build (``fmi2="step"``: no clock, every doStep a sample)."""
    from pyfmu_build import build_fmu

    out = tmp_path_factory.mktemp("fmi3_toy")
    slaves = Path(__file__).resolve().parent / "slaves"
    return {
        "RampSource": build_fmu(slaves / "ramp_source.py", out / "ramp", fmi_version=3),
        "Integrator": build_fmu(slaves / "integrator.py", out / "integrator", fmi_version=3),
        "ClockedGain": build_fmu(slaves / "clocked_gain.py", out / "fixed", class_name="ClockedGain", fmi_version=3),
        "ClockedGainConstant": build_fmu(slaves / "clocked_gain.py", out / "constant", class_name="ClockedGainConstant",
                                         fmi_version=3),
        "ClockedGain2": build_fmu(slaves / "clocked_gain.py", out / "fmi2", class_name="ClockedGain"),
    }


def _ssp(path, fmus: dict, *, gain="ClockedGain", sampled=False, step_size=0.1, fmi2=()):
    """The toy system with FMI 3.0 FMUs (those named in ``fmi2``: the FMI 2.0 toy FMUs) and controller ``gain``."""
    chosen = {"RampSource": fmus["RampSource"], "Integrator": fmus["Integrator"], "SampledGain": fmus[gain]}
    chosen.update({name: fmus["fmi2"][name] for name in fmi2})
    text = ssd_text("toy", components(sampled=sampled), CONNECTIONS, stop_time=1.0, step_size=step_size)
    return make_toy_ssp(path, chosen, ssd=text)


def _run(ssp, **kwargs):
    stop, step = kwargs.pop("stop_time", None), kwargs.pop("step_size", None)
    with CoSimulation(ssp, **kwargs) as cosim:
        return cosim.run(stop_time=stop, step_size=step)


def _close(actual, expected):
    # the slaves sum time as t + h, the closed form as k h: equal up to rounding (as test_master.py)
    np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def all_fmus(toy_fmi3_fmus, toy_fmus) -> dict:
    return {**toy_fmi3_fmus, "fmi2": toy_fmus}


def test_clocked_controller_is_the_sampled_data_loop_without_annotation(all_fmus, tmp_path):
    run = _run(_ssp(tmp_path / "fmi3.ssp", all_fmus))
    assert run.status == "ok", run.message
    assert run.meta["order"] == ["Source", "Ctl", "Plant"]  # sampled by its clock: Gauss-Seidel puts it first
    assert run.meta["sampled"] == ["Ctl"]
    assert run.meta["clocks"] == {"Ctl": {"interval": 0.1, "shift": 0.0}}
    assert set(run.meta["fmi_versions"].values()) == {"3.0"}
    xs, us = expected_loop(10, 0.1)
    _close(run.column("Plant.x"), xs)
    _close(run.column("Ctl.u"), us)


def test_fmi3_run_equals_the_fmi2_run_bit_for_bit(all_fmus, tmp_path):
    fmi2 = make_toy_ssp(tmp_path / "fmi2.ssp", all_fmus["fmi2"])  # annotated sampled controller, every doStep a sample
    fmi3 = _ssp(tmp_path / "fmi3.ssp", all_fmus)
    for algorithm in ("gauss-seidel", "jacobi"):
        ours2, ours3 = _run(fmi2, algorithm=algorithm), _run(fmi3, algorithm=algorithm)
        assert ours2.names == ours3.names
        np.testing.assert_array_equal(ours3.values, ours2.values)


def test_fmi2_and_fmi3_components_in_one_system(all_fmus, tmp_path):
    run = _run(_ssp(tmp_path / "mixed.ssp", all_fmus, fmi2=("Integrator", "RampSource")))
    assert run.meta["fmi_versions"] == {"Plant": "2.0", "Source": "2.0", "Ctl": "3.0"}
    _close(run.column("Plant.x"), expected_loop(10, 0.1)[0])
    # and the FMI 2.0 build of the clocked slave (no clock) beside FMI 3.0 FMUs, annotated as sampled
    run = _run(_ssp(tmp_path / "mixed2.ssp", all_fmus, gain="ClockedGain2", sampled=True))
    assert run.meta["fmi_versions"]["Ctl"] == "2.0" and run.meta["clocks"] == {}
    _close(run.column("Plant.x"), expected_loop(10, 0.1)[0])


def test_outputs_of_a_clocked_component_change_only_at_its_ticks(all_fmus, tmp_path):
    ssp = _ssp(tmp_path / "slow.ssp", all_fmus)
    run = _run(ssp, overrides={"Ctl.period": 0.3})  # a fixed interval of three steps, from the parameter
    assert run.meta["clocks"]["Ctl"]["interval"] == 0.3
    xs, us = expected_loop(10, 0.1, period=3)
    _close(run.column("Plant.x"), xs)
    u = run.column("Ctl.u")
    _close(u, us)
    changes = np.flatnonzero(np.diff(u)) + 1
    assert set(changes) <= {3, 6, 9}, changes  # rows of the ticks t = 0.3, 0.6, 0.9
    # Jacobi: the held sample reaches the plant a step late
    _close(_run(ssp, algorithm="jacobi", overrides={"Ctl.period": 0.3}).column("Plant.x"),
           expected_loop(10, 0.1, delayed=True, period=3)[0])


def test_constant_interval_from_the_model_description(all_fmus, tmp_path):
    run = _run(_ssp(tmp_path / "constant.ssp", all_fmus, gain="ClockedGainConstant", step_size=0.05),
               stop_time=1.0)
    assert run.meta["clocks"]["Ctl"] == {"interval": 0.1, "shift": 0.0}
    xs, us = expected_loop(20, 0.05, period=2)
    _close(run.column("Plant.x"), xs)
    _close(run.column("Ctl.u"), us)


def test_interval_that_is_not_a_whole_number_of_steps_is_refused(all_fmus, tmp_path):
    ssp = _ssp(tmp_path / "odd.ssp", all_fmus)
    with pytest.raises(ValueError, match=r"odd.ssp:resources/SampledGain.fmu: the clock interval 0.1 s is not a "
                                         r"whole number \(>= 1\) of communication steps of 0.03 s"):
        _run(ssp, stop_time=0.9, step_size=0.03)
    with pytest.raises(ValueError, match="clock interval 0.05 s is not a whole number"):
        _run(ssp, overrides={"Ctl.period": 0.05})  # shorter than the step


def test_failing_fmi3_step_ends_the_run_with_the_components_message(all_fmus, tmp_path):
    run = _run(_ssp(tmp_path / "fail.ssp", all_fmus), overrides={"Plant.x0": 2e6})
    assert run.status == "failed"
    assert run.message.startswith("Plant: fmi3DoStep at t=0 s failed"), run.message
    assert run.values.shape[0] == 0


def test_fmi3_needs_to_be_accepted_explicitly(all_fmus):
    # quav-ftc fmu-test's host (FMI 2.0 only) refuses an FMI 3.0 FMU in one line
    with pytest.raises(ValueError, match=r"component X: an FMI 2.0 co-simulation FMU is required \(fmiVersion 3.0\)"):
        Component("X", all_fmus["Integrator"])
    component = Component("X", all_fmus["ClockedGain"], fmi_versions=("2.0", "3.0"))
    try:
        assert component.fmi3 and [c.name for c in component.clocks] == ["tick"]
        assert component.real_outputs == ["u"]
    finally:
        component.free()


def test_failing_tick_ends_the_run_with_the_components_message(all_fmus, tmp_path):
    # the sample at the second tick is -inf: the FMU refuses it in fmi3UpdateDiscreteStates
    run = _run(_ssp(tmp_path / "tick.ssp", all_fmus), overrides={"Ctl.kp": 1e308})
    assert run.status == "failed"
    assert run.message.startswith("Ctl: fmi3UpdateDiscreteStates at t=0.1 s failed: "), run.message
    assert run.values.shape[0] == 1


def _edited_fmu(source, target, old: str, new: str):
    """A copy of the FMU ``source`` whose modelDescription has ``old`` replaced by ``new`` (once)."""
    with zipfile.ZipFile(source) as original, zipfile.ZipFile(target, "w") as copy:
        for item in original.infolist():
            data = original.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                assert text.count(old) == 1, old
                data = text.replace(old, new).encode()
            copy.writestr(item, data)
    return target


@pytest.mark.parametrize("old, new, message", [
    ('hasEventMode="true"', 'hasEventMode="false"',
     "input clock 'tick' needs event mode, but the FMU does not declare hasEventMode=\"true\""),
    ('intervalVariability="fixed"', 'intervalVariability="triggered"',
     "input clock 'tick' has intervalVariability='triggered'; the fixed-step master ticks periodic clocks only"),
])
def test_clocks_the_master_cannot_tick_are_refused(all_fmus, tmp_path, old, new, message):
    edited = _edited_fmu(all_fmus["ClockedGain"], tmp_path / "Edited.fmu", old, new)
    with pytest.raises(ValueError, match=re.escape(message)):
        _run(_ssp(tmp_path / "edited.ssp", {**all_fmus, "Edited": edited}, gain="Edited"))
