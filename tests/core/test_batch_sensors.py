"""The batched measurement (quav_ftc/core/batch_sensors.py) against the scalar Measurement, bit for bit."""

import copy
import math

import numpy as np
import pytest

from quav_ftc.core.batch_sensors import TABLE_BYTES_PER_SAMPLE, BatchMeasurement
from quav_ftc.core.sensors import Measurement, SensorFault, Sensors

DT = 0.001
N = 300
T = np.arange(N) * DT

#: A mixed batch: every fault type, several noise seeds and delay depths, combinations, and None.
SENSORS = [
    None,
    Sensors(faults=(SensorFault("X", "bias", 0.1, start=0.05, end=0.2),)),
    Sensors(faults=(SensorFault("phi", "drift", 2.0, start=0.1),)),
    Sensors(seed=1, faults=(SensorFault("Z", "noise", 0.01),)),
    Sensors(seed=2, faults=(SensorFault("Z", "noise", 0.01),
                            SensorFault("psi_dot", "noise", 0.003, start=0.1, end=0.15))),
    Sensors(seed=3, faults=(SensorFault("X_dot", "noise", 0.02, start=0.03),)),
    None,
    Sensors(faults=(SensorFault("Y", "frozen", start=0.05, end=0.08), SensorFault("Y", "frozen", start=0.2))),
    Sensors(faults=(SensorFault("psi", "frozen"),)),  # frozen from sample 0: the first state alone
    Sensors(faults=(SensorFault("theta", "delay", 0, start=0.01),)),
    Sensors(faults=(SensorFault("theta", "delay", 1),)),
    Sensors(faults=(SensorFault("theta_dot", "delay", 3, start=0.02, end=0.1),)),
    Sensors(faults=(SensorFault("X", "delay", 17, start=0.05), SensorFault("X", "delay", 4, start=0.2))),
    Sensors(faults=(SensorFault("Z_dot", "delay", 400),)),  # deeper than the run: the first state repeated
    Sensors(seed=4, faults=(
        SensorFault("X", "delay", 5, start=0.02), SensorFault("X", "frozen", start=0.1, end=0.15),
        SensorFault("X", "noise", 0.01), SensorFault("X", "bias", -0.2, start=0.12),
        SensorFault("Y_dot", "drift", -1.0, start=0.0, end=0.25), SensorFault("phi_dot", "delay", 9, start=0.14),
        SensorFault("phi_dot", "frozen", start=0.13, end=0.16),
    )),
    Sensors(faults=(SensorFault("Z", "bias", 0.0),)),  # an all-zero trace still adds 0.0 (-0.0 -> +0.0)
    Sensors(seed=1, faults=(SensorFault("Z", "noise", 0.01),)),  # equal to run 3: shares its tables
    None,
]


def _scalars(sensors_list):
    return [None if s is None else Measurement(s, T, DT) for s in sensors_list]


def _states(seed, runs, n=N):
    """Random true states (n, 12, runs), with some -0.0, NaN and infinities."""
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, 12, runs))
    x[rng.random(x.shape) < 0.02] = -0.0
    x[rng.random(x.shape) < 0.002] = math.nan
    x[rng.random(x.shape) < 0.002] = -math.inf
    return x


def _scalar_measure(m, k, x):
    return np.array(x) if m is None else np.array(m.measure(k, x.tolist()))


def _bits_equal(a, b):
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def _assert_states_equal(batch, scalars):
    for j, m in enumerate(scalars):
        got = batch.get_run_state(j)
        if m is None:
            assert got is None
        else:
            assert _bits_equal(got, m.get_state()), j


def test_measure_equals_the_scalar_bit_for_bit_at_every_sample():
    scalars = _scalars(SENSORS)
    batch = BatchMeasurement.from_measurements(_scalars(SENSORS), N)
    xs = _states(0, len(SENSORS))
    for k in range(N):
        y = batch.measure(k, xs[k])
        for j, m in enumerate(scalars):
            assert _bits_equal(y[:, j], _scalar_measure(m, k, xs[k][:, j])), (k, j)
        if k % 37 == 0:
            _assert_states_equal(batch, scalars)
    _assert_states_equal(batch, scalars)


