"""The serialized FMU state: a versioned, self-describing binary format of plain data (no pickle).

``fmi2SerializeFMUstate`` writes, and ``fmi2DeSerializeFMUstate`` reads, these bytes (all numbers
little-endian)::

    offset  size  field
    0       8     magic b"PYFMUSTA"
    8       4     format version (FORMAT_VERSION)
    12      4     flags (0)
    16      4     g: length of the GUID
    20      4     l: length of the layout
    24      8     p: length of the payload
    32      g     the FMU's GUID (UTF-8)
    32+g    l     the layout: the slave's variables as a tagged list of [FMI name, type] pairs
    32+g+l  p     the payload: a tagged dict of plain data (the variable values, what the wrapper keeps,
                  the slave's snapshot())
    end-32  32    SHA-256 of every byte before it

Reading checks, in this order and before anything is decoded: the length (at least a header and a
checksum), the magic, the version, the flags, that the three lengths add up to the size, the
checksum, the GUID and the layout. Only then is the payload decoded, by a decoder that builds
nothing but plain data: ``None``, ``bool``, ``int``, ``float``, ``str``, ``bytes``, ``list``,
``tuple``, ``dict`` of these, and numpy arrays and scalars of the numeric dtypes (dtype, shape and
raw bytes; numpy is never imported here: an array needs the numpy the slave already loaded). Every
length is checked against the bytes that remain before it is used, nesting is bounded, and the
payload must be consumed exactly. Anything else is a :class:`StateError` with a one-line reason.

The tag of each value is one byte: ``N`` None, ``T``/``F`` booleans, ``i`` a 64-bit integer, ``I`` a
larger integer (u32 length + two's-complement bytes), ``f`` a float64 (bit for bit: NaN payloads and
-0.0 survive), ``s`` a str and ``b`` bytes (u32 length + bytes), ``l`` list, ``t`` tuple (u32 count +
items), ``d`` dict (u32 count + key, value pairs; keys hashable, none repeated), ``a`` a numpy array
(u8 dtype length, dtype such as ``<f8``, u8 ndim, ndim u64 dimensions, u64 byte count, C-order
bytes), ``g`` a numpy scalar (dtype, then itemsize bytes).

The checksum detects any accidental change (every single-bit flip, every truncation); it is not a
signature. A deliberately edited state with a recomputed checksum still decodes into plain data
only, and each slave's ``restore`` validates what it takes from it.

This module uses the standard library only (it is bundled into every FMU).
"""

from __future__ import annotations

import struct
import sys

try:  # the C implementation without OpenSSL: hashlib would pull libcrypto into standalone FMUs
    from _sha256 import sha256 as _sha256  # CPython <= 3.11
except ImportError:  # pragma: no cover - other versions
    try:
        from _sha2 import sha256 as _sha256  # CPython >= 3.12
    except ImportError:
        from hashlib import sha256 as _sha256

MAGIC = b"PYFMUSTA"
#: The format this module writes and the only one it reads.
FORMAT_VERSION = 1
#: The magic of the format before version 1 (a C header followed by a pickle), refused by name.
OLD_MAGIC = b"PYFMUST1"
_HEADER = struct.Struct("<8sIIIIQ")
HEADER_SIZE = _HEADER.size
DIGEST_SIZE = 32
#: Deepest nesting of containers a state may have.
MAX_DEPTH = 64
#: Longest integer (bytes) of the ``I`` tag.
MAX_INT_BYTES = 1024
#: The numpy dtypes a state may hold (byte order and code; no object, string or structured dtypes).
NUMPY_DTYPES = frozenset(
    ["|b1", "|i1", "|u1"]
    + [f"{order}{kind}{size}" for order in "<>" for kind in "iu" for size in (2, 4, 8)]
    + [f"{order}f{size}" for order in "<>" for size in (2, 4, 8)]
    + [f"{order}c{size}" for order in "<>" for size in (8, 16)])
_MAX_NDIM = 32

_U8 = struct.Struct("<B")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_I64 = struct.Struct("<q")
_F64 = struct.Struct("<d")


class StateError(ValueError):
    """A serialized FMU state that cannot be restored; the message is one line and says why."""


# ---------------------------------------------------------------------------- plain data
def _numpy():
    """The numpy module if the process has loaded it (never imported here), else None."""
    return sys.modules.get("numpy")


