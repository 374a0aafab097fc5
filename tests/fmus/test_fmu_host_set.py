"""A Controller parameter the host set counts, whatever its value: the defaults rule run in FMPy and through run_ssp.

``closure``'s start value is ``law_gain`` (the ``paper`` preset's); the ``paper_input_gain`` preset's
is ``input_gain``. With ``preset = paper_input_gain``, a host that sets ``closure = law_gain``
explicitly must get the law-gain closure, although the value it set is the start value.
"""

from __future__ import annotations

import dataclasses
import math
import re
import zipfile

import numpy as np
import pytest
from quadrotor_fmu_support import initialise, open_fmu, refs

from quav_ftc.core.controllers import make_controller
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.simulator import simulate
from quav_ftc.core.vocabulary import ATTITUDE_REFERENCE_NAMES, CONTROL_NAMES, STATE_NAMES
from quav_ftc.cosim.ssp_files import pack_ssp
from quav_ftc.fmus.interface import ESO_INPUT_NAMES, ESO_NAMES, REFERENCE_NAMES
from quav_ftc.system.archive import build_ssp
from quav_ftc.system.run import run_ssp

H = 1e-3
STEPS = 60
OUTPUT_NAMES = CONTROL_NAMES + ATTITUDE_REFERENCE_NAMES + ESO_NAMES + ESO_INPUT_NAMES
#: The preset variant the host asks for: paper_input_gain with the law-gain closure.
LAW_GAIN = dataclasses.replace(get_preset("paper_input_gain"), closure="law_gain")


def test_the_presets_differ_in_the_closure_and_law_gain_is_the_start_value():
    assert get_preset("paper").closure == "law_gain" != get_preset("paper_input_gain").closure
    assert LAW_GAIN != get_preset("paper_input_gain")


def _inputs(k: int) -> list:
    """Measured states near hover off the reference, and the paper's helix reference at t = k h."""
    t = k * H
    scenario = paper_scenario("none")
    states = list(scenario.initial_state)
    states[0] += 0.01 * math.sin(7.0 * t)
    states[2] += 0.02 * math.cos(5.0 * t)
    states[3] += 0.001 * k
    return states + scenario.reference(t).ravel().tolist()


def _fmu_outputs(unzipped_fmus, strings) -> np.ndarray:
    control = open_fmu(unzipped_fmus["FaultTolerantController"], "controller")
    try:
        initialise(control, strings=strings)
        inputs, outputs = refs(control, STATE_NAMES + REFERENCE_NAMES), refs(control, OUTPUT_NAMES)
        rows = []
        for k in range(STEPS):
            control.setReal(inputs, _inputs(k))
            control.doStep(k * H, H)
            rows.append(control.getReal(outputs))
    finally:
        control.freeInstance()
    return np.array(rows)


def _core_outputs(preset, controller="cc2") -> np.ndarray:
    """What the slave computes per step (reset at the first measurement, one sample of h per step)."""
    core = make_controller(controller, preset)
    core.dt = H
    rows = []
    for k in range(STEPS):
        values = tuple(_inputs(k))
        measured, reference = values[:12], tuple(values[12 + 3 * i:15 + 3 * i] for i in range(4))
        if k == 0:
            core.reset(measured)
        u, theta_d, phi_d, eso, fed = core.step(measured, reference)
        rows.append(u + [theta_d, phi_d] + eso + fed)
    return np.array(rows)


def test_closure_set_to_its_start_value_overrides_the_preset_in_fmpy(unzipped_fmus):
    explicit = _fmu_outputs(unzipped_fmus, {"controller": "cc2", "preset": "paper_input_gain", "closure": "law_gain"})
    np.testing.assert_array_equal(explicit, _core_outputs(LAW_GAIN))
    # not set: the preset's own closure, input_gain (so the comparison above tells the two apart)
    preset_only = _fmu_outputs(unzipped_fmus, {"controller": "cc2", "preset": "paper_input_gain"})
    np.testing.assert_array_equal(preset_only, _core_outputs(get_preset("paper_input_gain")))
    assert np.abs(explicit - preset_only).max() > 1e-3


@pytest.fixture(scope="module")
def ssp_binding_no_controller_set(quadrotor_fmus, tmp_path_factory):
    """The quadrotor archive whose SSD binds no parameter set to the Controller (only what a run overrides is set)."""
    out = tmp_path_factory.mktemp("ssp_no_controller_set")
    archive = build_ssp(out / "full", quadrotor_fmus)
    with zipfile.ZipFile(archive) as zf:
        members = {name: zf.read(name) for name in zf.namelist()}
    ssd = members.pop("SystemStructure.ssd").decode()
    unbound, count = re.subn(r"\s*<ssd:ParameterBindings>\s*<ssd:ParameterBinding "
                             r"source=\"resources/[^\"]*\.Controller\.ssv\"/>\s*</ssd:ParameterBindings>", "", ssd)
    assert count == 1
    return pack_ssp(out / "no_controller_set.ssp", unbound, members)


def test_run_ssp_runs_and_reports_the_closure_set_to_its_start_value(ssp_binding_no_controller_set):
    duration = 0.08
    overrides = {"Controller.controller": "cc2", "Controller.preset": "paper_input_gain",
                 "Controller.closure": "law_gain", "Scenario.duration": duration}
    ran = run_ssp(ssp_binding_no_controller_set, overrides=overrides, stop_time=duration)
    assert ran.controller == "cc2"
    assert ran.preset == dataclasses.replace(LAW_GAIN, name="paper_input_gain+fmu_parameters")
    # the archive's default scenario (constant fault, the paper's initial state), shortened
    scenario = dataclasses.replace(paper_scenario("constant"), duration=duration)
    assert (ran.scenario.faults, ran.scenario.duration) == (scenario.faults, duration)
    reference = simulate(scenario, LAW_GAIN, "cc2")
    for name in ("state", "control", "eso"):
        np.testing.assert_array_equal(getattr(ran.result, name), getattr(reference, name), err_msg=name)
    # without the explicit closure: the preset itself, which runs differently
    del overrides["Controller.closure"]
    plain = run_ssp(ssp_binding_no_controller_set, overrides=overrides, stop_time=duration)
    assert plain.preset == get_preset("paper_input_gain")
    assert np.abs(plain.result.control - ran.result.control).max() > 1e-3
