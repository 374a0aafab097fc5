"""The batched core backend against the scalar reference simulator: a mixed batch (every controller,
several presets and couplings, fault forms, sensor faults and noise, B0 mismatch, initial errors) equals
the scalar runs bit for bit, diverging runs are reported exactly as the scalar simulator reports them and
do not disturb the others, and the compiled laws equal the scalar ones element by element."""

import dataclasses
import math

import numpy as np
import pytest

from quav_ftc.campaign.rows import scale_input_gains
from quav_ftc.core import laws
from quav_ftc.core.batch_controllers import BatchController
from quav_ftc.core.batch_laws import fhan, implicit_feedback
from quav_ftc.core.batch_simulator import RecordPool, batch_refusal, iter_batch, simulate_batch
from quav_ftc.core.controllers import make_controller
from quav_ftc.core.jit import kernel
from quav_ftc.core.params import FixedTimeFeedbackGains
from quav_ftc.core.presets import get_preset, with_gains
from quav_ftc.core.rotor_faults import RotorFault, RotorFaults
from quav_ftc.core.scenario import FaultProfile, Faults, TotalLoss
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.sensors import SensorFault, Sensors
from quav_ftc.core.simulator import DIVERGENCE_LIMITS, simulate
from quav_ftc.core.wind import DrydenWind

RESULT_ARRAYS = ("t", "state", "reference", "control", "effectiveness", "disturbance", "eso", "total_disturbance")
DURATION = 1.2


def _scenario(case="constant", **faults):
    base = paper_scenario(case)
    sc = dataclasses.replace(base, duration=DURATION,
                             disturbances=dataclasses.replace(base.disturbances, start=0.3, end=0.8))
    if faults:
        sc = dataclasses.replace(sc, faults=Faults(**faults))
    elif sc.faults.profiles:
        sc = dataclasses.replace(sc, faults=dataclasses.replace(sc.faults, onset=0.6))
    return sc


def _initial_error(sc, dz=0.3, dpsi=5.0):
    initial = dataclasses.replace(sc.initial, position_m=(sc.initial.position_m[0], sc.initial.position_m[1],
                                                          sc.initial.position_m[2] + dz),
                                  attitude_deg=(0.0, 0.0, sc.initial.attitude_deg[2] + dpsi))
    return dataclasses.replace(sc, initial=initial)


def _ozone_preset(base="paper"):
    """A psi ESO so fast that its estimate overflows while the bounded psi input keeps the plant sane:
    the scalar controller raises OverflowError at t = 0.026 s."""
    p = with_gains(get_preset(base), "eso", ("psi",), M1=1e4, N1=1e4)
    return dataclasses.replace(p, input_limits=(math.inf,) * 5 + (0.5,))


def _sensed(sc, seed=4):
    """``sc`` measured with noise, a bias, a delay and a frozen sensor."""
    return dataclasses.replace(sc, sensors=Sensors(seed=seed, faults=(
        SensorFault("Z", "noise", 0.002), SensorFault("X", "bias", 0.05, start=0.2, end=0.7),
        SensorFault("theta", "delay", 3, start=0.4), SensorFault("psi", "frozen", start=0.5, end=0.6))))


def _other_reference(sc):
    """``sc`` on a wider helix with a stronger disturbance: a run whose reference and disturbance are its own."""
    terms = {name: tuple(dataclasses.replace(term, amplitude=1.5 * term.amplitude) for term in channel)
             for name, channel in sc.disturbances.channels.items()}
    return dataclasses.replace(sc, reference_spec=dataclasses.replace(sc.reference_spec, radius=0.8),
                               disturbances=dataclasses.replace(sc.disturbances, channels=terms))


