"""The slave base class: what a Python model implements to become an FMI 2.0 co-simulation FMU.

Example
-------
A first-order lag ``y' = (k u - y) / tau``, one Euler step per communication step::

    from pyfmu_build import Slave, Real, Integer, Boolean, String

    class Lag(Slave):
        '''First-order lag.'''

        default_experiment = {"start_time": 0.0, "stop_time": 1.0, "step_size": 1e-3}

        k = Real(1.0, causality="parameter", variability="tunable", description="gain")
        tau = Real(0.1, causality="parameter", unit="s", description="time constant")
        u = Real(0.0, causality="input", description="input signal")
        y = Real(causality="output", description="lagged signal")
        steps = Integer(causality="output", initial="exact", start=0)
        frozen = Boolean(False, causality="input", variability="discrete")
        label = String("lag", causality="parameter")

        def setup(self, start_time):
            # parameters and inputs hold their initial values here; compute the initial outputs
            self.y = 0.0
            self.steps = 0

        def step(self, time, step_size):
            if not self.frozen:
                self.y += step_size * (self.k * self.u - self.y) / self.tau
            self.steps += 1

Build it with ``pyfmu-build lag.py --out build/`` (or :func:`pyfmu_build.build_fmu`).

The same class runs without any FMU, which is how to unit-test a slave::

    lag = Lag()
    lag.u = 1.0
    lag.setup(0.0)
    lag.step(0.0, 0.01)
    assert abs(lag.y - 0.1) < 1e-12

Life cycle (what the C wrapper calls)
-------------------------------------
- ``fmi2Instantiate``: the class is instantiated (``__init__``), every variable holds its start
  value (zero/False/"" when ``initial='calculated'``).
- ``fmi2Set*`` before and during initialisation change parameters and inputs (FMI rules apply);
  the slave's ``set_by_host()`` lists the variables so set (whatever their value).
- ``setup(start_time)``: called at ``fmi2ExitInitializationMode`` and, during initialisation mode,
  before the first ``fmi2Get*`` and before any ``fmi2Get*`` that follows a ``fmi2Set*`` (so the
  host sees consistent initial outputs); a repeated setup is preceded by ``teardown()``.
  It may therefore run more than once per simulation: compute everything from the parameters and
  inputs, do not accumulate.
- ``step(time, step_size)``: one call per ``fmi2DoStep``; advance from ``time`` to
  ``time + step_size`` (the step size may change from call to call). Return ``None``/``True`` on
  success, or ``False`` to refuse the step (``fmi2Discard``; the host is told to stop via
  ``fmi2GetBooleanStatus(fmi2Terminated)``). An exception is ``fmi2Error`` with its traceback
  sent to the host's logger. A step may assign outputs, locals and calculated parameters; the
  parameters and inputs are the host's while stepping, and the wrapper does not read them back
  after a step (a later fmi2Terminate or fmi2GetFMUstate warns about any that a step assigned).
- ``teardown()``: at ``fmi2Terminate``, at ``fmi2Reset`` and at ``fmi2FreeInstance`` (once per
  ``setup``).
- ``fmi2Reset`` builds a fresh instance of the class (start values again, nothing set by the host).

Variables are plain instance attributes: read and assign them like any attribute (a Real takes
anything ``float()`` accepts, an Integer anything with ``__index__``, a Boolean any truth value,
a String a ``str``, an Enumeration one of its item names; a wrong type is an fmi2Error naming the
variable after the call). Do not ``del`` them. Keep the other state in ordinary attributes, created
in ``setup``.

Variables that belong together can be declared as one group, a class attribute holding a
:class:`~pyfmu_build.variables.RealBlock` (Reals read and written at once, the fast way to move
many values in ``step``) or a :class:`~pyfmu_build.variables.VariableGroup` (any declarations
under their names); each variable of the group becomes a class attribute of its own name, in the
group's order at the group's place::

    class Mixer(Slave):
        inputs = RealBlock(["a", "b", "c"], "input", units="m", descriptions=lambda name: f"input {name}")
        total = Real(causality="output", unit="m")

        def step(self, time, step_size):
            self.total = sum(Mixer.inputs.read(self))

A sampled slave may declare its sample instants as a periodic input clock, a class attribute holding a
:class:`~pyfmu_build.clocks.Clock`: in an FMI 3.0 build the host ticks it in event mode and ``step`` runs at the
ticks (``fmi3DoStep`` holds the outputs); FMI 2.0 has no clocks (see that module).

State (``fmi2GetFMUstate``/``fmi2SerializeFMUstate``) is every variable value plus ``snapshot()``:
plain data (None, bool, int, float, str, bytes, lists, tuples and dicts of these, numpy arrays and
scalars of numeric dtypes; :mod:`pyfmu_build.state_format`). By default it is a copy of the
instance's other attributes, which must then be plain data; a slave holding other objects (a
model object, a solver) overrides ``snapshot``/``restore`` to save their plain state and rebuild
them. No pickle and no deep copy is involved.

Model Exchange: a slave that declares continuous states and their derivatives also becomes a Model
Exchange FMU (the same archive, FMI 2.0 or 3.0); the host integrates, setting the time, the states and the
inputs, and the wrapper calls ``derivatives(time)`` when it reads values that depend on them::

    class Decay(Slave):
        rate = Real(2.0, causality="parameter")
        x = Real(1.0, causality="output", initial="exact")   # the state
        der_x = Real(causality="local", name="der(x)")       # its derivative
        state_derivatives = {"x": "der_x"}

        def derivatives(self, time):     # from the states (as the host set them), inputs, parameters
            self.der_x = -self.rate * self.x

        def step(self, time, step_size):   # co-simulation, as before
            self.x *= math.exp(-self.rate * step_size)
"""

