"""FMU state get/set and serialize/deserialize reproduce the controller's and the plant's trajectories bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from quadrotor_fmu_support import initialise, open_fmu, refs
from reference_traces import DATA_DIR

from quav_ftc.cosim.regression import read_trace

H = 1e-3
CASES = {
    "FaultTolerantController": ("controller_cc2_paper", {"controller": "cc2"}),
    "QuadrotorPlant": ("plant_paper", {}),
}


def _run(slave, inputs, names, outputs, first, last):
    """Steps first..last-1 on the recorded inputs; the outputs after each step, as an array."""
    rows = []
    for k in range(first, last):
        slave.setReal(refs(slave, names), [float(inputs.columns[n][k]) for n in names])
        slave.doStep(k * H, H)
        rows.append(slave.getReal(refs(slave, outputs)))
    return np.array(rows)


@pytest.mark.parametrize("fmu", list(CASES))
def test_state_round_trips_reproduce_the_trajectory_bit_for_bit(unzipped_fmus, fmu):
    trace, strings = CASES[fmu]
    inputs = read_trace(DATA_DIR / f"{trace}_inputs.csv")
    outputs = read_trace(DATA_DIR / f"{trace}_reference.csv").names
    slave = open_fmu(unzipped_fmus[fmu])
    try:
        initialise(slave, strings=strings)
        _run(slave, inputs, inputs.names, outputs, 0, 100)
        saved = slave.getFMUstate()
        serialized = slave.serializeFMUstate(saved)
        first = _run(slave, inputs, inputs.names, outputs, 100, 250)
        slave.setFMUstate(saved)
        again = _run(slave, inputs, inputs.names, outputs, 100, 250)
        restored = slave.deSerializeFMUstate(serialized)
        slave.setFMUstate(restored)
        from_bytes = _run(slave, inputs, inputs.names, outputs, 100, 250)
        slave.freeFMUstate(saved)
        slave.freeFMUstate(restored)
    finally:
        slave.freeInstance()
    assert np.any(first != first[0])  # the trajectory moves
    np.testing.assert_array_equal(again, first)
    np.testing.assert_array_equal(from_bytes, first)


def test_serialized_state_restores_into_a_fresh_instance(unzipped_fmus):
    inputs = read_trace(DATA_DIR / "controller_cc2_paper_inputs.csv")
    outputs = read_trace(DATA_DIR / "controller_cc2_paper_reference.csv").names
    source = open_fmu(unzipped_fmus["FaultTolerantController"], "source")
    target = open_fmu(unzipped_fmus["FaultTolerantController"], "target")
    try:
        for slave in (source, target):
            initialise(slave)
        _run(source, inputs, inputs.names, outputs, 0, 60)
        state = source.getFMUstate()
        serialized = source.serializeFMUstate(state)
        source.freeFMUstate(state)
        expected = _run(source, inputs, inputs.names, outputs, 60, 120)
        moved = target.deSerializeFMUstate(serialized)
        target.setFMUstate(moved)
        target.freeFMUstate(moved)
        np.testing.assert_array_equal(_run(target, inputs, inputs.names, outputs, 60, 120), expected)
    finally:
        source.freeInstance()
        target.freeInstance()
