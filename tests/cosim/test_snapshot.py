"""Save and restore a whole co-simulation (quav_ftc.cosim.snapshot) on the toy loop, FMI 2.0 and FMI 3.0 with a
clocked controller: a run paused at t_K and resumed from its snapshot in another co-simulation equals the whole
run bit for bit; a component given other parameters is advanced alone when nothing reaches it, refused otherwise;
snapshots of another system, algorithm or step size and FMUs that cannot serialize their state are refused."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from toy_system import CONNECTIONS, components, make_toy_ssp

from pyfmu_build import build_fmu
from quav_ftc.cosim.master import CoSimulation
from quav_ftc.cosim.snapshot import take_snapshot
from quav_ftc.cosim.ssp_files import ssd_text, ssv_text

SLAVES = Path(__file__).resolve().parent / "slaves"

STOP, STEP = 1.0, 0.1
#: A toy source that declares canGetAndSetFMUstate / canSerializeFMUstate false.
STATELESS_SOURCE = '''
from pyfmu_build import Real, Slave


class StatelessRamp(Slave):
    """r(t) = a + b t, without FMU states."""

    can_get_and_set_state = False
    a = Real(0.5, causality="parameter")
    b = Real(2.0, causality="parameter")
    r = Real(causality="output")

    def setup(self, start_time):
        self.r = self.a + self.b * start_time

    def step(self, time, step_size):
        self.r = self.a + self.b * (time + step_size)
'''


@pytest.fixture(scope="module")
def toy_ssp(toy_fmus, tmp_path_factory):
    return make_toy_ssp(tmp_path_factory.mktemp("toy") / "toy.ssp", toy_fmus)


@pytest.fixture(scope="module")
def clocked_ssp(tmp_path_factory):
    """The toy loop as FMI 3.0 FMUs, the controller ticked by its clock every 2 communication steps."""
    out = tmp_path_factory.mktemp("snapshot_fmi3")
    fmus = {"RampSource": build_fmu(SLAVES / "ramp_source.py", out / "ramp", fmi_version=3),
            "Integrator": build_fmu(SLAVES / "integrator.py", out / "integrator", fmi_version=3),
            "SampledGain": build_fmu(SLAVES / "clocked_gain.py", out / "gain", class_name="ClockedGain",
                                     fmi_version=3)}
    parts = components(sampled=False)
    parts[2] = dataclasses.replace(parts[2], bindings=[*parts[2].bindings, "resources/slow.Ctl.ssv"])
    text = ssd_text("toy", parts, CONNECTIONS, stop_time=STOP, step_size=STEP)
    return make_toy_ssp(out / "clocked.ssp", fmus, ssd=text,
                        resources={"resources/slow.Ctl.ssv": ssv_text("slow", {"period": 0.2}).encode()})


def _whole(ssp, **kwargs):
    with CoSimulation(ssp, **kwargs) as cosim:
        return cosim.run(STOP, STEP)


def _snapshot(ssp, k, **kwargs):
    with CoSimulation(ssp, **kwargs) as cosim:
        prefix = cosim.run(STOP, STEP, pause_at=k)
        return prefix, take_snapshot(cosim, prefix)


def _resumed(ssp, snapshot, **kwargs):
    with CoSimulation(ssp, **kwargs) as cosim:
        return cosim.run(STOP, STEP, resume=snapshot)


@pytest.mark.parametrize("system", ["toy_ssp", "clocked_ssp"])
@pytest.mark.parametrize("k", [1, 3, 9])
def test_a_resumed_run_is_the_whole_run_bit_for_bit(system, k, request):
    ssp = request.getfixturevalue(system)
    whole = _whole(ssp)
    prefix, snapshot = _snapshot(ssp, k)
    assert prefix.status == "ok" and prefix.values.shape[0] == k and prefix.meta["paused_at"] == k
    np.testing.assert_array_equal(prefix.values, whole.values[:k])
    assert snapshot.step == k and set(snapshot.states) == {"Plant", "Source", "Ctl"}
    assert all(isinstance(state, bytes) and state for state in snapshot.states.values())
    resumed = _resumed(ssp, snapshot)
    assert resumed.status == "ok" and resumed.meta["resumed_at"] == k
    np.testing.assert_array_equal(resumed.t, whole.t)
    np.testing.assert_array_equal(resumed.values, whole.values)
    if system == "clocked_ssp":
        assert resumed.meta["clocks"] == whole.meta["clocks"] == {"Ctl": {"interval": 0.2, "shift": 0.0}}
        # the controller holds u over two steps: the clock's phase was restored, not restarted at t_K
        u = whole.column("Ctl.u")
        assert u[2] == u[3] != u[4]


def test_a_snapshot_resumes_in_several_runs_and_a_run_can_pause_again(toy_ssp):
    whole = _whole(toy_ssp)
    _, snapshot = _snapshot(toy_ssp, 4)
    for _ in range(2):
        np.testing.assert_array_equal(_resumed(toy_ssp, snapshot).values, whole.values)
    with CoSimulation(toy_ssp) as cosim:
        again = cosim.run(STOP, STEP, resume=snapshot, pause_at=7)
        later = take_snapshot(cosim, again)
    np.testing.assert_array_equal(again.values, whole.values[:7])
    np.testing.assert_array_equal(_resumed(toy_ssp, later).values, whole.values)


def test_a_component_with_other_parameters_and_no_inputs_is_advanced_alone(toy_ssp):
    _, snapshot = _snapshot(toy_ssp, 4)
    # the same value given explicitly: the Source's parameters differ from the snapshot's, its outputs do not
    same = _resumed(toy_ssp, snapshot, overrides={"Source.a": 0.5})
    np.testing.assert_array_equal(same.values, _whole(toy_ssp).values)
    # another slope: the Source runs its own trajectory from t = 0 (its column is the whole run's with that slope)
    steeper = _resumed(toy_ssp, snapshot, overrides={"Source.b": 3.0})
    reference = _whole(toy_ssp, overrides={"Source.b": 3.0})
    np.testing.assert_array_equal(steeper.column("Source.r")[4:], reference.column("Source.r")[4:])
    np.testing.assert_array_equal(steeper.values[:4], snapshot.rows)
    assert not np.array_equal(steeper.column("Plant.x"), reference.column("Plant.x"))


@pytest.mark.parametrize("override, component, reason", [
    ({"Ctl.kp": 1.0}, "Ctl", "its inputs are connected to Plant, Source"),
    ({"Plant.x0": 1.0}, "Plant", "its inputs are connected to Ctl, Source"),
])
def test_a_component_that_cannot_be_advanced_alone_is_refused(toy_ssp, override, component, reason):
    _, snapshot = _snapshot(toy_ssp, 4)
    with pytest.raises(ValueError, match=f"component {component}: its parameters differ .*: {reason}"):
        _resumed(toy_ssp, snapshot, overrides=override)


def test_a_sampled_component_without_inputs_is_not_advanced_alone(toy_fmus, tmp_path):
    parts = components()
    parts[1] = dataclasses.replace(parts[1], sampled=True)
    ssp = make_toy_ssp(tmp_path / "s.ssp", toy_fmus, ssd=ssd_text("toy", parts, CONNECTIONS, stop_time=STOP,
                                                                     step_size=STEP))
    _, snapshot = _snapshot(ssp, 4)
    with pytest.raises(ValueError, match="component Source: .*: it is sampled"):
        _resumed(ssp, snapshot, overrides={"Source.b": 3.0})


def test_a_clocked_component_with_other_parameters_is_refused(clocked_ssp):
    _, snapshot = _snapshot(clocked_ssp, 3)
    with pytest.raises(ValueError, match="component Ctl: its parameters differ"):
        _resumed(clocked_ssp, snapshot, overrides={"Ctl.period": 0.1})


def test_snapshots_of_another_system_algorithm_or_step_are_refused(toy_ssp, toy_fmus, clocked_ssp, tmp_path):
    _, snapshot = _snapshot(toy_ssp, 4)
    other = make_toy_ssp(tmp_path / "other.ssp", toy_fmus, stop_time=2.0)  # another SSD
    with pytest.raises(ValueError, match="snapshot: taken from another system"):
        _resumed(other, snapshot)
    with pytest.raises(ValueError, match="snapshot: taken from another system"):
        _resumed(clocked_ssp, snapshot)  # other FMUs (FMI 3.0)
    with CoSimulation(toy_ssp, algorithm="jacobi") as cosim, \
            pytest.raises(ValueError, match="taken with gauss-seidel at a step of 0.1 s, this run is jacobi at 0.1 s"):
        cosim.run(STOP, STEP, resume=snapshot)
    with CoSimulation(toy_ssp) as cosim, pytest.raises(ValueError, match="at a step of 0.1 s, this run is .* 0.05 s"):
        cosim.run(STOP, 0.05, resume=snapshot)
    with CoSimulation(toy_ssp) as cosim, pytest.raises(ValueError, match="taken at step 4, not inside this run of 4"):
        cosim.run(0.4, STEP, resume=snapshot)
    with CoSimulation(toy_ssp) as cosim, pytest.raises(ValueError, match="pause_at=3 is not after the snapshot's"):
        cosim.run(STOP, STEP, resume=snapshot, pause_at=3)
    with CoSimulation(toy_ssp) as cosim, pytest.raises(ValueError, match="dict is not a Snapshot"):
        cosim.run(STOP, STEP, resume={})


@pytest.mark.parametrize("k", [0, 10, 11, -1])
def test_pause_points_outside_the_run_are_refused(toy_ssp, k):
    with CoSimulation(toy_ssp) as cosim, pytest.raises(ValueError, match=rf"pause_at={k} is not a communication "
                                                                        r"point inside the run \(1 \.\. 9\)"):
        cosim.run(STOP, STEP, pause_at=k)


def test_only_a_paused_co_simulation_gives_a_snapshot(toy_ssp):
    with CoSimulation(toy_ssp) as cosim:
        whole = cosim.run(STOP, STEP)
        with pytest.raises(ValueError, match="not paused where the run ended"):
            take_snapshot(cosim, whole)


def test_an_fmu_that_cannot_serialize_its_state_is_refused_by_name(toy_fmus, tmp_path):
    source = tmp_path / "stateless_ramp.py"
    source.write_text(STATELESS_SOURCE)
    fmu = build_fmu(source, tmp_path / "fmu")
    ssp = make_toy_ssp(tmp_path / "stateless.ssp", {**toy_fmus, "RampSource": fmu})
    with CoSimulation(ssp) as cosim:
        prefix = cosim.run(STOP, STEP, pause_at=4)
        with pytest.raises(ValueError, match="component Source: cannot save its state "
                                             r"\(canGetAndSetFMUstate is false\)"):
            take_snapshot(cosim, prefix)


@pytest.mark.parametrize("system, call", [("toy_ssp", "fmi2DeSerializeFMUstate"),
                                          ("clocked_ssp", "fmi3DeserializeFMUState")])
def test_a_state_the_fmu_refuses_is_a_value_error_naming_the_component(system, call, request):
    ssp = request.getfixturevalue(system)
    _, snapshot = _snapshot(ssp, 3)
    forged = dataclasses.replace(snapshot, states={**snapshot.states, "Plant": snapshot.states["Plant"][:-8]})
    with pytest.raises(ValueError, match=f"component Plant: {call} failed: "):
        _resumed(ssp, forged)
