"""One FMU component of a co-simulation: instantiated with FMPy, with the raw FMI calls the step loop uses.

:class:`Component` wraps :class:`fmpy.fmi2.FMU2Slave` or, for an FMI 3.0 co-simulation FMU,
:class:`fmpy.fmi3.FMU3Slave`: it resolves the SSD connectors to value references, applies parameter
values with type checks, captures the FMU's log messages, and exposes the C functions of the step
loop (``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal``, or ``fmi3SetFloat64``/``fmi3DoStep``/
``fmi3GetFloat64``) with the argument tuples of each version (:meth:`Component.value_arguments`,
:meth:`Component.step_arguments`), so that the master calls them directly on preallocated ctypes
arrays. An FMI 3.0 FMU with periodic input clocks is instantiated with ``eventModeUsed`` and ticks
through :meth:`Component.tick` (event mode, ``fmi3SetClock``, ``fmi3UpdateDiscreteStates``, step
mode); its clocks' schedule is :mod:`quav_ftc.cosim.clocks`. It is the one FMPy host of the
package: the co-simulation master and the isolated runs of :mod:`quav_ftc.cosim.regression`
(``quav-ftc fmu-test``, FMI 2.0 only) both instantiate through it.
"""

from __future__ import annotations

import ctypes
import itertools
import os
import shutil
import struct
import tempfile
import zipfile
from collections import deque
from pathlib import Path

from fmpy import extract, platform, platform_tuple, read_model_description, sharedLibraryExtension
from fmpy.fmi1 import FMICallException, printLogMessage
from fmpy.fmi2 import (
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Real,
    fmi2ValueReference,
)
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64
from fmpy.logging import addLoggerProxy

from quav_ftc.cosim.clocks import input_clocks
from quav_ftc.cosim.system import Parameter, ParameterBinding
from quav_ftc.cosim.values import item_name, parse_value

#: FMI 2.0 status codes by value.
STATUS_NAMES = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")
#: FMI 3.0 status codes by value.
FMI3_STATUS_NAMES = ("fmi3OK", "fmi3Warning", "fmi3Discard", "fmi3Error", "fmi3Fatal")
#: The FMI versions :class:`Component` hosts (co-simulation).
FMI_VERSIONS = ("2.0", "3.0")
#: The FMU variable types of a Real connector: FMI 2.0 Real, FMI 3.0 Float64.
REAL_TYPES = ("Real", "Float64")
#: The FMI 3.0 integer types, set as an SSP Integer.
FMI3_INTEGER_TYPES = ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")
#: Most ``fmi3UpdateDiscreteStates`` calls of one event (an FMU that keeps asking for more is refused).
MAX_EVENT_ITERATIONS = 100
#: Log messages kept per component (the last ones explain a failure).
LOG_LINES = 50


#: Component environment -> ``(instance name, log)`` of every live instance. FMPy's C logger proxy
#: (which formats the variadic message) keeps one Python logger for the whole process, whichever
#: callback structure an FMU was given: so every instance gets the one router below, and the FMU
#: hands back the environment of its own callback structure, which tells the instances apart even
#: when two have the same name (two co-simulations of one system, or a co-simulation and an
#: ``fmu-test`` run). Messages of instances that are not ours go to FMPy's default printer, as they
#: would have gone without us.
_LOGS: dict = {}
_ENVIRONMENTS = itertools.count(1)  # 0 would reach the logger as NULL


#: ELF identification: class (32/64-bit) -> (header layout after e_ident, program header layout).
_ELF_LAYOUTS = {1: ("HHIIIIIHHHHHH", "IIIIIIII"), 2: ("HHIQQQIHHHHHH", "IIQQQQQQ")}
PT_LOAD = 1


