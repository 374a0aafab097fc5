"""One FMU component of a co-simulation: instantiated with FMPy, with the raw FMI calls the step loop uses.

:class:`Component` wraps :class:`fmpy.fmi2.FMU2Slave`: it resolves the SSD connectors to value
references, applies parameter values with type checks, captures the FMU's log messages, and
exposes the C functions ``fmi2SetReal``, ``fmi2DoStep``, ``fmi2GetReal`` (with the ``argtypes`` FMPy
gives them) so that the master calls them directly on preallocated ctypes arrays.
"""

from __future__ import annotations

import ctypes
from collections import deque

from fmpy import read_model_description
from fmpy.fmi1 import printLogMessage
from fmpy.fmi2 import (
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Real,
    fmi2ValueReference,
)
from fmpy.logging import addLoggerProxy

from quav_ftc.cosim.values import parse_value

#: FMI 2.0 status codes by value.
STATUS_NAMES = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")
#: Log messages kept per component (the last ones explain a failure).
LOG_LINES = 50


#: Instance name -> its log. FMPy's C logger proxy (which formats the variadic message) keeps one
#: Python logger for the whole process, whichever callback structure an FMU was given: so every
#: instance shares one callback that routes by instance name, and passes the messages of instances
#: that are not ours to FMPy's default printer, as they would have gone without us.
_LOGS: dict = {}
_CALLBACKS = []


def _route_log_message(env, instance, status, category, message):
    name = instance.decode("utf-8", "replace") if instance else ""
    log = _LOGS.get(name)
    if log is None:
        printLogMessage(env, instance, status, category, message)
        return
    label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
    log.append(f"[{label}] {message.decode('utf-8', 'replace')}")


def _callbacks() -> fmi2CallbackFunctions:
    """The process-wide callback structure, (re)installed as the proxy's logger on every call."""
    if not _CALLBACKS:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(_route_log_message)
        callbacks.allocateMemory = defaultCallbacks.allocateMemory
        callbacks.freeMemory = defaultCallbacks.freeMemory
        _CALLBACKS.append(callbacks)
    # another FMPy user may have installed its own logger since
    addLoggerProxy(ctypes.byref(_CALLBACKS[0]))
    return _CALLBACKS[0]


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


def value_references(vrs) -> ctypes.Array:
    """A ctypes array of value references."""
    return (fmi2ValueReference * len(vrs))(*vrs)


def settable_variable(variables: dict, component: str, parameter, where: str):
    """The FMU variable a parameter value sets, checked: it exists, is settable, and has the value's type.

    Parameters
    ----------
    variables : dict
        ``name -> fmpy ModelVariable`` of the component's FMU.
    component : str
        Component name, for the messages.
    parameter : quav_ftc.cosim.system.Parameter
    where : str
        Where the value comes from (file and parameter), the start of every message.

    Raises
    ------
    ValueError
        Unknown variable, not a settable parameter, another type, or a Boolean that is not one.
    """
    variable = variables.get(parameter.name)
    if variable is None:
        raise ValueError(f"{where}: {component} has no variable of that name")
    if variable.causality not in ("parameter", "input") or variable.variability == "constant":
        raise ValueError(f"{where}: {component}.{parameter.name} is a {variable.variability} {variable.causality}, "
                         "not a settable parameter")
    expected = "Integer" if variable.type == "Enumeration" else variable.type
    if parameter.type != expected:
        raise ValueError(f"{where}: given as {parameter.type}, but {component}.{parameter.name} is {variable.type}")
    try:
        parse_value(parameter.type, parameter.value)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return variable


