"""The reference simulator: smoke runs of every controller on both presets, divergence handling,
the scenario protocol, the sample-time rule and the solve_ivp ground truth."""

import dataclasses

import numpy as np
import pytest

from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.simulator import simulate, simulate_continuous_plant


def short(case):
    """5 s of the paper scenario with the disturbance window moved to 1.5-2.5 s and the fault to 3 s."""
    sc = paper_scenario(case)
    return dataclasses.replace(
        sc, duration=5.0, faults=dataclasses.replace(sc.faults, onset=3.0),
        disturbances=dataclasses.replace(sc.disturbances, start=1.5, end=2.5),
    )


# RMSE of X, Y, Z, psi over t >= 1 s, the larger of the two fault cases, measured with
# `python3 -m pytest tests/core/test_simulator.py` inputs (docs/core.md); bounds are 1.5x.
MEASURED_RMSE = {
    ("paper", "adrc"): (1.59e-2, 2.45e-2, 2.28e-1, 1.73e-2),
    ("paper", "cc1"): (1.30e-2, 9.99e-3, 1.00e-1, 5.90e-3),
    ("paper", "cc2"): (5.61e-3, 1.52e-3, 2.31e-2, 1.05e-3),
    ("rigid_body", "adrc"): (2.00e-1, 2.94e-1, 2.28e-1, 1.73e-2),
    ("rigid_body", "cc1"): (1.57e-1, 2.02e-1, 1.00e-1, 5.89e-3),
    ("rigid_body", "cc2"): (9.89e-2, 9.93e-2, 2.31e-2, 1.05e-3),
}
SMOKE = [(p, c, f) for (p, c) in MEASURED_RMSE for f in ("constant", "time_varying")]


@pytest.mark.parametrize("preset, controller, fault_case", SMOKE)
def test_every_controller_stays_bounded_and_tracks(preset, controller, fault_case):
    result = simulate(short(fault_case), preset, controller)
    assert result.status == "ok", result.message
    assert result.t.size == 5001 and result.t[-1] == pytest.approx(5.0)
    late = result.t >= 1.0
    errors = result.state[late][:, [0, 1, 2, 5]] - result.reference[late][:, [0, 1, 2, 5]]
    rmse = np.sqrt(np.mean(errors**2, axis=0))
    assert np.all(rmse < 1.5 * np.array(MEASURED_RMSE[preset, controller])), rmse
    assert np.all(np.isfinite(result.eso)) and np.all(np.isfinite(result.total_disturbance))


def test_rigid_body_cc2_with_realised_position_eso_input_diverges_without_raising():
    # The alternative the rigid_body preset does not take (docs/core.md): feeding the position ESOs
    # the realised virtual control, cc2 diverges once rho_phi reaches 0 (t = 4.71 s in this scenario).
    preset = dataclasses.replace(get_preset("rigid_body"), position_eso_input="realised")
    result = simulate(short("time_varying"), preset, "cc2")
    assert result.status == "diverged" and "at t=" in result.message
    assert 3.0 < result.t[-1] < 5.0
    assert np.all(np.isfinite(result.state)) and result.state.shape[0] == result.t.size == result.control.shape[0]


def test_divergence_is_reported_and_arrays_stop_at_the_last_good_sample():
    # The literal reading sampled at 20 ms blows up within a second.
    scenario = dataclasses.replace(short("none"), sample_time=0.02)
    result = simulate(scenario, "paper_input_gain_explicit", "cc2")
    assert result.status == "diverged"
    assert result.meta["sample_time"] == 0.02  # the scenario's sample time wins over the preset's
    assert np.all(np.isfinite(result.state)) and np.all(np.isfinite(result.control))
    n = result.t.size
    assert n < 251 and all(a.shape[0] == n for a in (result.state, result.control, result.eso, result.reference))


def test_a_run_diverged_at_its_first_sample_returns_empty_arrays():
    class FarAway:
        """A scenario starting beyond the position divergence limit."""

        def __init__(self, inner):
            self.inner, self.duration, self.sample_time = inner, 0.01, inner.sample_time
            self.initial_state = np.array(inner.initial_state, dtype=float)
            self.initial_state[0] = 2e4

        def __getattr__(self, name):
            return getattr(self.inner, name)

    result = simulate(FarAway(short("none")), "paper", "cc2")
    assert result.status == "diverged" and "|position|" in result.message and "t=0 s" in result.message
    assert result.state.shape == (0, 12) and result.control.shape == (0, 7) and result.eso.shape == (0, 6, 3)
    assert result.reference.shape == (0, 6) and result.total_disturbance.shape == (0, 6) and result.t.size == 0


class PlainScenario:
    """The bare protocol: no vectorised traces, no sample time (the preset's is used)."""

    def __init__(self, inner):
        self.inner = inner
        self.duration = 1.0
        self.initial_state = inner.initial_state

    def reference(self, t):
        return self.inner.reference(t)

    def effectiveness(self, t):
        return self.inner.effectiveness(t)

    def disturbance(self, t):
        return self.inner.disturbance(t)


def test_the_bare_protocol_gives_the_same_run_as_the_vectorised_one():
    inner = dataclasses.replace(short("constant"), duration=1.0)
    a = simulate(inner, "paper", "cc2")
    b = simulate(PlainScenario(inner), "paper", "cc2")
    assert np.array_equal(a.state, b.state) and np.array_equal(a.control, b.control)


def test_bad_scenarios_are_clear_errors():
    class BadRho(PlainScenario):
        def effectiveness(self, t):
            return np.full(6, 1.5)

    with pytest.raises(ValueError, match=r"rho\[0\] = 1.5"):
        simulate(BadRho(short("none")), "paper", "cc2")


@pytest.mark.parametrize("preset, bound", [("paper", 1e-11), ("rigid_body", 2e-8)])
def test_plant_integration_error_against_solve_ivp(preset, bound):
    # Same zero-order-held inputs through DOP853 (rtol 1e-11; 1e-13 changes it by < 2e-15): measured
    # max state error over the first 0.5 s of cc2 (RK4, one step per 1 ms sample): paper 4.7e-13,
    # rigid_body 4.6e-9 (Z rate, during the fast initial attitude transient).
    result = simulate(dataclasses.replace(short("none"), duration=0.5), preset, "cc2")
    truth = simulate_continuous_plant(result, preset)
    assert np.max(np.abs(truth - result.state)) < bound


def test_eso_estimates_the_true_total_disturbance():
    result = simulate(dataclasses.replace(short("none"), duration=1.4), "paper", "cc2")
    quiet = (result.t > 0.8) & (result.t < 1.4)
    error = np.abs(result.eso[quiet, :, 2] - result.total_disturbance[quiet])
    # measured max 0.004 on X, Y, Z, psi between the initial transient and the disturbance window
    assert np.all(error[:, [0, 1, 2, 5]].max(axis=0) < 0.05)


def test_progress_reports_and_meta():
    calls = []
    result = simulate(dataclasses.replace(short("none"), duration=0.2), get_preset("paper"), "adrc",
                      progress=lambda done, total: calls.append((done, total)))
    assert calls[-1] == (201, 201) and len(calls) > 50
    assert result.meta["preset"] == "paper" and result.meta["controller"] == "adrc"
