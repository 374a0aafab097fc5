"""FMU state get/set and serialize/deserialize reproduce the trajectories bit for bit; a serialized state that is
not an intact one of the FMU (flipped bits, truncated, forged with a valid checksum) is refused and changes nothing."""

from __future__ import annotations

import random
import struct

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from quadrotor_fmu_support import initialise, open_fmu, refs
from reference_traces import DATA_DIR

from pyfmu_build.state_format import decode, write_state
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


# ---------------------------------------------------------------------------- untrusted serialized states
def _parts(data: bytes):
    """(guid, layout bytes, payload) of a serialized state (pyfmu_build/state_format.py)."""
    _, _, _, guid_length, layout_length, _ = struct.unpack_from("<8sIIIIQ", data)
    start = 32 + guid_length
    return data[32:start].decode(), data[start:start + layout_length], decode(data[start + layout_length:-32])


def _pair(unzipped_fmus, fmu):
    """A witness and a target (instantiated last: FMPy's logger proxy serves it) stepped alike over 60 steps, and
    the target's serialized state."""
    trace, strings = CASES[fmu]
    inputs = read_trace(DATA_DIR / f"{trace}_inputs.csv")
    outputs = read_trace(DATA_DIR / f"{trace}_reference.csv").names
    witness, target = open_fmu(unzipped_fmus[fmu], "witness"), open_fmu(unzipped_fmus[fmu], "target")
    for slave in (witness, target):
        initialise(slave, strings=strings)
        _run(slave, inputs, inputs.names, outputs, 0, 60)
    state = target.getFMUstate()
    data = target.serializeFMUstate(state)
    target.freeFMUstate(state)
    return witness, target, data, lambda slave: _run(slave, inputs, inputs.names, outputs, 60, 90)


def _refused(slave, call, *arguments) -> str:
    slave.logger.messages.clear()
    with pytest.raises(FMICallException):
        call(*arguments)
    (status, message), = slave.logger.messages
    assert status == 3 and "\n" not in message, message
    return message


@pytest.mark.parametrize("fmu", list(CASES))
def test_every_bit_flip_of_a_serialized_state_is_refused_and_the_instance_is_unchanged(unzipped_fmus, fmu):
    witness, target, data, more = _pair(unzipped_fmus, fmu)
    try:
        # the plant's state has about 18,000 bits, all flipped; the controller's about 76,000, a fixed sample of
        # 20,000 (every bit of the header, the GUID and the layout's start, the rest at random)
        bits = range(8 * len(data))
        if len(bits) > 20_000:
            rest = random.Random(7).sample(range(8 * 400, len(bits)), 20_000 - 8 * 400)
            bits = list(range(8 * 400)) + rest
        for bit in bits:
            flipped = bytearray(data)
            flipped[bit // 8] ^= 1 << (bit % 8)
            assert _refused(target, target.deSerializeFMUstate, bytes(flipped)).startswith("fmi2DeSerializeFMUstate: ")
        for length in range(0, len(data), 97):
            _refused(target, target.deSerializeFMUstate, data[:length])
        np.testing.assert_array_equal(more(target), more(witness))
    finally:
        witness.freeInstance()
        target.freeInstance()


@pytest.mark.parametrize("fmu, snapshot, reason", [
    ("QuadrotorPlant", {"state": [0.0] * 11}, "the QuadrotorPlant state is not 12 finite numbers"),
    ("QuadrotorPlant", {"state": [float("nan")] * 12}, "the QuadrotorPlant state is not 12 finite numbers"),
    ("QuadrotorPlant", {"_plant": None}, "the QuadrotorPlant snapshot is not {'state': [12 numbers]}"),
    ("FaultTolerantController", {"core": [0.0] * 47, "dt": 1e-3, "reset_pending": False},
     "the controller state is not 48 numbers"),
    ("FaultTolerantController", {"core": [0.0] * 48, "dt": -1.0, "reset_pending": False},
     "the controller's sample time -1.0 or reset flag False is invalid"),
    ("Scenario", {"warned": [1]}, "the Scenario snapshot is not {'warned': [messages]}"),
])
def test_a_forged_snapshot_with_a_valid_checksum_is_refused_and_nothing_changes(unzipped_fmus, fmu, snapshot, reason):
    if fmu == "Scenario":
        witness, target = open_fmu(unzipped_fmus[fmu], "witness"), open_fmu(unzipped_fmus[fmu], "target")
        for slave in (witness, target):
            initialise(slave)
        state = target.getFMUstate()
        data = target.serializeFMUstate(state)
        target.freeFMUstate(state)

        def more(slave):
            rows = []
            for k in range(20):
                slave.doStep(k * H, H)
                rows.append(slave.getReal(refs(slave, ["X_ref", "rho_X", "F_Z"])))
            return np.array(rows)
    else:
        witness, target, data, more = _pair(unzipped_fmus, fmu)
    try:
        guid, layout, payload = _parts(data)
        payload["snapshot"] = snapshot
        forged = target.deSerializeFMUstate(write_state(guid, layout, payload))  # plain data, a valid checksum
        message = _refused(target, target.setFMUstate, forged)
        assert message.startswith("fmi2SetFMUstate: the slave's restore refused the state (ValueError: ")
        assert reason in message and message.endswith("; nothing was changed")
        target.freeFMUstate(forged)
        np.testing.assert_array_equal(more(target), more(witness))  # not in the Error state, nothing moved
    finally:
        witness.freeInstance()
        target.freeInstance()


def test_a_scenario_state_round_trips_and_keeps_its_table(unzipped_fmus):
    scenario = open_fmu(unzipped_fmus["Scenario"])
    try:
        initialise(scenario, strings={"fault_case": "time_varying"})
        names = ["X_ref", "Z_ref_dot", "rho_phi", "F_Z"]
        for k in range(100):
            scenario.doStep(k * H, H)
        state = scenario.getFMUstate()
        data = scenario.serializeFMUstate(state)
        first = [scenario.getReal(refs(scenario, names)) for k in range(100, 150) if scenario.doStep(k * H, H) or 1]
        scenario.setFMUstate(state)
        again = [scenario.getReal(refs(scenario, names)) for k in range(100, 150) if scenario.doStep(k * H, H) or 1]
        restored = scenario.deSerializeFMUstate(data)
        scenario.setFMUstate(restored)
        from_bytes = [scenario.getReal(refs(scenario, names)) for k in range(100, 150)
                      if scenario.doStep(k * H, H) or 1]
        assert first == again == from_bytes
        _, _, payload = _parts(data)
        assert payload["snapshot"] == {"warned": []}  # the scenario itself is rebuilt from the parameters
        scenario.freeFMUstate(state)
        scenario.freeFMUstate(restored)
    finally:
        scenario.freeInstance()