class Component:
    """An instantiated FMU (co-simulation, FMI 2.0).

    Parameters
    ----------
    name : str
        Instance name (the SSD component name).
    fmu_path : Path
        The .fmu file.
    unzip_dir : Path
        Where the FMU was extracted.
    """

    def __init__(self, name: str, fmu_path, unzip_dir):
        self.name = name
        self.model = read_model_description(str(fmu_path), validate=False)
        if self.model.fmiVersion != "2.0" or self.model.coSimulation is None:
            raise ValueError(f"{fmu_path}: component {name}: an FMI 2.0 co-simulation FMU is required "
                             f"(fmiVersion {self.model.fmiVersion})")
        self.variables = {v.name: v for v in self.model.modelVariables}
        self.log = deque(maxlen=LOG_LINES)
        _LOGS[name] = self.log
        self.fmu = FMU2Slave(guid=self.model.guid, unzipDirectory=str(unzip_dir),
                             modelIdentifier=self.model.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=_callbacks(), loggingOn=True)
        dll = self.fmu.dll
        self.component = self.fmu.component
        # The step loop's three calls go through PyDLL, which keeps the GIL: a Python-slave FMU
        # re-enters the interpreter on every call, and CDLL's release and re-acquisition of the
        # GIL around each call costs more than the call itself. They have no argtypes: converting
        # the arguments through argtypes cost about 1 us per call (fmi2GetReal of the controller's
        # 33 outputs: 1.56 us with FMPy's argtypes, 0.58 us without), so the callers pass ctypes
        # objects of the exact C types (``handle``, value-reference arrays, ``ctypes.c_size_t``
        # counts, ``ctypes.c_double`` times, double arrays); a Python float is refused by ctypes.
        held = ctypes.PyDLL(dll._name, handle=dll._handle)
        #: The instance handle as a ``ctypes.c_void_p``, for :attr:`set_real`, :attr:`get_real`, :attr:`do_step`.
        self.handle = ctypes.c_void_p(self.component)
        self.set_real, self.get_real, self.do_step = held.fmi2SetReal, held.fmi2GetReal, held.fmi2DoStep
        for function in (self.set_real, self.get_real, self.do_step):
            function.restype = ctypes.c_int  # fmi2Status
        self._terminated = False
        #: ``{variable: value text}`` of every parameter applied so far (a later set wins).
        self.applied = {}

    def last_log(self) -> str:
        """The last line of the most recent error or warning message (for a traceback: the exception)."""
        for entry in reversed(self.log):
            if not entry.startswith("[fmi2OK]"):
                lines = [line for line in entry.splitlines() if line.strip()]
                return lines[-1].strip() if len(lines) > 1 else entry
        return self.log[-1] if self.log else "(the FMU logged nothing)"

    # ----------------------------------------------------------------------------------------
    # Variables

    @property
    def real_outputs(self) -> list:
        """Names of every Real output of the FMU, in modelDescription order."""
        return [v.name for v in self.model.modelVariables if v.causality == "output" and v.type == "Real"]

    def variable(self, name: str, causality: str, where: str):
        """The FMU variable ``name``, checked to have ``causality`` and type Real."""
        variable = self.variables.get(name)
        if variable is None:
            raise ValueError(f"{where}: {self.name} has no variable {name!r}")
        if variable.causality != causality:
            raise ValueError(f"{where}: {self.name}.{name} is {_article(variable.causality)} {variable.causality}, "
                             f"not {_article(causality)} {causality}")
        if variable.type != "Real":
            raise ValueError(f"{where}: {self.name}.{name} is {variable.type}; only Real connectors are supported")
        return variable

    def apply(self, binding) -> None:
        """Set every parameter of a :class:`~quav_ftc.cosim.system.ParameterBinding` (before initialisation)."""
        for p in binding.parameters:
            where = f"{binding.source}: parameter {p.name!r}"
            variable = settable_variable(self.variables, self.name, p, where)
            vr = [variable.valueReference]
            try:
                value = parse_value(p.type, p.value)
            except ValueError as exc:
                raise ValueError(f"{where}: {exc}") from None
            try:
                if p.type == "Real":
                    status = self.fmu.fmi2SetReal(self.component, value_references(vr), 1, (fmi2Real * 1)(value))
                else:
                    getattr(self.fmu, f"set{p.type}")(vr, [value])
                    status = 0
            except Exception as exc:  # FMPy raises FMICallException on fmi2Error
                raise ValueError(f"{where} = {p.value!r}: rejected by {self.name}: {self.last_log() or exc}") from None
            if status > 1:
                raise ValueError(f"{where} = {p.value!r}: rejected by {self.name}: {self.last_log()}")
            self.applied[p.name] = p.value

    def effective_value(self, name: str):
        """The typed value of parameter ``name``: the last one applied, else the FMU's start value."""
        variable = self.variables[name]
        return parse_value(variable.type, self.applied.get(name, variable.start))

    # ----------------------------------------------------------------------------------------
    # Life cycle

    def check(self, status: int, call: str) -> None:
        """Raise RuntimeError with the FMU's last log line if ``status`` is worse than fmi2Warning."""
        if status > 1:
            raise RuntimeError(f"{self.name}: {call} returned {STATUS_NAMES[status]}: {self.last_log()}")

    def free(self) -> None:
        """Terminate and free the instance (ignoring a failure to terminate an errored FMU)."""
        try:
            if not self._terminated:
                self._terminated = True
                self.fmu.fmi2Terminate(self.component)
        except Exception:
            pass
        finally:
            try:
                self.fmu.freeInstance()
            except Exception:
                pass
            if _LOGS.get(self.name) is self.log:
                del _LOGS[self.name]
