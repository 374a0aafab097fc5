"""Serialized FMU states from untrusted hands: whatever the bytes, fmi2DeSerializeFMUstate and fmi2SetFMUstate
accept only an intact state of this FMU, refuse anything else with one logged line, run no code from the bytes
and leave the instance as it was (its next steps equal those of an instance that never saw the bytes)."""

from __future__ import annotations

import pickle
import struct
from pathlib import Path

import pytest
from fmpy.fmi1 import FMICallException
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pyfmu_test_support import open_slave

from pyfmu_build import Real, Slave
from pyfmu_build.runtime import Instance
from pyfmu_build.state_format import decode, write_state

OUTPUTS = ("x0", "x1", "x2", "energy")
H = 1e-3


def _initialised(unzipped_dir, name="instance"):
    slave = open_slave(unzipped_dir, name)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave


def _run(slave, first, count):
    rows = []
    for n in range(first, first + count):
        slave.setReal([slave.vr[name] for name in ("u0", "u1", "u2")], [(n % 5) * 0.5, -0.25, 1.0])
        slave.doStep(n * H, H)
        rows.append(slave.getReal([slave.vr[name] for name in OUTPUTS]))
    return rows


def _parts(data: bytes):
    """(guid, layout bytes, payload) of a serialized state (the format of pyfmu_build/state_format.py)."""
    _, _, _, guid_length, layout_length, _ = struct.unpack_from("<8sIIIIQ", data)
    start = 32 + guid_length
    return data[32:start].decode(), data[start:start + layout_length], decode(data[start + layout_length:-32])


def _recrafted(data: bytes, change) -> bytes:
    """The state with ``change(payload)`` applied and a valid checksum: what a deliberate forger writes."""
    guid, layout, payload = _parts(data)
    change(payload)
    return write_state(guid, layout, payload)


@pytest.fixture
def pair(unzipped):
    """Two Oscillators run alike for 50 steps: ``target`` gets the bad bytes, ``witness`` does not; and a valid
    serialized state of ``target``."""
    # FMPy's logger proxy serves the instance instantiated last: the target, whose messages the tests read
    witness = _initialised(unzipped["Oscillators"], "witness")
    target = _initialised(unzipped["Oscillators"], "target")
    _run(target, 0, 50)
    _run(witness, 0, 50)
    state = target.getFMUstate()
    data = target.serializeFMUstate(state)
    target.freeFMUstate(state)
    target.recorder.messages.clear()
    yield target, witness, data
    for slave in (target, witness):
        slave.terminate()
        slave.freeInstance()


def _refused(slave, data: bytes) -> str:
    """The one line logged when ``data`` is refused (fails the test if it was accepted)."""
    slave.recorder.messages.clear()
    with pytest.raises(FMICallException):
        slave.deSerializeFMUstate(data)
    (status, category, message), = slave.recorder.messages
    assert (status, category) == (3, "logStatusError") and "\n" not in message, message
    assert message.startswith("fmi2DeSerializeFMUstate: "), message
    return message


def _unchanged(target, witness):
    assert _run(target, 50, 30) == _run(witness, 50, 30)