def mixed_runs():
    paper, rigid = get_preset("paper"), get_preset("rigid_body")
    ramp = {"onset": 0.5, "profiles": {"Z": FaultProfile(type="ramp", value=0.4, duration=0.3)}}
    sine = {"onset": 0.4, "profiles": {"X": FaultProfile(type="sine", base=0.6, amplitude=0.3, frequency=6.0,
                                                         time="since_onset")}}
    intermittent = {"onset": 0.5, "profiles": {"phi": FaultProfile(type="intermittent", value=0.3, period=0.2,
                                                                   duty=0.5)},
                    "losses": (TotalLoss(channel="theta", start=0.9, end=1.0),)}
    runs = []
    for controller in ("adrc", "cc1", "cc2"):
        runs += [(_scenario("none"), paper, controller),
                 (_scenario("time_varying"), paper, controller),
                 (_scenario(**ramp), scale_input_gains(paper, 1.4), controller),
                 (_initial_error(_scenario(**sine)), get_preset("paper_explicit"), controller),
                 (_scenario(**intermittent), get_preset("paper_unit_b0"), controller),
                 (_scenario("constant"), rigid, controller),
                 (_initial_error(_scenario("time_varying")), scale_input_gains(rigid, 0.7), controller),
                 (_scenario("constant"), get_preset("paper_input_gain_explicit"), controller),
                 (_sensed(_scenario("time_varying")), paper, controller),
                 (_sensed(_scenario("constant"), seed=9), rigid, controller),
                 (_other_reference(_scenario("constant")), paper, controller)]
    # Diverging runs: adrc with B0 assumed 20 times too small (|angular rate| > 1e5 rad/s), and an observer
    # whose estimate overflows inside the scalar controller (reported as its OverflowError).
    runs += [(_scenario("constant"), scale_input_gains(paper, 0.05), "adrc"),
             (_scenario("constant"), scale_input_gains(rigid, 0.05), "adrc"),
             (_scenario("constant"), _ozone_preset(), "cc2"),
             (_scenario("constant"), _ozone_preset(), "cc1")]
    return runs


def assert_same(reference, batched):
    """Bit for bit (the issue asks 1e-9 relative; the compiled kernels give the scalar arithmetic itself)."""
    assert batched.status == reference.status and batched.message == reference.message
    for name in RESULT_ARRAYS:
        a, b = getattr(reference, name), getattr(batched, name)
        assert a.shape == b.shape, name
        assert np.array_equal(a, b), (reference.meta["preset"], reference.meta["controller"], name)


@pytest.fixture(scope="module")
def mixed():
    runs = mixed_runs()
    return runs, simulate_batch(runs, fork=False)


def test_a_mixed_batch_equals_the_scalar_simulator_bit_for_bit(mixed):
    runs, batched = mixed
    statuses = []
    for (scenario, preset, controller), result in zip(runs, batched):
        reference = simulate(scenario, preset, controller)
        assert_same(reference, result)
        statuses.append(result.status)
    assert statuses.count("diverged") == 4 and statuses.count("ok") == len(runs) - 4


def test_diverging_runs_are_reported_as_the_scalar_simulator_reports_them(mixed):
    runs, batched = mixed
    messages = [r.message for r in batched[-4:]]
    assert messages[0].startswith("|angular rate| > 100000 rad/s at t=")
    assert messages[2] == messages[3] == "controller failed at t=0.026 s: (34, 'Numerical result out of range')"
    assert all(r.t.size == r.state.shape[0] == r.meta["samples"] for r in batched[-4:])


def test_a_diverging_run_does_not_disturb_the_others(mixed):
    runs, batched = mixed
    alone = simulate_batch(runs[:-4], fork=False)
    for a, b in zip(alone, batched[:-4]):
        for name in RESULT_ARRAYS:
            assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_bad_runs_get_the_exception_simulate_raises_and_the_rest_still_runs():
    good = (_scenario("constant"), get_preset("paper"), "cc2")
    sc = _scenario("constant")
    nan_start = (dataclasses.replace(sc, initial=dataclasses.replace(sc.initial, position_m=(math.nan, 0.0, 0.0))),
                 "paper", "cc2")
    unknown = (sc, "paper", "pid")
    outcomes = simulate_batch([good, nan_start, unknown])
    assert outcomes[0].status == "ok"
    for outcome, (scenario, preset, controller) in zip(outcomes[1:], [nan_start, unknown]):
        with pytest.raises(ValueError) as raised:
            simulate(scenario, preset, controller)
        assert isinstance(outcome, ValueError) and str(outcome) == str(raised.value)