def describe(value) -> str:
    """``a Foo`` for messages about a value that is not plain data."""
    kind = type(value)
    module = kind.__module__
    return f"a {kind.__qualname__}" if module == "builtins" else f"a {module}.{kind.__qualname__}"


def _numpy_kind(value):
    """'array' or 'scalar' for a numpy value of an allowed dtype, None for anything that is not numpy;
    TypeError for numpy values of other dtypes or array subclasses."""
    np = _numpy()
    if np is None:
        return None
    if isinstance(value, np.ndarray):
        if type(value) is not np.ndarray:
            raise TypeError(f"holds {describe(value)} (an ndarray subclass); only plain numpy arrays are allowed")
        if value.dtype.str not in NUMPY_DTYPES:
            raise TypeError(f"holds a numpy array of dtype {value.dtype.str!r}; allowed are the numeric dtypes")
        return "array"
    if isinstance(value, np.generic):
        if value.dtype.str not in NUMPY_DTYPES:
            raise TypeError(f"holds a numpy scalar of dtype {value.dtype.str!r}; allowed are the numeric dtypes")
        return "scalar"
    return None


_IMMUTABLE = (type(None), bool, int, float, str, bytes)


def plain_copy(value, path: str = "the value", depth: int = 0):
    """A copy of ``value`` made of plain data (see the module docstring), sharing only immutable parts.

    TypeError naming ``path`` (e.g. ``snapshot['_state']``) for anything else: an FMU state holds
    plain data only.
    """
    kind = type(value)
    if kind in _IMMUTABLE:
        return value
    if depth >= MAX_DEPTH:
        raise TypeError(f"{path} nests deeper than {MAX_DEPTH} levels")
    if kind is list or kind is tuple:
        items = [plain_copy(item, f"{path}[{index}]", depth + 1) for index, item in enumerate(value)]
        return items if kind is list else tuple(items)
    if kind is dict:
        copied = {}
        for key, item in value.items():
            copied[plain_copy(key, f"a key of {path}", depth + 1)] = plain_copy(item, f"{path}[{key!r}]", depth + 1)
        return copied
    try:
        numpy_kind = _numpy_kind(value)
    except TypeError as exc:
        raise TypeError(f"{path} {exc}") from None
    if numpy_kind == "array":
        return value.copy()
    if numpy_kind == "scalar":
        return value
    raise TypeError(f"{path} holds {describe(value)}, which an FMU state cannot hold (plain data only: None, bool, "
                    "int, float, str, bytes, list, tuple, dict, numpy arrays and scalars)")


# ---------------------------------------------------------------------------- encoding
def encode(value) -> bytes:
    """The tagged encoding of plain data ``value``; TypeError (naming where) for anything else."""
    out = bytearray()
    _encode(value, out, "the value", 0)
    return bytes(out)


def _encode(value, out: bytearray, path: str, depth: int) -> None:
    kind = type(value)
    if value is None:
        out += b"N"
    elif kind is bool:
        out += b"T" if value else b"F"
    elif kind is int:
        if -(1 << 63) <= value < (1 << 63):
            out += b"i" + _I64.pack(value)
        else:
            size = (value.bit_length() + 8) // 8  # room for the sign bit
            if size > MAX_INT_BYTES:
                raise TypeError(f"{path} is an integer of more than {MAX_INT_BYTES} bytes")
            out += b"I" + _U32.pack(size) + value.to_bytes(size, "little", signed=True)
    elif kind is float:
        out += b"f" + _F64.pack(value)
    elif kind is str:
        data = value.encode("utf-8")
        out += b"s" + _U32.pack(len(data)) + data
    elif kind is bytes:
        out += b"b" + _U32.pack(len(value)) + value
    elif kind is list or kind is tuple or kind is dict:
        if depth >= MAX_DEPTH:
            raise TypeError(f"{path} nests deeper than {MAX_DEPTH} levels")
        if kind is dict:
            out += b"d" + _U32.pack(len(value))
            for key, item in value.items():
                _encode(key, out, f"a key of {path}", depth + 1)
                _encode(item, out, f"{path}[{key!r}]", depth + 1)
        else:
            out += (b"l" if kind is list else b"t") + _U32.pack(len(value))
            for index, item in enumerate(value):
                _encode(item, out, f"{path}[{index}]", depth + 1)
    else:
        try:
            numpy_kind = _numpy_kind(value)
        except TypeError as exc:
            raise TypeError(f"{path} {exc}") from None
        if numpy_kind is None:
            raise TypeError(f"{path} holds {describe(value)}, which an FMU state cannot hold (plain data only: None, "
                            "bool, int, float, str, bytes, list, tuple, dict, numpy arrays and scalars)")
        dtype = value.dtype.str.encode("ascii")
        if numpy_kind == "scalar":
            out += b"g" + _U8.pack(len(dtype)) + dtype + value.tobytes()
            return
        if value.ndim > _MAX_NDIM:
            raise TypeError(f"{path} is an array of more than {_MAX_NDIM} dimensions")
        data = value.tobytes(order="C")
        out += b"a" + _U8.pack(len(dtype)) + dtype + _U8.pack(value.ndim)
        for size in value.shape:
            out += _U64.pack(size)
        out += _U64.pack(len(data)) + data


