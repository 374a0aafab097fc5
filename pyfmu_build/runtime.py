"""The Python side of one FMU instance, driven by the C wrapper (pyfmu_build/c/).

Protocol with the C side
------------------------
- The C side reads, once, ``keys`` (attribute name per value reference), ``types`` (bytes: 0 Real,
  1 Integer or Enumeration, 2 Boolean, 3 String per value reference), ``enumerations`` (per value
  reference None, or for an Enumeration ``(items, values, text)``: the item names in value order, a
  dict item name -> value, and the text its messages quote), ``settable`` (bytes: SET_* bits of
  :mod:`pyfmu_build.variables`), ``step_written`` (bytes: 1 where a step may change the
  variable, :attr:`~pyfmu_build.variables.Variable.changes_in_step`), ``names`` (FMI names, for
  messages) and ``can_get_and_set_state``; and ``namespace``, the slave's ``__dict__`` (again
  after ``reset``). It keeps the Real/Integer/Boolean values in C arrays and writes the ones the
  host set into ``namespace`` before calling in (an Enumeration's value as its item name, read back
  through ``values``). After ``step`` it reads back only the
  ``step_written`` variables; after every other method (setup, terminate, reset, set_state) all.
- Before calling in, the C side also passes the value references the host set (any type) in the
  states Instantiated and InitializationMode since it last called in, to ``record_set_by_host``:
  the slave's :meth:`~pyfmu_build.slave.Slave.set_by_host`. A reset starts a fresh record; the
  FMU state holds it.
- Every method returns ``None`` when the call succeeded with nothing to log, otherwise a list of
  ``(fmi2Status, category, message)``; methods producing a value return ``(messages, value)``.
  No exception leaves these methods: a slave's exception becomes an fmi2Error (fmi2Fatal when the
  instance can no longer be trusted) message carrying the traceback.
"""

from __future__ import annotations

import copy
import pickle
import sys
import traceback
from pathlib import Path

from .variables import KINDS, Enumeration

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
_CATEGORY = {OK: "logInfo", WARNING: "logStatusWarning", DISCARD: "logStatusDiscard",
             ERROR: "logStatusError", FATAL: "logStatusFatal"}
_FATAL_EXCEPTIONS = (MemoryError, SystemError, RecursionError)


def _enumeration_table(variable):
    """What the C side needs of an Enumeration variable (module docstring); None for the other types."""
    if not isinstance(variable, Enumeration):
        return None
    values = {item: value for value, item in enumerate(variable.items, start=1)}
    return variable.items, values, f"{variable.declared_type} ({variable.item_text()})"


class Instance:
    """One FMU instance: owns the slave object and translates its outcomes into FMI statuses."""

    def __init__(self, slave_class, resources_dir: str, instance_name: str, guid: str):
        self.slave_class = slave_class
        self.resources = Path(resources_dir)
        self.instance_name = instance_name
        self.guid = guid
        variables = slave_class.variables()
        self.keys = tuple(variable.attribute for variable, _ in variables)
        self.types = bytes(KINDS.index(variable.kind) for variable, _ in variables)
        self.enumerations = tuple(_enumeration_table(variable) for variable, _ in variables)
        self.settable = bytes(variable.settable_in for variable, _ in variables)
        self.step_written = bytes(variable.changes_in_step for variable, _ in variables)
        self.names = "\0".join(variable.name for variable, _ in variables).encode()
        self.can_get_and_set_state = bool(slave_class.can_get_and_set_state)
        self.set_up = False
        self._adopt(slave_class(instance_name=instance_name, resources=self.resources))

    def _adopt(self, slave):
        self.slave = slave
        self.namespace = vars(slave)
        self._log = slave._pyfmu_log
        self._slave_step = slave.step

    # ------------------------------------------------------------------ outcome helpers
    def _drain(self, messages=None):
        log = self._log
        if log:
            messages = (messages or []) + [(status, _CATEGORY[status], text) for status, text in log]
            log.clear()
        return messages

    def _failure(self, what: str, fatal: bool = False):
        error = traceback.format_exc()
        exc = sys.exc_info()[1]
        status = FATAL if fatal or isinstance(exc, _FATAL_EXCEPTIONS) else ERROR
        return self._drain([(status, _CATEGORY[status],
                             f"{type(self.slave).__name__}.{what} raised:\n{error.rstrip()}")])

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
            values = copy.deepcopy({key: self.namespace[key] for key in self.keys})
            state = (values, self.set_up, frozenset(self.slave._pyfmu_set_by_host), self.slave.snapshot())
        except BaseException:
            return self._failure("snapshot"), None
        return None, state

    def set_state(self, state):
        try:
            values, set_up, set_by_host, snapshot = state
            if set(values) != set(self.keys):
                raise ValueError("the FMU state does not match this slave's variables")
            self.slave.restore(snapshot)
            self.namespace.update(copy.deepcopy(values))
            self.slave._pyfmu_set_by_host = set(set_by_host)
        except BaseException:
            return self._failure("restore")
        self.set_up = set_up
        return None

    def serialize(self, state):
        try:
            return None, pickle.dumps((self.guid, state), protocol=pickle.HIGHEST_PROTOCOL)
        except BaseException:
            return self._failure("snapshot (pickling the FMU state)"), None

    def deserialize(self, data: bytes):
        try:
            guid, state = pickle.loads(data)
        except BaseException:
            return self._failure("restore (unpickling the FMU state)"), None
        if guid != self.guid:
            return [(ERROR, _CATEGORY[ERROR], f"the serialized FMU state belongs to the FMU with GUID "
                                              f"{guid}, not to this one ({self.guid})")], None
        return None, state
