"""The Python side of one FMU instance, driven by the C wrapper (pyfmu_build/c/).

Protocol with the C side
------------------------
- The C side reads, once, ``keys`` (attribute name per value reference), ``types`` (bytes: 0 Real,
  1 Integer or Enumeration, 2 Boolean, 3 String per value reference), ``enumerations`` (per value
  reference None, or for an Enumeration ``(items, values, text)``: the item names in value order, a
  dict item name -> value, and the text its messages quote), ``settable`` (bytes: SET_* bits of
  :mod:`pyfmu_build.variables`), ``step_written`` (bytes: 1 where a step may change the
  variable, :attr:`~pyfmu_build.variables.Variable.changes_in_step`), ``names`` (FMI names, for
  messages), ``can_get_and_set_state``, for Model Exchange ``continuous_states`` and ``state_derivatives``
  (the value references of the states and of their derivatives, in state order); and ``namespace``, the
  slave's ``__dict__`` (again after ``reset``). It keeps the Real/Integer/Boolean values in C arrays and writes
  the ones the host set into ``namespace`` before calling in (an Enumeration's value as its item name, read back
  through ``values``). After ``step`` it reads back only the
  ``step_written`` variables, after ``derivatives`` (Model Exchange) those but the states; after every
  other method (setup, terminate, reset, set_state) all.
- Before calling in, the C side also passes the value references the host set (any type) in the
  states Instantiated and InitializationMode since it last called in, to ``record_set_by_host``:
  the slave's :meth:`~pyfmu_build.slave.Slave.set_by_host`. A reset starts a fresh record; the
  FMU state holds it.
- Every method returns ``None`` when the call succeeded with nothing to log, otherwise a list of
  ``(fmi2Status, category, message)``; methods producing a value return ``(messages, value)``.
  No exception leaves these methods: a slave's exception becomes an fmi2Error (fmi2Fatal when the
  instance can no longer be trusted) message carrying the traceback. A ``KeyboardInterrupt`` is
  the message ``(fmi2Error, INTERRUPTED, "... interrupted ...")``: the C side logs it as
  ``logStatusError`` and, once the FMI call has logged everything, raises the interrupt again in
  the host (``PyErr_SetInterrupt``: a Python host's main thread gets its ``KeyboardInterrupt`` right
  after the call returns; in a C host, where Python handles no signals, nothing more happens).
- FMU states: ``get_state()`` gives a tuple ``(guid, values, set_up, set_by_host, snapshot)`` (the
  variable values in value-reference order as the slave holds them, no copies: they are scalars;
  ``snapshot`` as :meth:`~pyfmu_build.slave.Slave.snapshot` returned it). ``serialize((state,
  wrapper))`` writes it and the C side's ``wrapper`` fields ``(fmi state, terminate_requested,
  dirty, time, last_successful_time)`` in the format of :mod:`pyfmu_build.state_format`;
  ``deserialize(data)`` checks everything and returns ``(state, wrapper)``. ``set_state`` restores
  the values, then calls the slave's ``restore``; if that fails, the slave's ``__dict__`` and its
  ``set_by_host`` record are put back as they were and the reason is one fmi2Error line.
"""

from __future__ import annotations

import operator
import sys
import traceback
from pathlib import Path

from .clocks import clock_references
from .state_format import StateError, encode, read_state, write_state
from .variables import KINDS, Enumeration

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
_CATEGORY = {OK: "logInfo", WARNING: "logStatusWarning", DISCARD: "logStatusDiscard",
             ERROR: "logStatusError", FATAL: "logStatusFatal"}
#: The category of the message that reports a KeyboardInterrupt (module docstring).
INTERRUPTED = "interrupted"
_FATAL_EXCEPTIONS = (MemoryError, SystemError, RecursionError)
#: The C side's FMI states (instance.h) a saved state may be in (Fatal, 64, is never saved; 128 and 256 are Model
#: Exchange's Event and Continuous-Time Modes).
_WRAPPER_STATES = (1, 2, 4, 8, 16, 32, 128, 256)
_INT32 = (-(1 << 31), 1 << 31)


def _as_real(value):
    return float(value)


def _as_integer(value):
    value = operator.index(value)
    if not _INT32[0] <= value < _INT32[1]:
        raise ValueError(f"{value} is not a 32-bit integer")
    return value