from __future__ import annotations

import operator
from pathlib import Path

from .clocks import declared_clocks
from .state_format import plain_copy
from .variables import (
    KINDS,
    SET_INITIALIZATION,
    SET_INSTANTIATED,
    Boolean,
    Enumeration,
    Integer,
    Real,
    RealBlock,
    String,
    Variable,
    VariableGroup,
    is_identifier,
)

_LOG_LEVELS = {"info": 0, "warning": 1}
#: Attributes the runtime sets on every slave (services, not state).
_SERVICE_ATTRIBUTES = frozenset({"instance_name", "resources"})


class Slave:
    """Base class of a Python co-simulation slave. Subclass it, declare variables, implement step.

    Class attributes a subclass may set
    -----------------------------------
    model_identifier : str
        The FMU's modelIdentifier (file name of the binary, a C identifier); default: class name.
    description : str
        The model's description; default: first line of the class docstring.
    default_experiment : dict
        Keys among "start_time", "stop_time", "step_size", "tolerance" (DefaultExperiment).
    bundle : tuple of str
        Top-level modules/packages the slave imports that must travel inside the FMU (for example
        ``("quav_ftc",)``). A name is looked up next to the slave file first, then on ``sys.path``
        of the building interpreter. Inside the FMU they are imported under a name private to the
        FMU, so two FMUs bundling different versions of a module do not collide.
    can_get_and_set_state : bool
        Whether the FMU offers fmi2Get/SetFMUstate and serialisation (default True).
    output_dependencies : dict
        Output attribute -> the input attributes its value depends on at a communication point
        (written as ``dependencies`` of the output in ModelStructure/Outputs). ``()`` declares
        that the output depends on no input: no direct feedthrough. An output left out declares
        nothing, which FMI reads as "depends on every input". The wrapper recomputes outputs only
        in ``fmi2DoStep`` (and in ``setup`` during initialisation), so setting an input never
        changes an output before the next step: ``()`` is true of every output of such a slave.
    initial_dependencies : dict
        Initial unknown attribute (an output with initial "approx"/"calculated", or a calculated
        parameter) -> the input attributes its value after ``setup`` depends on in initialisation
        mode (``ModelStructure/InitialUnknowns``). The builder writes them with every variable whose
        initial is "exact" (the parameters: ``setup`` may read any of them), as FMI 2.0's Knowns of
        initialisation. An output left out takes its ``output_dependencies`` entry; an unknown with
        neither declares nothing ("depends on every Known"). ``()`` says that ``setup`` reads no
        input: the plant's initial states, the outputs of a source. A slave whose ``setup`` computes
        outputs from inputs (an initial probe) must list those inputs here.
    state_derivatives : dict
        Model Exchange: continuous-state attribute -> the attribute of its derivative, in the order of the
        continuous-state vector. A state is a continuous Real output or local, a derivative a continuous Real
        output or local that :meth:`derivatives` computes (initial "calculated" or "approx"), of one state only.
        A slave that declares them gets a Model Exchange interface beside co-simulation in the same FMU (the
        host integrates the states from ``derivatives(time)``; ``step`` still serves co-simulation). A
        declaration FMI cannot express is a ``ValueError`` naming it when the class is defined.

    Enumeration variables (:class:`~pyfmu_build.variables.Enumeration`) that name the same
    ``declared_type`` must give the same items: the type is written once in TypeDefinitions.

    A subclass rarely needs ``__init__`` (create state in ``setup``); one that defines it must
    accept ``**kwargs`` and call ``super().__init__(**kwargs)`` first.

    Attributes available to a running slave
    ---------------------------------------
    instance_name : str
        The instance name given by the host.
    resources : pathlib.Path or None
        The FMU's resources directory (None when run outside an FMU).
    """

    model_identifier: str = ""
    description: str = ""
    default_experiment: dict = {}
    bundle: tuple = ()
    can_get_and_set_state: bool = True
    output_dependencies: dict = {}
    initial_dependencies: dict = {}
    state_derivatives: dict = {}

    #: Filled per subclass: [(variable, value_reference)] in value-reference order.
    _pyfmu_variables: list = []
    _pyfmu_counts: tuple = (0, 0, 0, 0)
    _pyfmu_attributes: frozenset = frozenset()
    #: output_dependencies checked: {output attribute: input attributes in value-reference order}
    _pyfmu_output_dependencies: dict = {}
    #: initial unknown attribute -> its input attributes in value-reference order (declared or from
    #: output_dependencies); an initial unknown absent here depends on every Known
    _pyfmu_initial_dependencies: dict = {}
    #: declared type name -> item names, in the order the types are first used
    _pyfmu_enumeration_types: dict = {}
    #: the declared Clock (pyfmu_build.clocks), at most one
    _pyfmu_clocks: tuple = ()
    #: state_derivatives checked: ((state attribute, derivative attribute), ...) in the continuous-state order
    _pyfmu_states: tuple = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        _expand_groups(cls)
        declared = {}
        for klass in reversed(cls.__mro__):
            for attribute, value in _own_declarations(klass):
                declared.pop(attribute, None)
                declared[attribute] = value
        by_type = {kind: [] for kind in KINDS}
        for variable in declared.values():
            if vars(cls).get(variable.attribute) is variable:
                variable.validate(cls.__name__)
            by_type[variable.kind].append(variable)
        table, names, counts = [], {}, []
        for kind in KINDS:
            for index, variable in enumerate(by_type[kind]):
                if variable.index not in (-1, index):
                    raise ValueError(f"{cls.__name__}.{variable.attribute}: a variable object can be "
                                     "declared in one class only (declare a new one per attribute)")
                if variable.name in names:
                    raise ValueError(f"{cls.__name__}: FMI name '{variable.name}' is declared twice "
                                     f"(attributes {names[variable.name]} and {variable.attribute})")
                names[variable.name] = variable.attribute
                variable.index = index
                table.append((variable, len(table)))
            counts.append(len(by_type[kind]))
        cls._pyfmu_variables = table
        cls._pyfmu_counts = tuple(counts)
        cls._pyfmu_attributes = frozenset(variable.attribute for variable, _ in table)
        if cls.model_identifier and not is_identifier(cls.model_identifier):
            raise ValueError(f"{cls.__name__}.model_identifier {cls.model_identifier!r} is not a C identifier")
        cls._pyfmu_enumeration_types = _enumeration_types(cls, names)
        cls._pyfmu_output_dependencies = _checked_dependencies(cls, declared)
        cls._pyfmu_initial_dependencies = _checked_initial_dependencies(cls, declared)
        cls._pyfmu_clocks = declared_clocks(cls)
        cls._pyfmu_states = _checked_state_derivatives(cls, declared)
        unknown = set(cls.default_experiment) - {"start_time", "stop_time", "step_size", "tolerance"}
        if unknown:
            raise ValueError(f"{cls.__name__}.default_experiment: unknown keys {sorted(unknown)} "
                             "(allowed: start_time, stop_time, step_size, tolerance)")

    def __init__(self, *, instance_name: str = "standalone", resources: Path | None = None):
        self.instance_name = instance_name
        self.resources = resources
        self._pyfmu_log = []
        #: attribute names of the variables the host set before initialisation ended (set_by_host)
        self._pyfmu_set_by_host = set()
        self._pyfmu_reset_values()

    # ------------------------------------------------------------------ methods to override
    def setup(self, start_time: float) -> None:
        """Compute initial outputs from parameters and inputs (may run more than once)."""

    def step(self, time: float, step_size: float) -> bool | None:
        """Advance the model from ``time`` to ``time + step_size``; return False to refuse."""
        raise NotImplementedError(f"{type(self).__name__} must implement step(time, step_size)")

    def derivatives(self, time: float) -> None:
        """Model Exchange: compute the derivative variables (and every output and local that depends on the states)
        from the states, inputs and parameters at ``time``; the host integrates (see ``state_derivatives``)."""
        raise NotImplementedError(f"{type(self).__name__} must implement derivatives(time) (it declares "
                                  "state_derivatives)")

    def teardown(self) -> None:
        """Release what setup() acquired."""

    def _pyfmu_is_own_state(self, key: str) -> bool:
        return (not key.startswith("_pyfmu_") and key not in type(self)._pyfmu_attributes
                and key not in _SERVICE_ATTRIBUTES)

    def snapshot(self):
        """Everything besides the variables that defines the slave's state, as plain data.

        The default copies the instance's own attributes (those that are not variables; created in
        ``setup``), each of which must be plain data: None, bool, int, float, str, bytes, lists,
        tuples and dicts of these, numpy arrays and scalars of numeric dtypes (TypeError naming the
        attribute otherwise). Override it (with :meth:`restore`) when the slave holds other objects:
        return their plain state (numbers, arrays) and rebuild the objects in ``restore``. The
        result is kept as it is (no copy), so return fresh objects, not ones the slave changes later.
        """
        return {key: plain_copy(value, f"attribute {key!r}") for key, value in vars(self).items()
                if self._pyfmu_is_own_state(key)}

    def restore(self, snapshot) -> None:
        """Undo to a ``snapshot()`` result; the variables hold the state's values already.

        The snapshot may come from a serialized state, so check it: a ValueError or TypeError refuses
        the state with its message, and the instance's attributes are put back as they were. It may
        be restored more than once: do not keep its mutable parts (copy them), and build new objects
        rather than changing the current ones in place. The default takes a dict of attributes as the
        default :meth:`snapshot` makes it.
        """
        if type(snapshot) is not dict:
            raise ValueError(f"the snapshot is {type(snapshot).__name__}, not a dict of attributes")
        for key in snapshot:
            shadowed = getattr(type(self), key, None) if type(key) is str else None
            if type(key) is not str or not key.isidentifier() or not self._pyfmu_is_own_state(key) \
                    or callable(shadowed) or isinstance(shadowed, (property, Variable, VariableGroup)):
                # (a plain value would shadow a method or a declaration of the class)
                raise ValueError(f"the snapshot names {key!r}, which is not an attribute of the slave's own state")
        copies = {key: plain_copy(value, f"attribute {key!r}") for key, value in snapshot.items()}
        for key in [key for key in vars(self) if self._pyfmu_is_own_state(key)]:
            del self.__dict__[key]
        self.__dict__.update(copies)

    # ------------------------------------------------------------------ services
    def log(self, message: str, level: str = "info") -> None:
        """Send ``message`` to the host's logger after the current FMI call.

        ``level`` is "info" (shown when the host enables debug logging) or "warning" (always
        shown; the FMI call then returns fmi2Warning). To fail a call, raise an exception.
        """
        if level not in _LOG_LEVELS:
            raise ValueError(f"log level must be one of {sorted(_LOG_LEVELS)}, not {level!r}")
        self._pyfmu_log.append((_LOG_LEVELS[level], str(message)))

    def set_by_host(self) -> frozenset:
        """Attribute names of the variables the host set before initialisation ended.

        Every variable an ``fmi2Set*`` call changed in the states Instantiated and
        InitializationMode counts, whatever the value (its start value too); what the host sets
        while stepping does not. The record starts empty at instantiation and at ``fmi2Reset``
        and is part of the FMU state. It is complete when ``setup`` runs, so ``setup`` can tell a
        parameter the host chose from one left at its start value. Outside an FMU,
        :meth:`apply_host_values` does what the host's ``fmi2Set*`` does.
        """
        return frozenset(self._pyfmu_set_by_host)

    def apply_host_values(self, **values) -> None:
        """Set variables as a host's ``fmi2Set*`` before the end of initialisation does (outside an FMU).

        Each keyword is a variable's attribute name: the value is converted as the wrapper passes
        it (a Real a float, an Integer an int, a Boolean a bool, a String a str, an Enumeration the
        item's name, given by name or by value) and the name is recorded in :meth:`set_by_host`.
        ValueError for a name that is not a variable the host may set before initialisation ends
        (FMI 2.0: start-valued variables and inputs), or a value that is not an item of an Enumeration.
        """
        by_attribute = {variable.attribute: variable for variable, _ in type(self)._pyfmu_variables}
        for name, value in values.items():
            variable = by_attribute.get(name)
            if variable is None:
                raise ValueError(f"{type(self).__name__} has no variable {name!r}")
            if not variable.settable_in & (SET_INSTANTIATED | SET_INITIALIZATION):
                raise ValueError(f"{type(self).__name__}.{name} ({variable.causality}, initial={variable.initial!r}) "
                                 "cannot be set by the host before the end of initialisation")
            if isinstance(variable, Enumeration):
                try:
                    converted = variable.item(value)
                except ValueError as exc:
                    raise ValueError(f"{type(self).__name__}.{name}: {exc}") from None
            else:
                converted = _HOST_CONVERSION[variable.type_name](value, name)
            self.__dict__[name] = converted
            self._pyfmu_set_by_host.add(name)

    @classmethod
    def variables(cls) -> list:
        """The declared variables as ``[(variable, value_reference)]`` in value-reference order."""
        return list(cls._pyfmu_variables)

    # ------------------------------------------------------------------ internals
    def _pyfmu_reset_values(self) -> None:
        """Give every variable its start value (zero/False/"" when calculated)."""
        for variable, _ in type(self)._pyfmu_variables:
            self.__dict__[variable.attribute] = variable.initial_value


