"""The batched rotor plant against the scalar RotorPlant run per run, bit for bit: held thrust, one advance
(state, accelerations, motor states) and the accelerations now, over a mixed batch (both saturation
policies, with and without motor lag, other airframes, every rotor fault form, saturating commands,
shared input columns), run-axis gathers, and runs fed inf/NaN that must not disturb the others."""

import dataclasses
import math
import sys

import numpy as np
import pytest

from quav_ftc.core.batch_rotors import BatchRotorPlant, _sum4
from quav_ftc.core.params import PlantParameters
from quav_ftc.core.plant import Plant
from quav_ftc.core.rotors import HEALTHY_ROTOR_INPUTS, RotorParameters, RotorPlant

RUNS = 400
DT = 0.001


def _airframe(rng, j):
    """Run j's (plant parameters, rotor parameters): both policies, lag or none, a few other airframes."""
    rotors = RotorParameters(saturation="clip" if j % 2 == 0 else "attitude_priority",
                             motor_time_constant=0.0 if j % 5 == 0 else 0.0136)
    params = PlantParameters()
    if j % 7 == 3:
        rotors = dataclasses.replace(rotors, arm_length=float(rng.uniform(0.15, 0.3)),
                                     max_rotor_speed=float(rng.uniform(800.0, 1200.0)))
        params = dataclasses.replace(params, M=float(rng.uniform(1.5, 3.0)), J3=float(rng.uniform(0.08, 0.15)))
    return params, rotors


def _rotor_inputs(rng, top):
    """8 rotor inputs, each rotor one of: healthy, loss of effectiveness, stuck, float, complete loss."""
    eta, stuck = [], []
    for _ in range(4):
        form = rng.integers(5)
        eta.append((1.0, float(rng.uniform(0.0, 1.0)), 1.0, 1.0, 0.0)[form])
        stuck.append((-1.0, -1.0, float(rng.uniform(0.0, top)), 0.0, -1.0)[form])
    return eta + stuck


def _batch(seed=1, runs=RUNS):
    """(scalar plants, x (12, runs), u (7, runs), rotor inputs (8, runs), F (6, runs)) at random."""
    rng = np.random.default_rng(seed)
    plants, x, u, ri, F = [], [], [], [], []
    for j in range(runs):
        plant = RotorPlant(*_airframe(rng, j))
        top = plant.rotors.max_thrust
        plant.set_state(rng.uniform(0.0, top, 4))
        plants.append(plant)
        x.append(np.concatenate([rng.normal(0.0, 5.0, 3), rng.uniform(-1.5, 1.5, 3), rng.normal(0.0, 2.0, 6)]))
        # U1 up to beyond 4 T_max and angular accelerations far beyond the rotors' torques: both policies saturate.
        scale = 5.0 if j % 3 == 0 else 300.0
        u.append(np.concatenate([[rng.uniform(-5.0, 60.0)], rng.normal(0.0, 3.0, 3), rng.normal(0.0, scale, 3)]))
        ri.append(_rotor_inputs(rng, top))
        F.append(rng.normal(0.0, 1.0, 6))
    return plants, *(np.array(a, dtype=float).T.copy() for a in (x, u, ri, F))


def _scalar_step(plant, x, u, ri, F, substeps):
    """One scalar sample: (held thrust, x_next, acc, motor after, accelerations now), or the exception."""
    held = plant.held_thrust(u, ri)
    now = plant.accelerations_now(x, u, ri, F)
    x_next, acc = plant.advance_fast_with_accelerations(x, u, ri, F, DT, substeps)
    return held, x_next, acc, plant.get_state(), now


def _columns(a, j):
    return a[:, j if a.shape[1] > 1 else 0].tolist()


def _expected(plants, x, u, ri, F, substeps):
    """The scalar results per run as (4, runs), (12, runs), (6, runs), (4, runs), (6, runs) arrays."""
    columns = [_scalar_step(p, x[:, j].tolist(), _columns(u, j), _columns(ri, j), _columns(F, j), substeps)
               for j, p in enumerate(plants)]
    return [np.array([c[i] for c in columns], dtype=float).T for i in range(5)]


def _batched(batch, x, u, ri, F, substeps):
    held = batch.held_thrust(u, ri)
    now = batch.accelerations_now(x, u, ri, F)
    x_next, acc = batch.advance(x, u, ri, F, DT, substeps)
    return [held, x_next, acc, batch.motor.copy(), now]