# ---------------------------------------------------------------------------- decoding
class _Reader:
    """Strict reader of a tagged encoding: every length checked before use."""

    __slots__ = ("data", "position", "what")

    def __init__(self, data: bytes, what: str):
        self.data = data
        self.position = 0
        self.what = what

    def fail(self, reason: str):
        raise StateError(f"its {self.what} is malformed at byte {self.position}: {reason}")

    def take(self, count: int) -> bytes:
        end = self.position + count
        if count < 0 or end > len(self.data):
            self.fail(f"{count} bytes announced, {len(self.data) - self.position} left")
        chunk = self.data[self.position:end]
        self.position = end
        return chunk

    def unpack(self, layout: struct.Struct):
        return layout.unpack(self.take(layout.size))[0]

    def count(self) -> int:
        """A u32 item count, at most the bytes left (each item takes one byte at least)."""
        count = self.unpack(_U32)
        if count > len(self.data) - self.position:
            self.fail(f"{count} items announced, {len(self.data) - self.position} bytes left")
        return count

    def value(self, depth: int = 0):
        tag = self.take(1)
        if tag == b"N":
            return None
        if tag == b"T":
            return True
        if tag == b"F":
            return False
        if tag == b"i":
            return self.unpack(_I64)
        if tag == b"f":
            return self.unpack(_F64)
        if tag == b"s":
            data = self.take(self.unpack(_U32))
            try:
                return data.decode("utf-8")
            except UnicodeDecodeError:
                self.fail("a string that is not UTF-8")
        if tag == b"b":
            return bytes(self.take(self.unpack(_U32)))
        if tag == b"I":
            size = self.unpack(_U32)
            if not 0 < size <= MAX_INT_BYTES:
                self.fail(f"an integer of {size} bytes")
            return int.from_bytes(self.take(size), "little", signed=True)
        if tag in (b"l", b"t", b"d"):
            if depth >= MAX_DEPTH:
                self.fail(f"nested deeper than {MAX_DEPTH} levels")
            count = self.count()
            if tag == b"d":
                result = {}
                for _ in range(count):
                    key = self.value(depth + 1)
                    try:
                        known = key in result
                    except TypeError:
                        self.fail(f"an unhashable dict key ({type(key).__name__})")
                    if known:
                        self.fail(f"the dict key {key!r} twice")
                    result[key] = self.value(depth + 1)
                return result
            items = [self.value(depth + 1) for _ in range(count)]
            return items if tag == b"l" else tuple(items)
        if tag in (b"a", b"g"):
            return self.numpy_value(tag)
        self.position -= 1
        self.fail(f"unknown tag {tag!r}")

    def numpy_value(self, tag: bytes):
        dtype = bytes(self.take(self.unpack(_U8)))
        text = dtype.decode("ascii", "replace")
        if text not in NUMPY_DTYPES:
            self.fail(f"a numpy value of dtype {text!r}, which a state may not hold")
        itemsize = int(text[2:])
        if tag == b"g":
            data = bytes(self.take(itemsize))
            return self.numpy_module().frombuffer(data, dtype=text)[0]
        ndim = self.unpack(_U8)
        if ndim > _MAX_NDIM:
            self.fail(f"an array of {ndim} dimensions")
        shape = tuple(self.unpack(_U64) for _ in range(ndim))
        nbytes = self.unpack(_U64)
        expected = itemsize
        for size in shape:
            expected *= size
        if nbytes != expected:
            self.fail(f"an array of shape {shape} and dtype {text} with {nbytes} bytes, not {expected}")
        data = bytes(self.take(nbytes))
        return self.numpy_module().frombuffer(data, dtype=text).reshape(shape).copy()

    def numpy_module(self):
        np = _numpy()
        if np is None:
            self.fail("a numpy value, but this process has not loaded numpy (the slave does not use it)")
        return np