def _expand_groups(cls) -> None:
    """Make every variable of the groups in ``cls``'s own body a class attribute of its name.

    ValueError when a name is defined already: by the class body or by an earlier group.
    """
    for attribute, group in list(vars(cls).items()):
        if not isinstance(group, VariableGroup):
            continue
        for name, variable in group.variables.items():
            if name in vars(cls):
                raise ValueError(f"{cls.__name__}.{attribute}: variable {name!r} of the {type(group).__name__} is "
                                 "defined already in the class (by its body or another group)")
            setattr(cls, name, variable)
            variable.__set_name__(cls, name)


def _own_declarations(klass):
    """``(attribute, variable)`` declared in ``klass``'s own body, in order, each group's variables at its place."""
    declared = {}
    for attribute, value in vars(klass).items():
        if isinstance(value, VariableGroup):
            declared.update(value.variables)
        elif isinstance(value, Variable) and attribute not in declared:
            # (a group's variable, already listed at the group's place, is also a class attribute)
            declared[attribute] = value
    return declared.items()


def _float(value, name):
    return float(value)


def _integer(value, name):
    return operator.index(value)


def _boolean(value, name):
    return bool(value)


def _string(value, name):
    if not isinstance(value, str):
        raise ValueError(f"String variable {name!r} takes a str, not {type(value).__name__}")
    return value