@pytest.mark.parametrize("substeps", [1, 2])
def test_one_sample_is_the_scalar_bit_for_bit(substeps):
    plants, x, u, ri, F = _batch()
    batch = BatchRotorPlant.from_plants(plants)
    assert batch.coupling == "rotors" and batch.runs == RUNS
    got = _batched(batch, x, u, ri, F, substeps)
    want = _expected(plants, x, u, ri, F, substeps)
    for name, g, w in zip(("held_thrust", "x_next", "acc", "motor", "accelerations_now"), got, want):
        assert g.shape == w.shape, name
        assert np.array_equal(g, w), f"{name}: {np.count_nonzero(g != w)} elements differ"
        assert np.all(np.isfinite(g)), name
    # The batch does saturate, under both policies, and sees every fault form.
    clip = np.array([p._clip for p in plants])
    tops = np.array([p._top for p in plants])
    commands = np.array([p.allocate(_columns(u, j)) for j, p in enumerate(plants)]).T
    for policy in (clip, ~clip):
        at_limit = (commands[:, policy] == 0.0) | (commands[:, policy] == tops[policy])
        assert at_limit.any(axis=0).mean() > 0.3
    assert (ri[4:] == 0.0).any() and (ri[4:] > 0.0).any() and (ri[:4] == 0.0).any()
    assert ((ri[:4] > 0.0) & (ri[:4] < 1.0)).any()


def test_several_samples_keep_the_motor_states_the_scalars():
    plants, x, u, ri, F = _batch(seed=2, runs=60)
    batch = BatchRotorPlant.from_plants(plants)
    for _ in range(5):
        want = _expected(plants, x, u, ri, F, 1)
        got = _batched(batch, x, u, ri, F, 1)
        for g, w in zip(got, want):
            assert np.array_equal(g, w)
        x = got[1]
    assert np.array_equal(batch.motor, np.array([p.get_state() for p in plants]).T)


def test_shared_columns_equal_their_broadcast():
    plants, x, u, ri, F = _batch(seed=3, runs=50)
    u1, ri1, F1 = u[:, :1].copy(), np.array([HEALTHY_ROTOR_INPUTS]).T, F[:, 4:5].copy()
    shared = _batched(BatchRotorPlant.from_plants(plants), x, u1, ri1, F1, 2)
    full = _batched(BatchRotorPlant.from_plants(plants), x, *(np.repeat(a, 50, axis=1) for a in (u1, ri1, F1)), 2)
    want = _expected(plants, x, u1, ri1, F1, 2)
    for s, f, w in zip(shared, full, want):
        assert np.array_equal(s, f) and np.array_equal(s, w)


def test_take_with_repeats_copies_runs_and_their_motor_states():
    plants, x, u, ri, F = _batch(seed=4, runs=30)
    batch = BatchRotorPlant.from_plants(plants)
    batch.advance(x, u, ri, F, DT, 1)  # motor states no longer the plants' initial ones
    index = np.array([5, 5, 0, 29, 5, 17])
    before = batch.motor.copy()
    batch.take(index)
    assert batch.runs == 6 and np.array_equal(batch.motor, before[:, index])
    assert batch.motor.flags.c_contiguous
    xs, us, ris, Fs = (a[:, index].copy() for a in (x, u, ri, F))
    got = _batched(batch, xs, us, ris, Fs, 2)
    # The scalar plants after that first sample, run per run (each repeated run its own copy).
    forks = []
    for j in index:
        p = RotorPlant(plants[j].params, plants[j].rotors)
        p.set_state(before[:, j])
        forks.append(p)
    for g, w in zip(got, _expected(forks, xs, us, ris, Fs, 2)):
        assert np.array_equal(g, w)
    # The three copies of run 5 evolved alike and independently of each other's storage.
    assert np.array_equal(batch.motor[:, 0], batch.motor[:, 1]) and np.array_equal(batch.motor[:, 0], batch.motor[:, 4])
    batch.set_run_state(1, [1.0, 2.0, 3.0, 4.0])
    assert batch.get_run_state(1) == [1.0, 2.0, 3.0, 4.0] and batch.get_run_state(0) != [1.0, 2.0, 3.0, 4.0]