def check_shared_object(path, where: str) -> None:
    """Refuse a shared object that loading would crash on: not ELF, or a ``PT_LOAD`` segment past its end.

    The dynamic loader maps every ``PT_LOAD`` segment of the file; a segment whose file range ends
    beyond the end of a truncated file is mapped all the same and the first access to the missing
    pages kills the process with SIGBUS. So the ELF header and the program headers are read here
    (:mod:`struct`, no dependency) and every loadable segment's ``[p_offset, p_offset + p_filesz)``
    must lie inside the file.

    Raises
    ------
    ValueError
        ``where`` (the FMU and its member) and what is wrong.
    """
    try:
        with open(path, "rb") as handle:
            data = handle.read()
    except OSError as exc:
        raise ValueError(f"{where}: cannot read the shared library ({exc.strerror or exc})") from None
    size = len(data)
    if size < 16 or data[:4] != b"\x7fELF":
        raise ValueError(f"{where}: not an ELF shared library ({size} bytes, no ELF header)")
    elf_class, encoding = data[4], data[5]
    if elf_class not in _ELF_LAYOUTS or encoding not in (1, 2):
        raise ValueError(f"{where}: unknown ELF class {elf_class} / data encoding {encoding}")
    order = "<" if encoding == 1 else ">"
    header_format, program_format = (order + f for f in _ELF_LAYOUTS[elf_class])
    header_size = 16 + struct.calcsize(header_format)
    if size < header_size:
        raise ValueError(f"{where}: truncated ELF header ({size} of {header_size} bytes)")
    fields = struct.unpack_from(header_format, data, 16)
    phoff, phentsize, phnum = fields[4], fields[8], fields[9]
    entry_size = struct.calcsize(program_format)
    if phnum == 0:
        raise ValueError(f"{where}: an ELF file without program headers cannot be loaded")
    if phentsize < entry_size or phoff + phnum * phentsize > size:
        raise ValueError(f"{where}: truncated or malformed ELF program headers ({phnum} entries of {phentsize} "
                         f"bytes at offset {phoff}, file of {size} bytes)")
    for index in range(phnum):
        entry = struct.unpack_from(program_format, data, phoff + index * phentsize)
        if elf_class == 2:
            p_type, p_offset, p_filesz = entry[0], entry[2], entry[5]
        else:
            p_type, p_offset, p_filesz = entry[0], entry[1], entry[4]
        if p_type == PT_LOAD and p_offset + p_filesz > size:
            raise ValueError(f"{where}: truncated: loadable segment {index} ends at byte {p_offset + p_filesz}, "
                             f"the file has {size} bytes")


def _status_name(status: int, names=STATUS_NAMES) -> str:
    return names[status] if 0 <= status < len(names) else str(status)


def _route_log_message(env, instance, status, category, message):
    entry = _LOGS.get(env)
    if entry is None:
        # an FMU that does not hand the environment back: the latest live instance of its name
        name = instance.decode("utf-8", "replace") if instance else ""
        entry = next((e for e in reversed(_LOGS.values()) if e[0] == name), None)
    if entry is None:
        printLogMessage(env, instance, status, category, message)
        return
    entry[1].append((status, message.decode("utf-8", "replace")))


#: Kept alive here: the FMUs and the proxy hold only its address.
_ROUTER = fmi2CallbackLoggerTYPE(_route_log_message)


def _callbacks(environment: int) -> fmi2CallbackFunctions:
    """A callback structure of one instance, its logger installed as the proxy's one Python logger.

    A fresh structure each time: the proxy replaces the logger of the structure it is given by its
    own C function and takes the structure's logger only if it is not that function already, so a
    structure used before would leave in place a logger another FMPy user installed since.
    """
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _ROUTER
    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    callbacks.componentEnvironment = environment
    addLoggerProxy(ctypes.byref(callbacks))
    return callbacks


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


def _parameter_type(variable) -> str:
    """The SSP parameter type of an FMU variable (an Enumeration and every FMI 3.0 integer type are set as an
    Integer, an FMI 3.0 Float64 or Float32 as a Real)."""
    if variable.type == "Enumeration" or variable.type in FMI3_INTEGER_TYPES:
        return "Integer"
    return "Real" if variable.type in ("Float64", "Float32") else variable.type


def enumeration_items(variable) -> dict | None:
    """``{item name: item value}`` of an Enumeration's declared type (an FMPy ModelVariable); None otherwise."""
    if variable.type != "Enumeration" or variable.declaredType is None:
        return None
    return {item.name: int(item.value) for item in variable.declaredType.items}