_HOST_CONVERSION = {"Real": _float, "Integer": _integer, "Boolean": _boolean, "String": _string}


def _enumeration_types(cls, names: dict) -> dict:
    """``{declared type: items}`` of the Enumeration variables; ValueError for a type given two item lists,
    or named like a variable (FMI 2.0: a SimpleType's name differs from every ScalarVariable's)."""
    types, users = {}, {}
    for variable, _ in cls._pyfmu_variables:
        if not isinstance(variable, Enumeration):
            continue
        known = types.setdefault(variable.declared_type, variable.items)
        users.setdefault(variable.declared_type, variable.attribute)
        if known != variable.items:
            raise ValueError(f"{cls.__name__}.{variable.attribute}: the Enumeration type {variable.declared_type!r} "
                             f"has the items {list(known)} (as declared by {users[variable.declared_type]}), not "
                             f"{list(variable.items)}; give the type another name")
        if variable.declared_type in names:
            raise ValueError(f"{cls.__name__}.{variable.attribute}: the Enumeration type name "
                             f"{variable.declared_type!r} is the name of a variable; FMI 2.0 wants them distinct")
    return types


def _checked_input_lists(cls, field: str, shape: str, declared: dict, key_error, inputs_note: str) -> dict:
    """``cls.<field>`` (key -> input attribute names) validated, each list ordered by value reference.

    ``key_error(variable)`` says why a key's variable cannot be one (None when it can); every error
    is a ValueError naming the class, the field and the entry.
    """
    mapping = getattr(cls, field)
    if not isinstance(mapping, dict):
        raise ValueError(f"{cls.__name__}.{field} must be a dict ({shape} -> inputs), not {type(mapping).__name__}")
    by_attribute = {variable.attribute: (variable, reference) for variable, reference in cls._pyfmu_variables}
    checked = {}
    for key, inputs in mapping.items():
        reason = key_error(declared.get(key))
        if reason:
            raise ValueError(f"{cls.__name__}.{field}: key {key!r} must be {reason}")
        if isinstance(inputs, str) or not hasattr(inputs, "__iter__"):
            raise ValueError(f"{cls.__name__}.{field}[{key!r}] must be a tuple of input attribute names, "
                             f"not {inputs!r}")
        for name in inputs:
            source = by_attribute.get(name) if isinstance(name, str) else None
            if source is None or source[0].causality != "input":
                what = "not a declared variable" if source is None else f"causality {source[0].causality!r}"
                raise ValueError(f"{cls.__name__}.{field}[{key!r}]: {name!r} must be an input attribute "
                                 f"({what}); {inputs_note}")
        checked[key] = tuple(sorted(set(inputs), key=lambda name: by_attribute[name][1]))
    return checked


