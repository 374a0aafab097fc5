"""The serialized-state format (pyfmu_build/state_format.py) on its own: plain data round trips bit for bit;
anything else, and any altered, truncated or foreign byte string, is a one-line StateError (property-based)."""

from __future__ import annotations

import math
import pickle
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pyfmu_build.state_format import (
    DIGEST_SIZE,
    HEADER_SIZE,
    MAGIC,
    MAX_DEPTH,
    StateError,
    decode,
    encode,
    plain_copy,
    read_state,
    write_state,
)

GUID = "{0123-test-guid}"
LAYOUT = [["x", "Real"], ["n", "Integer"], ["mode", "Enumeration"], ["on", "Boolean"], ["label", "String"]]
LAYOUT_BYTES = encode(LAYOUT)

scalars = (st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True, allow_infinity=True)
           | st.text(max_size=20) | st.binary(max_size=20))
hashable = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
                        lambda inner: st.tuples(inner, inner), max_leaves=4)
plain = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4) | st.tuples(inner, inner)
                     | st.dictionaries(hashable, inner, max_size=4), max_leaves=25)


def _same(a, b) -> bool:
    """Equal, type for type and bit for bit (NaN, -0.0)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return list(map(encode, a)) == list(map(encode, b)) and all(_same(a[k], v) for k, v in zip(a, b.values()))
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    return a == b


@given(plain)
def test_plain_data_round_trips_type_for_type_and_bit_for_bit(value):
    data = encode(value)
    assert _same(decode(data), value)
    assert _same(plain_copy(value), value)


@pytest.mark.parametrize("array", [
    np.arange(12.0).reshape(3, 4), np.array([math.nan, -0.0, math.inf]), np.zeros((0, 3)), np.array(2.5),
    np.arange(6, dtype=np.int32).reshape(2, 3).T, np.array([True, False]), np.array([1 + 2j], dtype=np.complex64),
    np.arange(4, dtype=">i8"),
])
def test_numpy_arrays_and_scalars_round_trip(array):
    back = decode(encode(array))
    assert type(back) is np.ndarray and back.dtype == array.dtype and back.shape == array.shape
    assert back.tobytes() == np.ascontiguousarray(array).tobytes() and back.flags.writeable
    scalar = array.reshape(-1)[0] if array.size else np.float64(1.5)
    again = decode(encode(scalar))
    assert type(again) is type(scalar) and again.tobytes() == scalar.tobytes()


@pytest.mark.parametrize("value, where", [
    ({"a": [1, object()]}, r"the value\['a'\]\[1\] holds a object"),
    ({"path": __import__("pathlib").Path("/tmp")}, r"the value\['path'\] holds a pathlib.PosixPath"),
    ([np.array(["text"])], r"the value\[0\] holds a numpy array of dtype '<U4'"),
    ({"o": np.array([None])}, "dtype '|O'"),
    ({1, 2}, "holds a set"),
    (np.ma.masked_array([1.0]), "an ndarray subclass"),
])
def test_what_is_not_plain_data_is_refused_naming_where(value, where):
    with pytest.raises(TypeError, match=where):
        encode(value)
    with pytest.raises(TypeError, match=where.replace("the value", "x")):
        plain_copy(value, "x")


def test_nesting_deeper_than_the_limit_is_refused_both_ways():
    deep = []
    for _ in range(MAX_DEPTH + 1):
        deep = [deep]
    with pytest.raises(TypeError, match="nests deeper"):
        encode(deep)
    data = b"l\x01\x00\x00\x00" * (MAX_DEPTH + 1) + b"N"
    with pytest.raises(StateError, match="nested deeper"):
        decode(data)


@pytest.mark.parametrize("data, reason", [
    (b"", "1 bytes announced, 0 left"),
    (b"x", "unknown tag b'x'"),
    (b"N\x00", "1 bytes after the end of the value"),
    (b"s\xff\xff\xff\x7fabc", "2147483647 bytes announced, 3 left"),
    (b"l\xff\xff\xff\xff", "4294967295 items announced, 0 bytes left"),
    (b"s\x02\x00\x00\x00\xff\xfe", "a string that is not UTF-8"),
    (b"d\x01\x00\x00\x00l\x00\x00\x00\x00N", "an unhashable dict key"),
    (b"d\x02\x00\x00\x00NNNN", "the dict key None twice"),
    (b"a\x03|O8\x00\x00", "dtype '|O8'"),
    (b"a\x03<f8\x01" + struct.pack("<QQ", 2, 8) + b"\x00" * 8, "with 8 bytes, not 16"),
    (b"I\x00\x00\x00\x00", "an integer of 0 bytes"),
    (pickle.dumps({"a": 1}), "unknown tag b'\\x80'"),
])
def test_malformed_encodings_are_one_line_state_errors(data, reason):
    with pytest.raises(StateError) as caught:
        decode(data)
    assert reason in str(caught.value) and "\n" not in str(caught.value)


@settings(max_examples=400, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=200))
def test_random_bytes_decode_to_plain_data_or_a_state_error(data):
    try:
        value = decode(data)
    except StateError:
        return
    plain_copy(value)  # whatever decoded is plain data


def _state() -> bytes:
    payload = {"values": [1.5, 3, "fast", True, "text"], "snapshot": {"v": np.arange(3.0), "k": [1, (2, None)]}}
    return write_state(GUID, LAYOUT_BYTES, payload)


def test_a_state_reads_back_and_names_each_thing_it_is_checked_for():
    data = _state()
    payload = {"values": [1.5, 3, "fast", True, "text"], "snapshot": {"v": np.arange(3.0), "k": [1, (2, None)]}}
    assert _same(read_state(data, GUID, LAYOUT, LAYOUT_BYTES), decode(encode(payload)))
    other_layout = [["x", "Real"], ["n", "Integer"], ["mode", "Enumeration"], ["on", "Boolean"], ["name", "String"]]
    cases = {
        b"": "not a serialized state of a pyfmu_build FMU (too short",
        data[:HEADER_SIZE + DIGEST_SIZE - 1]: "a truncated FMU state",
        b"PYFMUST1" + data[8:]: "format PYFMUST1, which embedded a pickle",
        b"GARBAGE!" + data[8:]: "do not start with PYFMUSTA",
        data[:8] + struct.pack("<I", 7) + data[12:]: "format version 7; this FMU reads version 1",
        data[:-1]: "its header announces",
        data + b"\x00": "its header announces",
        data[:40] + bytes([data[40] ^ 1]) + data[41:]: "checksum does not match",
    }
    for bad, reason in cases.items():
        with pytest.raises(StateError, match=reason.replace("(", r"\(")):
            read_state(bad, GUID, LAYOUT, LAYOUT_BYTES)
    with pytest.raises(StateError, match=r"belongs to the FMU with GUID \{0123-test-guid\}, not to this one \(\{x\}\)"):
        read_state(data, "{x}", LAYOUT, LAYOUT_BYTES)
    with pytest.raises(StateError, match=r"variable 4 is \['label', 'String'\] in the state and \['name', 'String'\]"):
        read_state(data, GUID, other_layout, encode(other_layout))


def test_every_single_bit_flip_of_a_state_is_refused():
    data = _state()
    for bit in range(8 * len(data)):
        flipped = bytearray(data)
        flipped[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(StateError):
            read_state(bytes(flipped), GUID, LAYOUT, LAYOUT_BYTES)


def test_every_truncation_of_a_state_is_refused():
    data = _state()
    for length in range(len(data)):
        with pytest.raises(StateError):
            read_state(data[:length], GUID, LAYOUT, LAYOUT_BYTES)


def test_a_pickle_with_a_valid_checksum_runs_no_code(tmp_path):
    marker = tmp_path / "ran"

    class Exploit:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    payload = pickle.dumps(Exploit())
    body = struct.pack("<8sIIIIQ", MAGIC, 1, 0, len(GUID), len(LAYOUT_BYTES), len(payload)) + GUID.encode() \
        + LAYOUT_BYTES + payload
    from pyfmu_build.state_format import _sha256
    data = body + _sha256(body).digest()
    with pytest.raises(StateError, match="unknown tag"):
        read_state(data, GUID, LAYOUT, LAYOUT_BYTES)
    assert not marker.exists()
    pickle.loads(payload)  # the same bytes given to pickle do run code: the test is sound
    assert marker.exists()


@settings(max_examples=300, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_random_changes_of_a_state_are_refused(data):
    original = _state()
    state = bytearray(original)
    for position in data.draw(st.sets(st.integers(0, len(state) - 1), min_size=1, max_size=4)):
        state[position] ^= data.draw(st.integers(1, 255))
    with pytest.raises(StateError):
        read_state(bytes(state), GUID, LAYOUT, LAYOUT_BYTES)