def test_runs_the_batch_cannot_simulate_are_refused_with_the_reason():
    class Opaque:  # a scenario without the vectorised signal methods
        duration, sample_time, initial_state = 1.0, None, np.zeros(12)
    assert "no vectorised reference_trace" in batch_refusal(Opaque(), "paper")
    assert batch_refusal(_scenario(), "paper") == batch_refusal(_scenario(), "rotors") == ""
    with pytest.raises(ValueError, match="run 0: the scenario has no vectorised reference_trace"):
        simulate_batch([(Opaque(), "paper", "cc2")])


def _rotor_faulted(*faults, sensed=False):
    sc = dataclasses.replace(paper_scenario("none"), duration=DURATION, rotor_faults=RotorFaults(faults))
    return _sensed(sc) if sensed else sc


def test_the_rotors_coupling_equals_the_scalar_simulator_bit_for_bit():
    """Every rotor fault form, both saturation policies (presets rotors, rotors_paper), sensor faults on top, Dryden
    wind, every controller, and a run whose controller fails (an overflowing ESO)."""
    step = FaultProfile(type="step", value=0.5)
    cases = [_rotor_faulted(),
             _rotor_faulted(RotorFault(1, "effectiveness", onset=0.4, profile=step)),
             _rotor_faulted(RotorFault(2, "stuck", onset=0.3, thrust=2.0), sensed=True),
             _rotor_faulted(RotorFault(3, "float", onset=0.5, end=0.9)),
             _rotor_faulted(RotorFault(4, "loss", onset=0.2)),
             dataclasses.replace(_rotor_faulted(), wind=DrydenWind(seed=3, w20=7.716, start=0.2))]
    runs = [(sc, preset, controller) for controller in ("adrc", "cc1", "cc2") for preset in ("rotors", "rotors_paper")
            for sc in cases]
    runs.append((cases[1], _ozone_preset("rotors"), "cc2"))
    outcomes = simulate_batch(runs)
    for (scenario, preset, controller), batched in zip(runs, outcomes):
        reference = simulate(scenario, preset, controller)
        assert_same(reference, batched)
        np.testing.assert_array_equal(reference.rotor_thrust, batched.rotor_thrust)
    assert {o.status for o in outcomes} == {"ok", "diverged"}


@kernel
def _implicit_elementwise(xi1, xi2, dt, terms, guess, out):
    for i in range(xi1.size):
        out[i] = implicit_feedback(xi1[i], xi2[i], dt, terms, guess[i])


def test_the_implicit_law_equals_the_scalar_solver_element_by_element():
    rng = np.random.default_rng(5)
    n = 1200
    gains = FixedTimeFeedbackGains().time_scaled(1.0, input_gain=0.09)
    terms = laws._feedback_terms(gains)
    xi1 = rng.normal(0.0, 1.0, n) * 10.0 ** rng.uniform(-8, 1, n)
    xi2 = rng.normal(0.0, 1.0, n) * 10.0 ** rng.uniform(-8, 2, n)
    guess = rng.normal(0.0, 50.0, n)
    xi1[:5], xi2[5:10], guess[10:15] = 0.0, 0.0, 0.0  # zero arguments: the bracketed path
    xi1[15:18], xi2[15:18] = 0.0, 0.0
    batched = np.empty(n)
    _implicit_elementwise(xi1, xi2, 1e-3, np.array(terms), guess, batched)
    scalar = [laws.implicit_fixed_time_feedback(a, b, 1e-3, terms=terms, guess=g)
              for a, b, g in zip(xi1.tolist(), xi2.tolist(), guess.tolist())]
    # the warm start alone converges in at most 3 iterations: the others went through the bracketed solve
    assert sum(iterations > 3 for _, iterations in scalar) > 20
    np.testing.assert_array_equal(batched, [u for u, _ in scalar])