def _as_boolean(value):
    return bool(value)


def _as_string(value):
    if type(value) is not str:
        raise ValueError(f"holds {type(value).__name__}, not a str")
    return value


#: Per FMI type: the conversion of a slave's value for a serialized state, and what a serialized value must be.
_WRITE = {"Real": _as_real, "Integer": _as_integer, "Enumeration": _as_string, "Boolean": _as_boolean,
          "String": _as_string}
_READ_TYPES = {"Real": float, "Integer": int, "Enumeration": str, "Boolean": bool, "String": str}


def _enumeration_table(variable):
    """What the C side needs of an Enumeration variable (module docstring); None for the other types."""
    if not isinstance(variable, Enumeration):
        return None
    values = {item: value for value, item in enumerate(variable.items, start=1)}
    return variable.items, values, f"{variable.declared_type} ({variable.item_text()})"


class Instance:
    """One FMU instance: owns the slave object and translates its outcomes into FMI statuses."""

    def __init__(self, slave_class, resources_dir: str, instance_name: str, guid: str, clock_mode: str = "clock"):
        self.slave_class = slave_class
        self.resources = Path(resources_dir)
        self.instance_name = instance_name
        self.guid = guid
        variables = slave_class.variables()
        self.keys = tuple(variable.attribute for variable, _ in variables)
        self._key_set = frozenset(self.keys)
        self.types = bytes(KINDS.index(variable.kind) for variable, _ in variables)
        self.enumerations = tuple(_enumeration_table(variable) for variable, _ in variables)
        self.settable = bytes(variable.settable_in for variable, _ in variables)
        self.step_written = bytes(variable.changes_in_step for variable, _ in variables)
        self.names = "\0".join(variable.name for variable, _ in variables).encode()
        self.can_get_and_set_state = bool(slave_class.can_get_and_set_state)
        #: Model Exchange: the value references of the continuous states and of their derivatives, in state order
        reference_of = {variable.attribute: reference for variable, reference in variables}
        self.continuous_states = tuple(reference_of[state] for state, _ in slave_class._pyfmu_states)
        self.state_derivatives = tuple(reference_of[derivative] for _, derivative in slave_class._pyfmu_states)
        #: FMI 3.0: the slave's input clock as (FMI name, value reference, interval or None when a method of the
        #: slave gives it, clock_interval), or None (pyfmu_build.clocks); None too when the build left the clock out
        #: (clock_mode "step", the record's ``clocks=step``: every doStep is a sample)
        clocks = slave_class._pyfmu_clocks
        self._clock = clocks[0] if clocks and clock_mode == "clock" else None
        #: the FMI functions the refusals of a state name (use_fmi3 switches to FMI 3.0's)
        self.set_state_function, self.deserialize_function = "fmi2SetFMUstate", "fmi2DeSerializeFMUstate"
        self.clock = None if self._clock is None else (
            self._clock.name, clock_references(slave_class)[self._clock.attribute],
            None if self._clock.interval_variability == "fixed" else float(self._clock.interval))
        #: What a serialized state records of the variables: [FMI name, type] per value reference.
        self.layout = [[variable.name, "Enumeration" if isinstance(variable, Enumeration) else variable.type_name]
                       for variable, _ in variables]
        self._layout_bytes = encode(self.layout)
        self._items = tuple(frozenset(variable.items) if isinstance(variable, Enumeration) else None
                            for variable, _ in variables)
        self._read_values = operator.itemgetter(*self.keys) if len(self.keys) > 1 else (
            (lambda namespace: (namespace[self.keys[0]],)) if self.keys else (lambda namespace: ()))
        self.set_up = False
        self._adopt(slave_class(instance_name=instance_name, resources=self.resources))

    def _adopt(self, slave):
        self.slave = slave
        self.namespace = vars(slave)
        self._log = slave._pyfmu_log
        self._slave_step = slave.step
        self._slave_derivatives = slave.derivatives

    # ------------------------------------------------------------------ outcome helpers
    def _drain(self, messages=None):
        log = self._log
        if log:
            messages = (messages or []) + [(status, _CATEGORY[status], text) for status, text in log]
            log.clear()
        return messages

    def _failure(self, what: str, fatal: bool = False):
        exc = sys.exc_info()[1]
        if isinstance(exc, KeyboardInterrupt):
            return self._drain([(ERROR, INTERRUPTED, f"{type(self.slave).__name__}.{what}: interrupted "
                                                     "(KeyboardInterrupt); the call did not complete")])
        error = traceback.format_exc()
        status = FATAL if fatal or isinstance(exc, _FATAL_EXCEPTIONS) else ERROR
        return self._drain([(status, _CATEGORY[status],
                             f"{type(self.slave).__name__}.{what} raised:\n{error.rstrip()}")])

    def _refusal(self, function: str, reason) -> list:
        """One fmi2Error line: ``function`` refused the host's state for ``reason``."""
        return self._drain([(ERROR, _CATEGORY[ERROR], f"{function}: {reason}")])

    # ------------------------------------------------------------------ life cycle
    def record_set_by_host(self, references):
        """The host set the variables ``references`` (value references) before initialisation ended."""
        keys = self.keys
        self.slave._pyfmu_set_by_host.update(keys[reference] for reference in references)

    def setup(self, start_time: float):
        try:
            if self.set_up:
                self.set_up = False
                self.slave.teardown()
            self.slave.setup(start_time)
            self.set_up = True
        except BaseException:
            return self._failure("setup")
        return self._drain()

    def step(self, time: float, step_size: float):
        try:
            accepted = self._slave_step(time, step_size)
        except BaseException:
            return self._failure("step")
        if accepted is False:
            return self._drain([(DISCARD, _CATEGORY[DISCARD],
                                 f"{type(self.slave).__name__}.step refused the step from t={time!r} "
                                 f"(h={step_size!r}); the simulation should stop")])
        if self._log:
            return self._drain()
        return None

    def derivatives(self, time: float):
        """Model Exchange: the slave's derivatives at ``time`` (the C side pushed the states and inputs)."""
        try:
            self._slave_derivatives(time)
        except BaseException:
            return self._failure("derivatives")
        if self._log:
            return self._drain()
        return None

    def use_fmi3(self):
        """The C side is an FMI 3.0 instance: messages name FMI 3.0's functions."""
        self.set_state_function, self.deserialize_function = "fmi3SetFMUState", "fmi3DeserializeFMUState"

    def clock_interval(self):
        """FMI 3.0: ``(messages, interval)`` of the clock, its method evaluated now (end of initialisation)."""
        try:
            return self._drain(), self._clock.interval_of(self.slave)
        except ValueError as exc:
            return self._refusal("fmi3ExitInitializationMode", exc), None
        except BaseException:
            return self._failure(f"{self._clock.interval} (the interval of the clock '{self._clock.name}')"), None

    def terminate(self):
        if not self.set_up:
            return self._drain()
        self.set_up = False
        try:
            self.slave.teardown()
        except BaseException:
            return self._failure("teardown")
        return self._drain()

    def reset(self):
        """Back to the state right after instantiation: a fresh slave object."""
        messages = self.terminate()
        try:
            self._adopt(self.slave_class(instance_name=self.instance_name, resources=self.resources))
        except BaseException:
            return (messages or []) + self._failure("__init__ (at fmi2Reset)", fatal=True)
        return messages

    # ------------------------------------------------------------------ FMU state
    def get_state(self):
        try:
            state = (self.guid, self._read_values(self.namespace), self.set_up,
                     frozenset(self.slave._pyfmu_set_by_host), self.slave.snapshot())
        except BaseException:
            return self._failure("snapshot"), None
        return self._drain(), state

    def set_state(self, state):
        slave, namespace = self.slave, self.namespace
        try:
            guid, values, set_up, set_by_host, snapshot = state
        except (TypeError, ValueError):
            return self._refusal(self.set_state_function, "the FMU state is malformed")
        if guid != self.guid:
            return self._refusal(self.set_state_function, f"the FMU state belongs to the FMU with GUID {guid}, not "
                                                                f"to this one ({self.guid})")
        before, set_before = dict(namespace), slave._pyfmu_set_by_host
        try:
            namespace.update(zip(self.keys, values))
            slave._pyfmu_set_by_host = set(set_by_host)
            slave.restore(snapshot)
        except BaseException as exc:
            # back to the instance as it was: its attributes bound as before the call
            namespace.clear()
            namespace.update(before)
            slave._pyfmu_set_by_host = set_before
            if isinstance(exc, (ValueError, TypeError)):
                return self._refusal(self.set_state_function, f"the slave's restore refused the state "
                                                        f"({type(exc).__name__}: {exc}); nothing was changed")
            return self._failure("restore")
        self.set_up = bool(set_up)
        return self._drain()

    def serialize(self, request):
        """The bytes of ``request = (state, wrapper)`` (module docstring)."""
        try:
            (guid, values, set_up, set_by_host, snapshot), wrapper = request
            if guid != self.guid:
                raise TypeError(f"the FMU state belongs to the FMU with GUID {guid}, not to this one ({self.guid})")
            converted = []
            for (name, kind), value in zip(self.layout, values):
                try:
                    converted.append(_WRITE[kind](value))
                except (TypeError, ValueError) as exc:
                    raise TypeError(f"variable {name!r} ({kind}) holds {value!r}: {exc}") from None
            state, terminate_requested, dirty, time, last_successful_time = wrapper
            payload = {"values": converted, "set_up": bool(set_up), "set_by_host": sorted(set_by_host),
                       "snapshot": snapshot,
                       "wrapper": [int(state), bool(terminate_requested), bool(dirty), float(time),
                                   float(last_successful_time)]}
            try:
                return None, write_state(self.guid, self._layout_bytes, payload)
            except TypeError as exc:
                raise TypeError(str(exc).replace("the value['snapshot']", "the slave's snapshot()", 1)) from None
        except TypeError as exc:
            return self._refusal("serializing the FMU state", f"it cannot be serialized: {exc}"), None
        except BaseException:
            return self._failure("snapshot (serializing the FMU state)"), None

    def deserialize(self, data: bytes):
        """``(state, wrapper)`` from serialized bytes, every part checked (module docstring); nothing changes here."""
        try:
            payload = read_state(data, self.guid, self.layout, self._layout_bytes)
            return None, self._checked_payload(payload)
        except StateError as exc:
            return self._refusal(self.deserialize_function, exc), None
        except BaseException:
            return self._failure("restore (reading a serialized FMU state)"), None

    def _checked_payload(self, payload):
        """The in-memory ``(state, wrapper)`` of a decoded payload whose every field is checked; StateError."""
        keys = {"values", "set_up", "set_by_host", "snapshot", "wrapper"}
        if type(payload) is not dict or set(payload) != keys:
            found = sorted(map(repr, payload)) if type(payload) is dict else type(payload).__name__
            raise StateError(f"the state's payload is not the dict of {sorted(keys)} (found {found})")
        values = payload["values"]
        if type(values) is not list or len(values) != len(self.layout):
            raise StateError(f"the state holds {len(values) if type(values) is list else 'no list of'} values, "
                             f"this FMU has {len(self.layout)} variables")
        for (name, kind), value, items in zip(self.layout, values, self._items):
            if type(value) is not _READ_TYPES[kind]:
                raise StateError(f"the state's value of {name} ({kind}) is {value!r}")
            if (kind == "Integer" and not _INT32[0] <= value < _INT32[1]) or (items is not None and value not in items):
                raise StateError(f"the state's value of {name} ({kind}) is {value!r}, which it cannot hold")
        set_by_host = payload["set_by_host"]
        if type(set_by_host) is not list or any(type(key) is not str or key not in self._key_set
                                                for key in set_by_host):
            raise StateError("the state's record of the variables the host set names no variables of this FMU")
        wrapper = payload["wrapper"]
        if (type(wrapper) is not list or len(wrapper) != 5 or type(wrapper[0]) is not int
                or wrapper[0] not in _WRAPPER_STATES or type(wrapper[1]) is not bool or type(wrapper[2]) is not bool
                or type(wrapper[3]) is not float or type(wrapper[4]) is not float):
            raise StateError(f"the state's wrapper fields {wrapper!r} are not (FMI state, terminate requested, dirty, "
                             "time, last successful time)")
        if type(payload["set_up"]) is not bool:
            raise StateError("the state's set_up flag is not a bool")
        state = (self.guid, tuple(values), payload["set_up"], frozenset(set_by_host), payload["snapshot"])
        return state, tuple(wrapper)