def _checked_dependencies(cls, declared: dict) -> dict:
    """``cls.output_dependencies`` validated, each list ordered by value reference; ValueError names the entry."""
    def key_error(variable):
        if variable is None or variable.causality != "output":
            what = "not a declared variable" if variable is None else f"causality {variable.causality!r}"
            return f"an output attribute ({what})"
        return None

    return _checked_input_lists(cls, "output_dependencies", "output", declared, key_error,
                                "FMI 2.0 lists only inputs as what an output depends on")


def is_initial_unknown(variable) -> bool:
    """Whether FMI 2.0 lists ``variable`` in ModelStructure/InitialUnknowns (outputs with initial approx or
    calculated, and calculated parameters)."""
    return (variable.causality == "output" and variable.initial in ("approx", "calculated")) \
        or variable.causality == "calculatedParameter"


def _checked_initial_dependencies(cls, declared: dict) -> dict:
    """``cls.initial_dependencies`` validated and completed from ``output_dependencies`` (see Slave)."""
    def key_error(variable):
        if variable is None or not is_initial_unknown(variable):
            what = ("not a declared variable" if variable is None
                    else f"causality {variable.causality!r}, initial {variable.initial!r}")
            return ("an initial unknown: an output with initial 'approx' or 'calculated', or a calculatedParameter "
                    f"({what})")
        return None

    checked = _checked_input_lists(cls, "initial_dependencies", "initial unknown", declared, key_error,
                                   "the parameters are listed by the builder")
    by_attribute = {variable.attribute: variable for variable, _ in cls._pyfmu_variables}
    for output, inputs in cls._pyfmu_output_dependencies.items():
        if output not in checked and is_initial_unknown(by_attribute[output]):
            checked[output] = inputs
    return checked