def test_every_single_bit_flip_is_refused_and_the_instance_is_unchanged(pair):
    target, witness, data = pair
    for bit in range(8 * len(data)):
        flipped = bytearray(data)
        flipped[bit // 8] ^= 1 << (bit % 8)
        _refused(target, bytes(flipped))
    _unchanged(target, witness)


def test_every_truncation_and_extension_is_refused(pair):
    target, witness, data = pair
    for length in range(len(data)):
        _refused(target, data[:length])
    assert "was truncated or extended" in _refused(target, data + b"\x00")
    _unchanged(target, witness)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(noise=st.binary(max_size=600), keep=st.integers(0, 64))
def test_random_bytes_are_refused(pair, noise, keep):
    target, _, data = pair
    _refused(target, data[:keep] + noise)  # from nothing up to a valid header followed by noise


def test_the_old_pickle_format_and_a_pickle_behind_a_valid_checksum_run_no_code(pair, tmp_path):
    target, witness, data = pair
    marker = tmp_path / "code_ran"

    class Exploit:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    exploit = pickle.dumps(("guid", Exploit()))
    old_format = b"PYFMUST1" + bytes(40) + struct.pack("<Q", len(exploit)) + exploit
    assert "format PYFMUST1, which embedded a pickle" in _refused(target, old_format)
    guid, layout, _ = _parts(data)
    body = struct.pack("<8sIIIIQ", b"PYFMUSTA", 1, 0, len(guid), len(layout), len(exploit)) + guid.encode() + layout \
        + exploit
    from pyfmu_build.state_format import _sha256
    assert "unknown tag" in _refused(target, body + _sha256(body).digest())
    assert not marker.exists()
    _unchanged(target, witness)


@pytest.mark.parametrize("change, reason", [
    (lambda p: p["values"].__setitem__(0, "text"), "the state's value of omega (Real) is 'text'"),
    (lambda p: p["values"].pop(), "the state holds 9 values, this FMU has 10 variables"),
    (lambda p: p.__setitem__("wrapper", [64, False, False, 0.0, 0.0]), "wrapper fields"),
    (lambda p: p.__setitem__("set_by_host", ["no_such_variable"]), "names no variables of this FMU"),
    (lambda p: p.pop("snapshot"), "is not the dict of"),
])
def test_a_forged_state_with_a_valid_checksum_but_wrong_contents_is_refused(pair, change, reason):
    target, witness, data = pair
    assert reason in _refused(target, _recrafted(data, change))
    _unchanged(target, witness)


@pytest.mark.parametrize("snapshot, reason", [
    ({"step": 1.0}, "the snapshot names 'step', which is not an attribute of the slave's own state"),
    ({"_pyfmu_log": []}, "the snapshot names '_pyfmu_log'"),
    ([1, 2], "the snapshot is list, not a dict of attributes"),
])
def test_a_forged_snapshot_is_refused_by_set_fmu_state_and_nothing_changes(pair, snapshot, reason):
    target, witness, data = pair
    state = target.deSerializeFMUstate(_recrafted(data, lambda payload: payload.__setitem__("snapshot", snapshot)))
    target.recorder.messages.clear()
    with pytest.raises(FMICallException):
        target.setFMUstate(state)
    (status, _, message), = target.recorder.messages
    assert status == 3 and "\n" not in message and message.startswith("fmi2SetFMUstate: the slave's restore refused")
    assert reason in message and message.endswith("nothing was changed")
    target.freeFMUstate(state)
    _unchanged(target, witness)  # not in the Error state: it steps on as if nothing happened


def test_a_state_of_another_fmu_is_refused_whether_bytes_or_pointer(unzipped):
    lag = open_slave(unzipped["Lag"])
    state = lag.getFMUstate()
    data = lag.serializeFMUstate(state)
    target = _initialised(unzipped["Oscillators"], "target")  # the last instantiated: its logger gets the messages
    _run(target, 0, 10)
    assert "belongs to the FMU with GUID" in _refused(target, data)
    target.recorder.messages.clear()
    with pytest.raises(FMICallException):
        target.setFMUstate(state)  # a pointer to another FMU's state: same C magic, another GUID
    assert "fmi2SetFMUstate: the FMU state belongs to the FMU with GUID" in target.recorder.text()
    lag.freeFMUstate(state)
    lag.freeInstance()
    _run(target, 10, 10)  # still stepping: neither refusal moved it to the Error state
    target.terminate()
    target.freeInstance()


def test_serialized_state_holds_the_numpy_state_and_restores_bit_for_bit_in_a_fresh_instance(unzipped, pair):
    _, witness, data = pair
    _, layout, payload = _parts(data)
    assert decode(layout)[0] == ["omega", "Real"]
    assert type(payload["snapshot"]["state"]).__name__ == "ndarray" and payload["snapshot"]["state"].shape == (2, 3)
    fresh = _initialised(unzipped["Oscillators"], "fresh")
    restored = fresh.deSerializeFMUstate(data)
    fresh.setFMUstate(restored)
    fresh.freeFMUstate(restored)
    assert _run(fresh, 50, 30) == _run(witness, 50, 30)
    fresh.terminate()
    fresh.freeInstance()


# ---------------------------------------------------------------------------- the runtime alone (no C side)
class _Holder(Slave):
    """Keeps a non-plain object when asked to."""

    y = Real(causality="output")
    counter = 0  # a plain class default an instance attribute shadows: still own state

    def setup(self, start_time):
        self.counter = 1
        self.samples = [1.0, (2, "three")]

    def step(self, time, step_size):
        self.counter += 1


class _Custom(_Holder):
    def snapshot(self):
        return {"handle": object()}


def _instance(slave_class):
    instance = Instance(slave_class, "/nonexistent", "unit", "{unit-guid}")
    assert instance.setup(0.0) is None
    return instance


def test_the_default_snapshot_copies_plain_attributes_and_refuses_others_naming_them():
    instance = _instance(_Holder)
    messages, state = instance.get_state()
    assert messages is None and state[-1] == {"counter": 1, "samples": [1.0, (2, "three")]}
    instance.step(0.0, 0.1)
    assert instance.set_state(state) is None and instance.slave.counter == 1
    messages, data = instance.serialize((state, (4, 0, 0, 0.0, 0.0)))
    messages, (restored, wrapper) = instance.deserialize(data)
    assert restored == state and wrapper == (4, False, False, 0.0, 0.0)
    instance.slave.path = Path("/tmp")
    (status, _, text), = instance.get_state()[0]
    assert status == 3 and "TypeError: attribute 'path' holds a pathlib.PosixPath, which an FMU state cannot hold" in text


def test_a_snapshot_that_is_not_plain_data_stays_in_memory_but_is_not_serialized():
    instance = _instance(_Custom)
    messages, state = instance.get_state()
    assert messages is None
    messages, data = instance.serialize((state, (4, 0, 0, 0.0, 0.0)))
    assert data is None
    (status, _, text), = messages
    assert status == 3 and text == ("serializing the FMU state: it cannot be serialized: the slave's snapshot()"
                                    "['handle'] holds a object, which an FMU state cannot hold (plain data only: "
                                    "None, bool, int, float, str, bytes, list, tuple, dict, numpy arrays and scalars)")