def decode(data: bytes, what: str = "payload"):
    """Plain data from :func:`encode`'s bytes; StateError (one line) for anything else."""
    reader = _Reader(data, what)
    value = reader.value()
    if reader.position != len(data):
        reader.fail(f"{len(data) - reader.position} bytes after the end of the value")
    return value


# ---------------------------------------------------------------------------- the whole state
def write_state(guid: str, layout_bytes: bytes, payload) -> bytes:
    """The serialized state of an FMU with ``guid`` and the layout ``layout_bytes`` (:func:`encode` of the
    layout) holding ``payload`` (plain data); TypeError naming what is not plain data."""
    guid_bytes = guid.encode("utf-8")
    payload_bytes = encode(payload)
    body = _HEADER.pack(MAGIC, FORMAT_VERSION, 0, len(guid_bytes), len(layout_bytes), len(payload_bytes)) \
        + guid_bytes + layout_bytes + payload_bytes
    return body + _sha256(body).digest()


def read_state(data: bytes, guid: str, layout, layout_bytes: bytes):
    """The payload of serialized state ``data``, checked to be a state of this FMU; StateError otherwise.

    ``layout`` is this FMU's layout (a list of ``[name, type]``) and ``layout_bytes`` its encoding.
    """
    size = len(data)
    if size < HEADER_SIZE + DIGEST_SIZE:
        if data[:len(MAGIC)] == MAGIC:
            raise StateError(f"the {size} bytes are a truncated FMU state (a state has at least "
                             f"{HEADER_SIZE + DIGEST_SIZE} bytes)")
        raise StateError(f"the {size} bytes are not a serialized state of a pyfmu_build FMU (too short for one)")
    magic, version, flags, guid_length, layout_length, payload_length = _HEADER.unpack_from(data)
    if magic != MAGIC:
        if magic == OLD_MAGIC:
            raise StateError("the bytes are an FMU state of an older pyfmu_build (format PYFMUST1, which embedded a "
                             "pickle); this FMU does not read it: save the state again with this FMU")
        raise StateError(f"the {size} bytes are not a serialized state of a pyfmu_build FMU (they do not start "
                         f"with {MAGIC.decode()})")
    if version != FORMAT_VERSION:
        raise StateError(f"the state has format version {version}; this FMU reads version {FORMAT_VERSION}")
    if flags != 0:
        raise StateError(f"the state has unknown flags {flags:#x}")
    expected = HEADER_SIZE + guid_length + layout_length + payload_length + DIGEST_SIZE
    if expected != size:
        raise StateError(f"the state is {size} bytes but its header announces {expected}: it was truncated or "
                         "extended")
    body = data[:-DIGEST_SIZE]
    if _sha256(body).digest() != data[-DIGEST_SIZE:]:
        raise StateError("the state's SHA-256 checksum does not match its bytes: they were altered after "
                         "fmi2SerializeFMUstate wrote them")
    start = HEADER_SIZE
    try:
        state_guid = body[start:start + guid_length].decode("utf-8")
    except UnicodeDecodeError:
        raise StateError("the state's GUID is not UTF-8") from None
    if state_guid != guid:
        raise StateError(f"the serialized FMU state belongs to the FMU with GUID {state_guid}, not to this one "
                         f"({guid})")
    start += guid_length
    state_layout = body[start:start + layout_length]
    if state_layout != layout_bytes:
        raise StateError(f"the state's variables differ from this FMU's: {_layout_difference(state_layout, layout)}")
    start += layout_length
    return decode(body[start:], "payload")


def _layout_difference(state_layout: bytes, layout) -> str:
    try:
        theirs = decode(state_layout, "layout")
    except StateError as exc:
        return str(exc)
    if not isinstance(theirs, list):
        return f"its layout is {describe(theirs)}, not a list"
    for index, (mine, other) in enumerate(zip(layout, theirs)):
        if list(mine) != other:
            return f"variable {index} is {other!r} in the state and {list(mine)!r} here"
    return f"the state has {len(theirs)} variables, this FMU {len(layout)}"