def test_the_simulator_rule_for_sample_0():
    """simulate measures sample 0 once for the reset and gives the controller that value at k = 0."""
    scalars = _scalars(SENSORS)
    batch = BatchMeasurement.from_measurements(_scalars(SENSORS), N)
    xs = _states(1, len(SENSORS))
    with pytest.raises(RuntimeError, match="measure_initial"):
        batch.sample(0, xs[0])
    measured0 = batch.measure_initial(xs[0])
    scalar0 = [_scalar_measure(m, 0, xs[0][:, j]) for j, m in enumerate(scalars)]
    assert _bits_equal(measured0, np.array(scalar0).T)
    for k in range(N):
        y = batch.sample(k, xs[k])
        for j, m in enumerate(scalars):
            expected = scalar0[j] if k == 0 else _scalar_measure(m, k, xs[k][:, j])
            assert _bits_equal(y[:, j], expected), (k, j)
    _assert_states_equal(batch, scalars)


@pytest.mark.parametrize("at", [0, 1, 150])
def test_take_with_repeats_continues_bit_equal(at):
    scalars = _scalars(SENSORS)
    batch = BatchMeasurement.from_measurements(_scalars(SENSORS), N)
    xs = _states(2, len(SENSORS))
    batch.measure_initial(xs[0])
    for j, m in enumerate(scalars):
        _scalar_measure(m, 0, xs[0][:, j])
    for k in range(1, at):
        batch.sample(k, xs[k])
        for j, m in enumerate(scalars):
            _scalar_measure(m, k, xs[k][:, j])
    # Forks: repeats, a dropped run, a reordering; the copies must not share their state.
    index = np.array([14, 14, 14, 0, 13, 12, 12, 7, 8, 3, 16, 15, 1, 2, 9, 10, 11, 4, 5, 6, 17])
    batch.take(index)
    scalars = [copy.deepcopy(scalars[j]) for j in index]
    _assert_states_equal(batch, scalars)
    xs = _states(3, index.size)
    for k in range(at, N):
        y = batch.sample(k, xs[k])
        if k == 0:
            continue  # measured0, gathered by take
        for j, m in enumerate(scalars):
            assert _bits_equal(y[:, j], _scalar_measure(m, k, xs[k][:, j])), (k, j)
    _assert_states_equal(batch, scalars)


def test_take_shares_tables_and_drops_unused_ones():
    sensors = [Sensors(seed=s, faults=(SensorFault("X", "noise", 0.01), SensorFault("Y", "frozen", start=0.1)))
               for s in range(3)]
    batch = BatchMeasurement.from_measurements(_scalars(sensors), N)
    one = BatchMeasurement.from_measurements(_scalars(sensors[:1]), N)
    per_run = one.nbytes - N * TABLE_BYTES_PER_SAMPLE
    # Three traces (the seeds differ) and one window table (the windows are equal).
    assert batch.nbytes == 3 * N * 12 * 8 + N * 12 + 3 * per_run
    batch.take([1, 1, 1, 1])
    assert batch.nbytes == N * TABLE_BYTES_PER_SAMPLE + 4 * per_run


def test_equal_sensor_models_are_stored_once():
    same = Sensors(seed=7, faults=(SensorFault("X", "noise", 0.01), SensorFault("theta_dot", "delay", 3)))
    ten = BatchMeasurement.from_measurements((Measurement(same, T, DT) for _ in range(10)), N)  # a generator
    one = BatchMeasurement.from_measurements(_scalars([same]), N)
    per_run = one.nbytes - N * TABLE_BYTES_PER_SAMPLE
    assert ten.nbytes == N * TABLE_BYTES_PER_SAMPLE + 10 * per_run
    assert per_run < 1000  # the delay line (5 rows), not the tables
    # Runs without sensor faults and an all-zero bias hold no tables.
    none = BatchMeasurement.from_measurements([None, Measurement(Sensors(faults=(SensorFault("X", "bias", 0.0),)),
                                                                 T, DT)], N)
    assert none.nbytes < 1000