def _state_problem(variable) -> str | None:
    """Why ``variable`` cannot be a continuous state (None when it can)."""
    if variable.type_name != "Real":
        return f"a Real: a continuous state is a real number (FMI Real/Float64), not {variable.type_name}"
    if variable.causality not in ("output", "local"):
        return (f"an output or a local: the integrator sets a state, so it cannot have causality "
                f"{variable.causality!r}")
    if variable.variability != "continuous":
        return f"continuous: a continuous state changes between events, not variability {variable.variability!r}"
    return None


def _derivative_problem(variable) -> str | None:
    """Why ``variable`` cannot be the derivative of a continuous state (None when it can)."""
    if variable.type_name != "Real":
        return f"a Real: a derivative is a real number, not {variable.type_name}"
    if variable.causality not in ("output", "local"):
        return f"an output or a local that derivatives() computes, not causality {variable.causality!r}"
    if variable.variability != "continuous":
        return f"continuous, not variability {variable.variability!r}"
    if variable.initial == "exact":
        return "computed (initial 'calculated' or 'approx'), not initial 'exact': derivatives() computes it"
    return None


def _checked_state_derivatives(cls, declared: dict) -> tuple:
    """``cls.state_derivatives`` validated: ``((state, derivative), ...)`` in its order; ValueError names the entry."""
    mapping, field = cls.state_derivatives, f"{cls.__name__}.state_derivatives"
    if not isinstance(mapping, dict):
        raise ValueError(f"{field} must be a dict (state attribute -> derivative attribute), not "
                         f"{type(mapping).__name__}")
    implements = cls.derivatives is not Slave.derivatives
    if not mapping:
        if implements:
            raise ValueError(f"{cls.__name__} implements derivatives(time) but declares no state_derivatives: map each "
                             "continuous state to its derivative variable, or drop the method")
        return ()
    if not implements:
        raise ValueError(f"{field} declares continuous states, but {cls.__name__} does not implement "
                         "derivatives(time), which computes their derivatives")
    derivative_of = {}
    for state, derivative in mapping.items():
        variable = declared.get(state) if isinstance(state, str) else None
        reason = "not a declared variable" if variable is None else _state_problem(variable)
        if reason:
            raise ValueError(f"{field}: the state {state!r} must be " + (
                f"a declared Real variable ({reason})" if variable is None else reason))
        if derivative is None:
            raise ValueError(f"{field}: the state {state!r} has no derivative; map it to the Real local or output that "
                             "derivatives(time) computes")
        target = declared.get(derivative) if isinstance(derivative, str) else None
        reason = "a declared variable" if target is None else _derivative_problem(target)
        if reason:
            raise ValueError(f"{field}[{state!r}]: the derivative {derivative!r} must be {reason}")
        if derivative in mapping:
            raise ValueError(f"{field}[{state!r}]: the derivative {derivative!r} is a continuous state itself; "
                             "declare a variable of its own for the derivative")
        if derivative in derivative_of:
            raise ValueError(f"{field}[{state!r}]: {derivative!r} is the derivative of {derivative_of[derivative]!r} "
                             "already; each state needs a derivative of its own")
        derivative_of[derivative] = state
    return tuple(mapping.items())


__all__ = ["Slave", "Real", "Integer", "Enumeration", "Boolean", "String", "RealBlock", "VariableGroup"]
