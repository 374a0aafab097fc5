"""The Python side of one FMU instance, driven by the C wrapper (pyfmu_build/c/pyfmu_wrapper.c).

Protocol with the C side
------------------------
- The C side reads ``reals``, ``integers``, ``booleans`` (``array.array`` buffers it keeps exported
  for the instance's lifetime, so their memory never moves), ``string_count`` and
  ``settable`` (one byte per value reference: SET_* bits of :mod:`pyfmu_build.variables`).
- Every method returns ``None`` when the call succeeded with nothing to log, otherwise a list of
  ``(fmi2Status, category, message)``; methods producing a value return ``(messages, value)``.
  No exception leaves these methods: a slave's exception becomes an fmi2Error (fmi2Fatal when the
  instance can no longer be trusted) message carrying the traceback.
"""

from __future__ import annotations

import pickle
import sys
import traceback
from pathlib import Path

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
_CATEGORY = {OK: "logInfo", WARNING: "logStatusWarning", DISCARD: "logStatusDiscard",
             ERROR: "logStatusError", FATAL: "logStatusFatal"}
_FATAL_EXCEPTIONS = (MemoryError, SystemError, RecursionError)


class Instance:
    """One FMU instance: owns the slave object and translates its outcomes into FMI statuses."""

    def __init__(self, slave_class, resources_dir: str, instance_name: str, guid: str):
        self.slave_class = slave_class
        self.resources = Path(resources_dir)
        self.instance_name = instance_name
        self.guid = guid
        self.slave = slave_class(instance_name=instance_name, resources=self.resources)
        self.reals = self.slave._pyfmu_reals
        self.integers = self.slave._pyfmu_integers
        self.booleans = self.slave._pyfmu_booleans
        self.string_count = len(self.slave._pyfmu_strings)
        self.settable = bytes(variable.settable_in for variable, _ in slave_class.variables())
        self.names = "\0".join(variable.name for variable, _ in slave_class.variables()).encode()
        self.can_get_and_set_state = bool(slave_class.can_get_and_set_state)
        self.set_up = False

    # ------------------------------------------------------------------ outcome helpers
    def _drain(self, messages=None):
        log = self.slave._pyfmu_log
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
            accepted = self.slave.step(time, step_size)
        except BaseException:
            return self._failure("step")
        if accepted is False:
            return self._drain([(DISCARD, _CATEGORY[DISCARD],
                                 f"{type(self.slave).__name__}.step refused the step from t={time!r} "
                                 f"(h={step_size!r}); the simulation should stop")])
        if self.slave._pyfmu_log:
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
        """Back to the state right after instantiation, keeping the exported buffers."""
        messages = self.terminate()
        try:
            fresh = self.slave_class(instance_name=self.instance_name, resources=self.resources)
            for name in ("_pyfmu_reals", "_pyfmu_integers", "_pyfmu_booleans", "_pyfmu_strings"):
                setattr(fresh, name, getattr(self.slave, name))
            fresh._pyfmu_reset_values()
            self.slave = fresh
        except BaseException:
            return (messages or []) + self._failure("__init__ (at fmi2Reset)", fatal=True)
        return messages

    # ------------------------------------------------------------------ strings
    def get_strings(self, indices):
        try:
            strings = self.slave._pyfmu_strings
            return None, tuple(strings[i] for i in indices)
        except BaseException:
            return self._failure("string get"), None

    def set_strings(self, indices, values):
        strings = self.slave._pyfmu_strings
        for index, value in zip(indices, values):
            strings[index] = value
        return None

    # ------------------------------------------------------------------ FMU state
    def get_state(self):
        try:
            slave = self.slave
            state = (bytes(slave._pyfmu_reals), bytes(slave._pyfmu_integers),
                     bytes(slave._pyfmu_booleans), tuple(slave._pyfmu_strings),
                     self.set_up, slave.snapshot())
        except BaseException:
            return self._failure("snapshot"), None
        return None, state

    def set_state(self, state):
        slave = self.slave
        try:
            reals, integers, booleans, strings, set_up, snapshot = state
            slave.restore(snapshot)
            # in place: the C side holds pointers into these buffers
            for buffer, saved in ((slave._pyfmu_reals, reals), (slave._pyfmu_integers, integers),
                                  (slave._pyfmu_booleans, booleans)):
                if len(saved) != len(buffer) * buffer.itemsize:
                    raise ValueError("the FMU state does not match this slave's variables")
                if saved:
                    memoryview(buffer).cast("B")[:] = saved
            slave._pyfmu_strings[:] = strings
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
