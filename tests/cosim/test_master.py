"""The fixed-step master on the toy loop: evaluation order, Gauss-Seidel vs Jacobi, initialisation, errors."""

from __future__ import annotations

import numpy as np
import pytest
from toy_system import CONNECTIONS, KP, components, expected_loop, make_toy_ssp

from quav_ftc.cosim.master import CoSimulation, evaluation_order
from quav_ftc.cosim.ssp_files import ssd_text
from quav_ftc.cosim.system import read_system


@pytest.fixture(scope="module")
def toy_ssp(toy_fmus, tmp_path_factory):
    return make_toy_ssp(tmp_path_factory.mktemp("toy") / "toy.ssp", toy_fmus)


def _close(actual, expected):
    # the slaves sum time as t + h, the closed form as k h: equal up to rounding
    np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-12)


def _run(ssp, **kwargs):
    stop, step = kwargs.pop("stop_time", None), kwargs.pop("step_size", None)
    with CoSimulation(ssp, **kwargs) as cosim:
        return cosim.run(stop_time=stop, step_size=step)


def test_gauss_seidel_is_the_sampled_data_loop(toy_ssp):
    run = _run(toy_ssp)
    assert run.status == "ok", run.message
    assert run.meta["order"] == ["Source", "Ctl", "Plant"]  # derived from the connections, not SSD order
    xs, us = expected_loop(10, 0.1)
    _close(run.column("Plant.x"), xs)
    _close(run.column("Ctl.u"), us)
    _close(run.column("Source.r"), 0.5 + 2.0 * run.t)


def test_jacobi_delays_the_sampled_output_by_one_step(toy_ssp):
    run = _run(toy_ssp, algorithm="jacobi")
    xs, us = expected_loop(10, 0.1, delayed=True)
    _close(run.column("Plant.x"), xs)
    _close(run.column("Ctl.u"), us)
    assert np.abs(run.column("Plant.x") - expected_loop(10, 0.1)[0]).max() > 1e-3


def test_integer_step_counting_and_explicit_stop_and_step(toy_ssp):
    run = _run(toy_ssp, stop_time=3.0, step_size=0.01)
    assert run.t.size == 301
    np.testing.assert_array_equal(run.t, np.arange(301) * 0.01)  # k * h, no accumulated sum
    xs, _ = expected_loop(300, 0.01)
    np.testing.assert_allclose(run.column("Plant.x"), xs, rtol=0, atol=1e-12)


def test_stop_time_must_be_a_whole_number_of_steps(toy_ssp):
    with pytest.raises(ValueError, match="whole number of steps"):
        _run(toy_ssp, stop_time=1.05, step_size=0.1)


def test_parameter_set_from_the_archive_and_overrides(toy_ssp):
    fast = _run(toy_ssp, parameter_sets=["fast"])
    _close(fast.column("Plant.x"), expected_loop(10, 0.1, kp=2 * KP)[0])
    assert fast.meta["parameter_sets"] == ["fast"]
    override = _run(toy_ssp, parameter_sets=["fast"], overrides={"Ctl.kp": 1.0})
    _close(override.column("Plant.x"), expected_loop(10, 0.1, kp=1.0)[0])


def test_unknown_parameter_set_names_the_available_ones(toy_ssp):
    with pytest.raises(ValueError, match=r"no parameter set 'slow'.*default, fast"):
        _run(toy_ssp, parameter_sets=["slow"])


def test_parameter_errors_name_the_file_and_parameter(toy_fmus, tmp_path):
    from quav_ftc.cosim.ssp_files import ssv_text

    bad_name = make_toy_ssp(tmp_path / "a.ssp", toy_fmus,
                            resources={"resources/default.Ctl.ssv": ssv_text("default", {"gain": 1.0}).encode()})
    with pytest.raises(ValueError, match=r"resources/default.Ctl.ssv: parameter 'gain': Ctl has no variable"):
        _run(bad_name)
    bad_type = make_toy_ssp(tmp_path / "b.ssp", toy_fmus,
                            resources={"resources/default.Ctl.ssv": ssv_text("default", {"kp": "high"}).encode()})
    with pytest.raises(ValueError, match=r"parameter 'kp': given as String, but Ctl.kp is Real"):
        _run(bad_type)
    not_a_parameter = make_toy_ssp(tmp_path / "c.ssp", toy_fmus,
                                   resources={"resources/default.Ctl.ssv": ssv_text("default", {"u": 1.0}).encode()})
    with pytest.raises(ValueError, match=r"Ctl.u is a discrete output, not a settable parameter"):
        _run(not_a_parameter)


def test_failing_step_ends_the_run_with_the_components_message(toy_ssp):
    # x grows past the integrator's limit of 1e6 (its step returns False: fmi2Discard)
    run = _run(toy_ssp, overrides={"Plant.x0": 2e6})
    assert run.status == "failed"
    assert run.message.startswith("Plant: fmi2DoStep at t=0 s failed")
    assert run.values.shape[0] == 0


def test_sampled_loop_without_a_sampled_component_is_jacobi_like(toy_fmus, tmp_path):
    # Without the annotation the controller counts as continuous: its output reaches the plant a step late.
    ssp = make_toy_ssp(tmp_path / "plain.ssp", toy_fmus,
                       ssd=ssd_text("toy", components(sampled=False), CONNECTIONS, stop_time=1.0, step_size=0.1))
    system = read_system(ssp)
    assert evaluation_order(system, {c.name: c.sampled for c in system.components}) == ["Plant", "Source", "Ctl"]
    _close(_run(ssp).column("Plant.x"), expected_loop(10, 0.1, delayed=True)[0])


def test_initialisation_propagates_outputs_to_a_fixed_point(toy_ssp):
    with CoSimulation(toy_ssp) as cosim:
        sweeps = cosim.initialise()
        values = dict(zip(cosim.names, cosim.buffer_np.tolist()))
    assert sweeps == 2  # one sweep sets every input, the second finds nothing changed
    assert values == {"Plant.x": 0.25, "Source.r": 0.5, "Ctl.u": KP * (0.5 - 0.25)}


def test_a_connector_the_fmu_lacks_is_reported(toy_fmus, tmp_path):
    spec = components()
    spec[2].inputs = ["r", "yy"]
    connections = [c if c[3] != "y" else ("Plant", "x", "Ctl", "yy") for c in CONNECTIONS]
    ssp = make_toy_ssp(tmp_path / "c.ssp", toy_fmus, ssd=ssd_text("toy", spec, connections, stop_time=1.0,
                                                                   step_size=0.1))
    with pytest.raises(ValueError, match=r"c.ssp: connector of component Ctl: Ctl has no variable 'yy'"):
        _run(ssp)
    spec = components()
    spec[1].outputs = ["r", "a"]  # a parameter of the FMU declared as an output connector
    ssp = make_toy_ssp(tmp_path / "d.ssp", toy_fmus, ssd=ssd_text("toy", spec, CONNECTIONS, stop_time=1.0,
                                                                   step_size=0.1))
    with pytest.raises(ValueError, match=r"d.ssp: connector of component Source: Source.a is a parameter, not an output"):
        _run(ssp)