def test_non_finite_runs_leave_the_others_bit_equal_and_signal_the_scalars_exception():
    plants, x, u, ri, F = _batch(seed=5, runs=40)
    clean = _batched(BatchRotorPlant.from_plants(plants), x, u, ri, F, 2)
    x, u = x.copy(), u.copy()
    x[3, 7] = math.inf  # an infinite angle: the scalar raises in its first stage
    x[4, 8] = math.nan  # NaN: the scalar propagates it without raising
    u[0, 9] = math.inf  # an infinite command
    x[5, 10], x[11, 10] = 1.797e308, 1.5e308  # finite, but the second stage's yaw overflows: raises there
    F[2, 11] = -math.inf
    batch = BatchRotorPlant.from_plants(plants)
    motor0 = batch.motor.copy()
    dirty = _batched(batch, x, u, ri, F, 2)
    touched = [7, 8, 9, 10, 11]
    others = np.setdiff1d(np.arange(40), touched)
    for c, d in zip(clean, dirty):
        assert np.array_equal(c[:, others], d[:, others])
    for j in touched:
        p = RotorPlant(plants[j].params, plants[j].rotors)
        p.set_state(motor0[:, j])
        args = (x[:, j].tolist(), u[:, j].tolist(), ri[:, j].tolist(), F[:, j].tolist())
        held = p.held_thrust(*args[1:3])
        assert np.array_equal(dirty[0][:, j], held, equal_nan=True)
        try:
            now = p.accelerations_now(*args)
        except ValueError:
            assert np.all(np.isnan(dirty[4][:, j]))
        else:
            assert np.array_equal(dirty[4][:, j], now, equal_nan=True)
        try:
            x_next, acc = p.advance_fast_with_accelerations(*args, DT, 2)
        except ValueError:
            # The documented signal: every output NaN, the motor state as it was.
            assert j in (7, 10)
            assert np.all(np.isnan(dirty[1][:, j])) and np.all(np.isnan(dirty[2][:, j]))
            assert np.array_equal(dirty[3][:, j], motor0[:, j])
        else:
            assert j not in (7, 10)
            assert np.array_equal(dirty[1][:, j], x_next, equal_nan=True)
            assert np.array_equal(dirty[2][:, j], acc, equal_nan=True)
            assert np.array_equal(dirty[3][:, j], p.get_state(), equal_nan=True)
            assert not np.all(np.isnan(dirty[1][:, j]))


def test_bad_inputs_are_refused_with_their_names():
    plants, x, u, ri, F = _batch(seed=6, runs=3)
    batch = BatchRotorPlant.from_plants(plants)
    with pytest.raises(ValueError, match="rotors coupling"):
        BatchRotorPlant.from_plants([plants[0], Plant(PlantParameters(), "rigid_body")])
    with pytest.raises(ValueError, match="at least one"):
        BatchRotorPlant.from_plants([])
    with pytest.raises(ValueError, match="input x"):
        batch.advance(x[:, :1], u, ri, F, DT)
    with pytest.raises(ValueError, match="input rotor_inputs"):
        batch.held_thrust(u, ri[:6])
    with pytest.raises(ValueError, match="input u"):
        batch.accelerations_now(x, u.astype(np.float32), ri, F)
    with pytest.raises(ValueError, match="dt"):
        batch.advance(x, u, ri, F, 0.0)
    with pytest.raises(ValueError, match="substeps"):
        batch.advance(x, u, ri, F, DT, 0)
    with pytest.raises(ValueError, match="4 finite"):
        batch.set_run_state(0, [1.0, math.nan, 1.0, 1.0])


def _python_sum(terms, compensated):
    """CPython's ``sum`` of floats from an integer 0 (bltinmodule.c): plain up to 3.11, Neumaier from 3.12."""
    s, c = 0.0 + terms[0], 0.0
    for x in terms[1:]:
        t = s + x
        if compensated:
            c += (s - t) + x if abs(s) >= abs(x) else (x - t) + s
        s = t
    return s + c if c and math.isfinite(c) else s


def _same(a, b):
    return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1.0, a) == math.copysign(1.0, b))


def test_sums_are_the_interpreters_sum_with_signed_zeros_and_specials():
    rng = np.random.default_rng(7)
    specials = [0.0, -0.0, math.inf, -math.inf, math.nan, 1e308, -1e308, 5e-324]
    terms = rng.uniform(-1.0, 1.0, (20000, 4)) * 10.0 ** rng.integers(-5, 6, (20000, 4))
    pick = rng.random((20000, 4)) < 0.05
    terms[pick] = rng.choice(specials, pick.sum())
    live = sys.version_info >= (3, 12)
    for row in terms.tolist():
        # The reference reproduces this interpreter's sum, so the other branch is pinned too.
        assert _same(_python_sum(row, live), sum(v for v in row))
        for compensated in (False, True):
            assert _same(_sum4(*row, compensated), _python_sum(row, compensated))