def test_run_state_round_trip_and_continuation():
    scalars = _scalars(SENSORS)
    batch = BatchMeasurement.from_measurements(_scalars(SENSORS), N)
    xs = _states(4, len(SENSORS))
    for k in range(120):
        batch.measure(k, xs[k])
    states = [batch.get_run_state(j) for j in range(batch.runs)]
    # A fresh batch set from those states continues as the scalars set from them.
    other = BatchMeasurement.from_measurements(_scalars(SENSORS), N)
    for j, (m, s) in enumerate(zip(scalars, states)):
        other.set_run_state(j, s)
        if m is not None:
            m.set_state(s)
    _assert_states_equal(other, scalars)
    for k in range(120, N):
        y = other.measure(k, np.asfortranarray(xs[k]))  # any memory layout
        for j, m in enumerate(scalars):
            assert _bits_equal(y[:, j], _scalar_measure(m, k, xs[k][:, j])), (k, j)


def test_from_measurements_continues_a_used_scalar():
    sensors = Sensors(faults=(SensorFault("X", "delay", 6), SensorFault("Y", "frozen", start=0.01)))
    scalar = Measurement(sensors, T, DT)
    xs = _states(5, 1)
    for k in range(40):
        scalar.measure(k, xs[k][:, 0].tolist())
    batch = BatchMeasurement.from_measurements([copy.deepcopy(scalar)], N)
    assert _bits_equal(batch.get_run_state(0), scalar.get_state())
    for k in range(40, 80):
        assert _bits_equal(batch.measure(k, xs[k])[:, 0], _scalar_measure(scalar, k, xs[k][:, 0]))


def test_bad_input_is_refused():
    batch = BatchMeasurement.from_measurements(_scalars(SENSORS[:3]), N)
    with pytest.raises(IndexError, match="sample 300"):
        batch.measure(N, np.zeros((12, 3)))
    with pytest.raises(IndexError, match="sample -1"):
        batch.measure(-1, np.zeros((12, 3)))
    with pytest.raises(ValueError, match="shape"):
        batch.measure(0, np.zeros((12, 2)))
    with pytest.raises(ValueError, match="run 0: the measurement has 300 samples, the batch 299"):
        BatchMeasurement.from_measurements(_scalars(SENSORS[1:2]), N - 1)
    with pytest.raises(ValueError, match="run 1: a measurement must be"):
        BatchMeasurement.from_measurements([None, SENSORS[1]], N)
    with pytest.raises(ValueError, match="wrong layout"):
        batch.set_run_state(1, [2.0] + [0.0] * 12)
    with pytest.raises(ValueError, match="wrong layout"):
        batch.set_run_state(1, [math.nan] + [0.0] * 12)
    with pytest.raises(ValueError, match="wrong layout"):
        batch.set_run_state(1, [3.0] + [0.0] * 48)  # deeper than the run's delay line (2)
    with pytest.raises(ValueError, match="no measurement"):
        batch.set_run_state(0, [0.0] + [math.nan] * 12)
    with pytest.raises(ValueError, match="cannot be None"):
        batch.set_run_state(1, None)
    with pytest.raises(IndexError):
        batch.take([3])


def test_an_empty_batch():
    batch = BatchMeasurement.from_measurements([], N)
    assert batch.measure(0, np.zeros((12, 0))).shape == (12, 0)
    batch.take([])
    assert batch.runs == 0
    # A grid of no samples: nothing to measure, nothing stored.
    empty = Measurement(SENSORS[14], T[:0], DT)
    batch = BatchMeasurement.from_measurements([empty, None], 0)
    assert _bits_equal(batch.get_run_state(0), empty.get_state())
    with pytest.raises(IndexError):
        batch.measure(0, np.zeros((12, 2)))