def typed_value(variable, text):
    """``text`` as the value of FMPy ``variable`` (an Enumeration's: its item's value; by name or value)."""
    items = enumeration_items(variable)
    kind = "Enumeration" if variable.type == "Enumeration" else _parameter_type(variable)
    return parse_value(kind, text, items, variable.declaredType.name if items is not None else "")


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

    An Enumeration takes an ``ssv:Integer``, its item's value, as FMI sets it (``fmi2SetInteger``),
    and also an ``ssv:String`` naming an item: what ``--parameter controller=cc1`` and an override
    ``"cc1"`` give, and what parameter sets bound before the parameter was an Enumeration hold. Our
    master applies either as the item's value; other SSP tools read an ``ssv:String`` as a String
    and drop or refuse it, so the parameter sets we write bind ``ssv:Integer``.

    Raises
    ------
    ValueError
        Unknown variable, not a settable parameter, another type, a Boolean that is not one, or a
        name or value that is not an item of the Enumeration.
    """
    variable = variables.get(parameter.name)
    if variable is None:
        raise ValueError(f"{where}: {component} has no variable of that name")
    if variable.causality not in ("parameter", "input") or variable.variability == "constant":
        raise ValueError(f"{where}: {component}.{parameter.name} is a {variable.variability} {variable.causality}, "
                         "not a settable parameter")
    items = enumeration_items(variable)
    if items is not None:
        if parameter.type not in ("Integer", "String"):
            raise ValueError(f"{where}: given as {parameter.type}, but {component}.{parameter.name} is an Enumeration "
                             f"({variable.declaredType.name}): give an Integer, the item's value, or the item's name")
    elif parameter.type != _parameter_type(variable):
        raise ValueError(f"{where}: given as {parameter.type}, but {component}.{parameter.name} is {variable.type}")
    try:
        if items is not None:
            typed_value(variable, parameter.value)
        else:
            parse_value(parameter.type, parameter.value)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    return variable


class Component:
    """An instantiated FMU (co-simulation, FMI 2.0 or FMI 3.0).

    Parameters
    ----------
    name : str
        Instance name (the SSD component name), also the name in every message.
    fmu_path : Path
        The .fmu file (or its extracted directory).
    unzip_dir : Path, optional
        Where the FMU was extracted. Without it the .fmu file is extracted to a temporary
        directory that :meth:`free` removes.
    logging_on : bool
        The ``loggingOn`` argument of ``fmi2Instantiate`` (debug logging; errors are logged either way).
    label : str, optional
        How the messages name the FMU (default ``fmu_path``; the master gives ``archive:member``).
    fmi_versions : tuple of str
        The FMI versions accepted (of :data:`FMI_VERSIONS`; default FMI 2.0 only, the master takes both).
        An FMI 3.0 FMU with input clocks (:func:`quav_ftc.cosim.clocks.input_clocks`) must declare
        ``hasEventMode="true"``; it is instantiated with ``eventModeUsed`` (:meth:`tick`), any other
        FMI 3.0 FMU without event mode.

    Raises
    ------
    ValueError
        The file is missing, not a readable FMU (zip) archive, not a co-simulation FMU of an accepted
        version, an FMI 3.0 FMU whose input clocks need an event mode it does not have or that the
        master cannot schedule, or its shared library (``binaries/<platform>/<modelIdentifier>.so``)
        is missing, not ELF or truncated (:func:`check_shared_object`: loading it would crash the process).
    RuntimeError
        ``fmi2Instantiate`` / ``fmi3InstantiateCoSimulation`` failed (with the FMU's last log line).
    """

    def __init__(self, name: str, fmu_path, unzip_dir=None, *, logging_on: bool = True, label=None,
                 fmi_versions=("2.0",)):
        self.name = name
        label = fmu_path if label is None else label
        self._owned_dir = None
        self._freed = False
        if not Path(fmu_path).exists():
            raise ValueError(f"{label}: FMU not found")
        try:
            self.model = read_model_description(str(fmu_path), validate=False)
        except Exception as exc:  # FMPy raises bare Exceptions for broken archives
            reason = " ".join(str(exc).split()) or type(exc).__name__
            raise ValueError(f"{label}: not a readable FMU ({reason})") from None
        if self.model.fmiVersion not in fmi_versions or self.model.coSimulation is None:
            raise ValueError(f"{label}: component {name}: an FMI {' or '.join(fmi_versions)} "
                             f"co-simulation FMU is required (fmiVersion {self.model.fmiVersion}"
                             + ("" if self.model.coSimulation is not None else ", no CoSimulation") + ")")
        #: True for an FMI 3.0 FMU (FMU3Slave), False for FMI 2.0 (FMU2Slave).
        self.fmi3 = self.model.fmiVersion == "3.0"
        self._status_names = FMI3_STATUS_NAMES if self.fmi3 else STATUS_NAMES
        self.variables = {v.name: v for v in self.model.modelVariables}
        #: The FMU's input clocks (FMI 3.0; empty otherwise), each ticked at every tick of its schedule.
        self.clocks = input_clocks(self.model, label) if self.fmi3 else []
        if self.clocks and not self.model.coSimulation.hasEventMode:
            raise ValueError(f"{label}: component {name}: input clock {self.clocks[0].name!r} needs event mode, "
                             'but the FMU does not declare hasEventMode="true"')
        if unzip_dir is None:
            unzip_dir = self._owned_dir = tempfile.mkdtemp(prefix="quav-fmu-")
            try:
                extract(str(fmu_path), unzip_dir)
            except (zipfile.BadZipFile, EOFError, OSError, ValueError) as exc:  # zlib.error is an Exception too
                self._remove_owned_dir()
                raise ValueError(f"{label}: not a readable FMU (zip) archive ({exc})") from None
            except BaseException:
                self._remove_owned_dir()
                raise
        #: Where the FMU is extracted.
        self.unzip_dir = str(unzip_dir)
        identifier = self.model.coSimulation.modelIdentifier
        library = f"binaries/{platform_tuple if self.fmi3 else platform}/{identifier}{sharedLibraryExtension}"
        library_path = os.path.join(str(unzip_dir), *library.split("/"))
        if not os.path.isfile(library_path):
            self._remove_owned_dir()
            raise ValueError(f"{label}: no {library} in the FMU (the shared library of its "
                             f"modelIdentifier {identifier!r} for this platform)")
        if sharedLibraryExtension == ".so":
            try:
                check_shared_object(library_path, f"{label}: {library}")
            except ValueError:
                self._remove_owned_dir()
                raise
        #: The last :data:`LOG_LINES` messages of the FMU, as ``(status, message)``.
        self.log = deque(maxlen=LOG_LINES)
        self._environment = next(_ENVIRONMENTS)
        _LOGS[self._environment] = (name, self.log)
        instantiate = "fmi3InstantiateCoSimulation" if self.fmi3 else "fmi2Instantiate"
        try:
            if self.fmi3:
                # FMI 3.0's logger is not variadic: FMPy wraps this bound method as the instance's own
                # callback (kept alive by the FMU3Slave), no proxy and no routing needed
                self.fmu = FMU3Slave(guid=self.model.guid, unzipDirectory=str(unzip_dir),
                                     modelIdentifier=identifier, instanceName=name)
                self.fmu.instantiate(loggingOn=logging_on, eventModeUsed=bool(self.clocks),
                                     logMessage=self._log_fmi3)
            else:
                self.fmu = FMU2Slave(guid=self.model.guid, unzipDirectory=str(unzip_dir),
                                     modelIdentifier=identifier, instanceName=name)
                # the FMU may keep a pointer to the structure until it is freed: it lives as long as self
                self._callbacks = _callbacks(self._environment)
                self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        except Exception as exc:  # FMPy raises bare Exceptions when loading or instantiating fails
            # no instance (the instantiate call returned NULL, or the library did not load): nothing to
            # terminate or free, and free() must not try
            self._freed = True
            _LOGS.pop(self._environment, None)
            self._remove_owned_dir()
            reason = self.last_log() if self.log else str(exc)
            raise RuntimeError(f"{name}: {instantiate} failed: {reason}") from None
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
        prefix, real = ("fmi3", "Float64") if self.fmi3 else ("fmi2", "Real")
        self.set_real, self.get_real, self.do_step = (getattr(held, f"{prefix}{call}")
                                                      for call in (f"Set{real}", f"Get{real}", "DoStep"))
        for function in (self.set_real, self.get_real, self.do_step):
            function.restype = ctypes.c_int  # fmi2Status / fmi3Status
        #: The names of :attr:`set_real`, :attr:`get_real`, :attr:`do_step`, for the messages.
        self.set_call, self.get_call, self.step_call = (f"{prefix}Set{real}", f"{prefix}Get{real}", f"{prefix}DoStep")
        if self.fmi3:
            # the results of fmi3DoStep (eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime)
            # and of fmi3UpdateDiscreteStates (five flags and nextEventTime), preallocated
            self._step_flags = [fmi3Boolean() for _ in range(3)]
            self._last_time = fmi3Float64()
            self._event_flags = [fmi3Boolean() for _ in range(5)]
            self._next_time = fmi3Float64()
            self._enter_event_mode, self._update, self._enter_step_mode, self._set_clock = (
                getattr(held, f"fmi3{call}") for call in ("EnterEventMode", "UpdateDiscreteStates", "EnterStepMode",
                                                          "SetClock"))
            for function in (self._enter_event_mode, self._update, self._enter_step_mode, self._set_clock):
                function.restype = ctypes.c_int
            self._clock_vrs = value_references([clock.valueReference for clock in self.clocks])
            self._clock_count = ctypes.c_size_t(len(self.clocks))
            self._clocks_active = (fmi3Boolean * max(1, len(self.clocks)))(*([True] * len(self.clocks)))
            #: True while the instance is in event mode (after fmi3ExitInitializationMode with event mode used).
            self.in_event_mode = False
        #: The schedule of the input clocks (:meth:`read_clock_schedule`, after initialisation); None without clocks.
        self.schedule = None
        self._start_time = 0.0
        self._terminated = False
        #: ``{variable: value text}`` of every parameter applied so far (a later set wins).
        self.applied = {}

    def last_log(self) -> str:
        """The last line of the most recent error or warning message (for a traceback: the exception)."""
        for status, text in reversed(self.log):
            if status != 0:
                lines = [line for line in text.splitlines() if line.strip()]
                return lines[-1].strip() if len(lines) > 1 else f"[{_status_name(status, self._status_names)}] {text}"
        if self.log:
            status, text = self.log[-1]
            return f"[{_status_name(status, self._status_names)}] {text}"
        return "(the FMU logged nothing)"

    def _log_fmi3(self, environment, status, category, message) -> None:
        """The FMI 3.0 logger callback of this instance (fmi3LogMessageCallback)."""
        self.log.append((status, message.decode("utf-8", "replace") if message else ""))

    # ----------------------------------------------------------------------------------------
    # Variables

    @property
    def real_outputs(self) -> list:
        """Names of every Real (FMI 3.0: Float64) output of the FMU, in modelDescription order."""
        return [v.name for v in self.model.modelVariables if v.causality == "output" and v.type in REAL_TYPES]

    def variable(self, name: str, causality: str, where: str):
        """The FMU variable ``name``, checked to have ``causality`` and type Real (FMI 3.0: Float64)."""
        variable = self.variables.get(name)
        if variable is None:
            raise ValueError(f"{where}: {self.name} has no variable {name!r}")
        if variable.causality != causality:
            raise ValueError(f"{where}: {self.name}.{name} is {_article(variable.causality)} {variable.causality}, "
                             f"not {_article(causality)} {causality}")
        if variable.type not in REAL_TYPES:
            raise ValueError(f"{where}: {self.name}.{name} is {variable.type}; only Real connectors are supported")
        return variable

    def real_references(self, names, causality: str, where: str) -> ctypes.Array:
        """The value references of the Real variables ``names``, each checked by :meth:`variable`.

        Returns
        -------
        ctypes.Array
            In the order of ``names``, as :attr:`set_real` and :attr:`get_real` take them.
        """
        return value_references([self.variable(name, causality, where).valueReference for name in names])

    def apply(self, binding) -> None:
        """Set every parameter of a :class:`~quav_ftc.cosim.system.ParameterBinding` (before initialisation)."""
        for p in binding.parameters:
            where = f"{binding.source}: parameter {p.name!r}"
            variable = settable_variable(self.variables, self.name, p, where)
            vr = [variable.valueReference]
            # settable_variable has parsed it once: it is valid (an Enumeration's: its item's value)
            kind = _parameter_type(variable)
            value = typed_value(variable, p.value) if kind == "Integer" else parse_value(p.type, p.value)
            try:
                if self.fmi3:
                    # an FMI 3.0 Enumeration is set with fmi3SetInt64; every other type by its own name
                    getattr(self.fmu, f"set{'Int64' if variable.type == 'Enumeration' else variable.type}")(vr, [value])
                    status = 0
                elif kind == "Real":
                    status = self.fmu.fmi2SetReal(self.component, value_references(vr), 1, (fmi2Real * 1)(value))
                else:
                    getattr(self.fmu, f"set{kind}")(vr, [value])
                    status = 0
            except Exception as exc:  # FMPy raises FMICallException on fmi2Error
                raise ValueError(f"{where} = {p.value!r}: rejected by {self.name}: {self.last_log() or exc}") from None
            if status > 1:
                raise ValueError(f"{where} = {p.value!r}: rejected by {self.name}: {self.last_log()}")
            self.applied[p.name] = p.value

    def apply_text(self, values: dict, source: str) -> None:
        """Set parameters given without a type (``NAME=VALUE`` text): each value is read as its variable's type.

        Parameters
        ----------
        values : dict
            ``{variable name: value}``; a value is used as its text, ``str(value)`` (an Enumeration's:
            its item's name or value).
        source : str
            Where the values come from, the start of every message (as an .ssv path is for :meth:`apply`).

        Raises
        ------
        ValueError
            As :meth:`apply`: unknown variable, not settable, not a value of its type, or rejected by the FMU.
        """
        parameters = []
        for name, value in values.items():
            variable = self.variables.get(name)
            # an unknown name keeps a placeholder type: settable_variable refuses it by name first
            kind = _parameter_type(variable) if variable is not None else "String"
            parameters.append(Parameter(name, kind, str(value)))
        self.apply(ParameterBinding(source, tuple(parameters)))

    def effective_value(self, name: str, item_names: bool = False):
        """The typed value of parameter ``name``: the last one applied, else the FMU's start value.

        An Enumeration's value is its item's value (an int), or with ``item_names`` the item's name.
        """
        variable = self.variables[name]
        value = typed_value(variable, self.applied.get(name, variable.start))
        items = enumeration_items(variable)
        return item_name(value, items) if item_names and items is not None else value

    # ----------------------------------------------------------------------------------------
    # The calls of the step loop, by FMI version

    def value_arguments(self, vrs, count, values) -> tuple:
        """The arguments of :attr:`set_real` and :attr:`get_real` (``fmi2SetReal`` / ``fmi3SetFloat64``, ``Get``)
        for ``count`` values.

        ``count`` is a ``ctypes.c_size_t``; FMI 3.0 takes it twice (value references and values, scalars here).
        """
        return (self.handle, vrs, count, values, count) if self.fmi3 else (self.handle, vrs, count, values)

    def step_arguments(self, time, step_size) -> tuple:
        """The arguments of :attr:`do_step` from ``time`` over ``step_size`` (both ``ctypes.c_double``, read at
        each call): FMI 3.0 adds the four results, kept here (:meth:`step_request`)."""
        if not self.fmi3:
            return (self.handle, time, step_size, 1)
        event, terminate, early = self._step_flags
        return (self.handle, time, step_size, fmi3Boolean(True), ctypes.byref(event), ctypes.byref(terminate),
                ctypes.byref(early), ctypes.byref(self._last_time))

    def step_request(self) -> str:
        """After an FMI 3.0 ``fmi3DoStep``: handle what the FMU asked for; a non-empty reason ends the run.

        ``eventHandlingNeeded``: an event iteration without clocks (event mode, ``fmi3UpdateDiscreteStates``
        until done, step mode); ``terminateSimulation``: the reason to stop. An early return is never
        allowed (``earlyReturnAllowed`` false) and so never asked for.
        """
        event, terminate, _ = self._step_flags
        if terminate.value:
            return "fmi3DoStep asked to terminate the simulation"
        if event.value:
            if not self.in_event_mode:
                if self._enter_event_mode(self.handle) > 1:
                    return "fmi3EnterEventMode"
                self.in_event_mode = True
            return self.leave_event_mode()
        return ""

    def tick(self, set_args) -> str:
        """One tick of the input clocks: event mode, the inputs (``set_args`` of :meth:`value_arguments`, or None),
        ``fmi3SetClock`` of every input clock, the event iteration, step mode.

        Returns
        -------
        str
            The FMI call that failed, or the FMU's request to terminate; empty when the tick succeeded.
        """
        if not self.in_event_mode:
            if self._enter_event_mode(self.handle) > 1:
                return "fmi3EnterEventMode"
            self.in_event_mode = True
        if set_args is not None and self.set_real(*set_args) > 1:
            return "fmi3SetFloat64 (event mode)"
        if self._set_clock(self.handle, self._clock_vrs, self._clock_count, self._clocks_active) > 1:
            return "fmi3SetClock"
        return self.leave_event_mode()

    def leave_event_mode(self) -> str:
        """The event iteration (``fmi3UpdateDiscreteStates`` until no discrete state needs an update, at most
        :data:`MAX_EVENT_ITERATIONS` calls), then ``fmi3EnterStepMode``; the failure as in :meth:`tick`."""
        need, terminate, nominals, values, defined = self._event_flags
        for _ in range(MAX_EVENT_ITERATIONS):
            if self._update(self.handle, ctypes.byref(need), ctypes.byref(terminate), ctypes.byref(nominals),
                            ctypes.byref(values), ctypes.byref(defined), ctypes.byref(self._next_time)) > 1:
                return "fmi3UpdateDiscreteStates"
            if terminate.value:
                return "fmi3UpdateDiscreteStates asked to terminate the simulation"
            if not need.value:
                break
        else:
            return f"fmi3UpdateDiscreteStates (still discreteStatesNeedUpdate after {MAX_EVENT_ITERATIONS} calls)"
        if self._enter_step_mode(self.handle) > 1:
            return "fmi3EnterStepMode"
        self.in_event_mode = False
        return ""

    # ----------------------------------------------------------------------------------------
    # Life cycle

    def setup_experiment(self, start_time: float) -> None:
        """FMI 2.0 ``setupExperiment(start)`` without a stop time; FMI 3.0 keeps it for :meth:`enter_initialization`."""
        self._start_time = float(start_time)
        if not self.fmi3:
            self._call(self.fmu.setupExperiment, "fmi2SetupExperiment", startTime=self._start_time)

    def enter_initialization(self) -> None:
        """Enter initialisation mode (FMI 3.0 with the start time of :meth:`setup_experiment`, no stop time)."""
        if self.fmi3:
            self._call(self.fmu.enterInitializationMode, "fmi3EnterInitializationMode", startTime=self._start_time)
        else:
            self._call(self.fmu.enterInitializationMode, "fmi2EnterInitializationMode")

    def exit_initialization(self) -> None:
        """Exit initialisation mode; an FMI 3.0 FMU with input clocks is then in event mode (:attr:`in_event_mode`)."""
        if self.fmi3:
            self._call(self.fmu.exitInitializationMode, "fmi3ExitInitializationMode")
            self.in_event_mode = bool(self.clocks)
        else:
            self._call(self.fmu.exitInitializationMode, "fmi2ExitInitializationMode")

    def _call(self, method, call: str, **arguments) -> None:
        """An FMPy method whose fmi*Error FMPy raises as FMICallException: a RuntimeError with the FMU's log line."""
        try:
            method(**arguments)
        except FMICallException as exc:
            raise RuntimeError(f"{self.name}: {call} returned {_status_name(exc.status, self._status_names)}: "
                               f"{self.last_log()}") from None

    def check(self, status: int, call: str) -> None:
        """Raise RuntimeError with the FMU's last log line if ``status`` is worse than a warning."""
        if status > 1:
            raise RuntimeError(f"{self.name}: {call} returned {_status_name(status, self._status_names)}: "
                               f"{self.last_log()}")

    def free(self) -> None:
        """Terminate and free the instance (ignoring a failure to terminate an errored FMU); a second call does
        nothing."""
        if self._freed:
            return
        self._freed = True
        if not getattr(self, "component", None):  # never fmi2Terminate/fmi2FreeInstance a NULL instance
            _LOGS.pop(self._environment, None)
            self._remove_owned_dir()
            return
        try:
            if not self._terminated:
                self._terminated = True
                (self.fmu.fmi3Terminate if self.fmi3 else self.fmu.fmi2Terminate)(self.component)
        except Exception:
            pass
        finally:
            try:
                self.fmu.freeInstance()
            except Exception:
                pass
            _LOGS.pop(self._environment, None)
            self._remove_owned_dir()

    def _remove_owned_dir(self) -> None:
        if self._owned_dir is not None:
            shutil.rmtree(self._owned_dir, ignore_errors=True)
            self._owned_dir = None