def test_fhan_equals_the_scalar_fhan_in_every_branch():
    rng = np.random.default_rng(3)
    r, h = 100.0, 0.01
    d = r * h * h
    x1 = np.concatenate([rng.normal(0, 0.05, 500), [d, -d, 0.0, 0.0, -h * 0.5, math.nan]])
    x2 = np.concatenate([rng.normal(0, 2.0, 500), [0.0, 0.0, d / h, 0.0, 50.0, 0.0]])
    batched = [fhan(a, b, r, h) for a, b in zip(x1.tolist(), x2.tolist())]
    scalar = [laws.fhan(a, b, r, h) for a, b in zip(x1.tolist(), x2.tolist())]
    np.testing.assert_array_equal(batched, scalar)


def test_the_batched_controller_is_the_scalar_controller_sample_by_sample():
    """Five samples of every kind against the scalar controllers, state in the scalar layout, and a taken run
    (a fork's copy) continuing as its source."""
    preset = get_preset("paper")
    sc = _scenario()
    x0 = sc.initial_state
    for kind in ("adrc", "cc1", "cc2"):
        controllers = [make_controller(kind, preset) for _ in range(3)]
        for i, c in enumerate(controllers):
            c.reset(x0 + 0.01 * i)
        batch = BatchController(controllers)
        assert batch.state.shape == (48, 3)
        record, fed, flag = np.empty((3, 5, 45)), np.empty((6, 3)), np.zeros(3, dtype=np.int64)
        alive, limits = np.ones(3, dtype=bool), np.array(DIVERGENCE_LIMITS)
        for k in range(5):
            x = np.array([x0 + 0.01 * i + 0.003 * k for i in range(3)]).T.copy()
            ref = sc.reference(k * preset.sample_time).reshape(1, 12)
            assert batch.sample(x, x, ref, alive, limits, record, k, fed, flag) == 0
            for i, c in enumerate(controllers):
                u, theta_d, phi_d, eso, fed_i = c.step(x[:, i].tolist(), ref.reshape(4, 3).tolist())
                assert record[i, k, 12:19].tolist() == u and record[i, k, 19:21].tolist() == [theta_d, phi_d]
                assert record[i, k, 21:39].tolist() == eso and fed[:, i].tolist() == fed_i
                np.testing.assert_array_equal(batch.state[:, i], c.get_state())
        batch.take([2, 0, 2])
        np.testing.assert_array_equal(batch.state, np.array([c.get_state() for c in controllers])[[2, 0, 2]].T)


def test_the_batch_equals_the_scalar_simulator_bit_for_bit_on_longer_runs():
    """4 s of both fault cases on both couplings, every controller, forked (whatever numpy's CPU dispatch: the
    kernels call the C library as the scalar core does)."""
    runs = [(dataclasses.replace(paper_scenario(case), duration=4.0), get_preset(preset), controller)
            for case in ("constant", "time_varying") for preset in ("paper", "rigid_body")
            for controller in ("adrc", "cc1", "cc2")]
    runs.append((runs[0][0], scale_input_gains(get_preset("paper"), 0.05), "adrc"))
    for (scenario, preset, controller), batched in zip(runs, simulate_batch(runs)):
        assert_same(simulate(scenario, preset, controller), batched)


def test_a_record_pool_is_reused_only_when_no_result_of_its_last_batch_is_alive():
    pool = RecordPool()
    runs = [(_scenario("constant"), "paper", controller) for controller in ("adrc", "cc2")]
    first = [outcome for _, outcome in iter_batch(runs, pool=pool)]
    kept = first[0].state.copy()
    second = [outcome for _, outcome in iter_batch(runs[::-1], pool=pool)]
    assert not np.shares_memory(first[0].state, second[0].state)
    np.testing.assert_array_equal(first[0].state, kept)  # the first batch's results are intact
    np.testing.assert_array_equal(second[1].state, kept)
    del first, second
    address = pool._buffers["record"].ctypes.data  # not the array: a reference to it would stop the reuse
    third = [outcome for _, outcome in iter_batch(runs, pool=pool)]
    assert third[0].state.base.ctypes.data == address
    np.testing.assert_array_equal(third[0].state, kept)
