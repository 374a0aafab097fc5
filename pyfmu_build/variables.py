"""Variable declarations of a slave: ``Real``, ``Integer``, ``Enumeration``, ``Boolean`` and ``String``, and groups.

Each declaration is placed in the class body of a :class:`~pyfmu_build.slave.Slave` subclass and
records the FMI 2.0 attributes of one scalar variable. A :class:`VariableGroup` (any variables
under their own names) or a :class:`RealBlock` (a run of Real variables read and written
together) assigned to one class attribute declares each of its variables as if it were written
out in the class body at that place, in the group's order. On an instance the variable is a plain
instance attribute (``self.u``), as fast to read and write as any attribute. The C wrapper keeps
the values the host sees in its own arrays, so ``fmi2GetReal``/``fmi2SetReal`` (and the Integer
and Boolean variants) never enter Python; it copies the inputs the host changed into the
instance's ``__dict__`` before calling the slave and reads the values back after it (after a
step only those :attr:`Variable.changes_in_step` marks).

An :class:`Enumeration` is an FMI 2.0 Enumeration: a declared type (``TypeDefinitions``) whose items
are numbered 1..N, got and set by the host through ``fmi2GetInteger``/``fmi2SetInteger`` with the
item's value. The slave sees the item's *name* (a ``str``); the C wrapper translates at its copies
and refuses a value outside 1..N with fmi2Error.

The combinations of causality, variability and initial follow the FMI 2.0 standard
(section 2.2.7, tables of allowed combinations); anything else raises ``ValueError`` when the
class is defined, naming the variable.
"""

from __future__ import annotations

import keyword
import math
import operator
import re

CAUSALITIES = ("parameter", "calculatedParameter", "input", "output", "local")
VARIABILITIES = ("constant", "fixed", "tunable", "discrete", "continuous")
INITIALS = ("exact", "approx", "calculated")

#: causality -> variabilities FMI 2.0 allows for it ("independent" is the time, passed to step()).
_ALLOWED_VARIABILITY = {
    "parameter": ("fixed", "tunable"),
    "calculatedParameter": ("fixed", "tunable"),
    "input": ("discrete", "continuous"),
    "output": ("constant", "discrete", "continuous"),
    "local": ("constant", "fixed", "tunable", "discrete", "continuous"),
}

#: (causality, variability) -> (allowed initial values, default initial); None = no initial attribute.
def _initial_rule(causality: str, variability: str) -> tuple[tuple, str | None]:
    if variability == "constant":
        return ("exact",), "exact"
    if causality == "parameter":
        return ("exact",), "exact"
    if causality == "calculatedParameter":
        return ("approx", "calculated"), "calculated"
    if causality == "input":
        return (None,), None
    if causality == "local" and variability in ("fixed", "tunable"):
        return ("approx", "calculated"), "calculated"
    return ("exact", "approx", "calculated"), "calculated"


# Settable-state bits, shared with the C wrapper (PYFMU_SET_* in c/values.c).
SET_INSTANTIATED = 1
SET_INITIALIZATION = 2
SET_STEP = 4

_FMI_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\[\]]*$")
#: A variable name may also be ``der(name)``, the usual FMI name of a state derivative.
_DERIVATIVE_NAME = re.compile(r"^der\([A-Za-z_][A-Za-z0-9_.\[\]]*\)$")


class Variable:
    """One scalar FMI variable declared in a slave class body.

    Parameters
    ----------
    start : value, optional
        Start value. Required (defaulting to zero/false/empty) for inputs, parameters and
        variables with ``initial`` "exact" or "approx"; not allowed when ``initial`` is
        "calculated".
    causality : str
        "parameter", "calculatedParameter", "input", "output" or "local" (default).
    variability : str, optional
        "constant", "fixed", "tunable", "discrete" or "continuous". Default: "fixed" for
        (calculated) parameters, "continuous" for other Real variables, "discrete" otherwise.
    initial : str, optional
        "exact", "approx" or "calculated"; default as in the FMI 2.0 standard.
    description : str
        Free text written to modelDescription.xml.
    name : str, optional
        FMI name when it differs from the attribute name (for example "position.x").
    unit : str, optional
        Unit, Real variables only (written as ``unit`` and declared in UnitDefinitions).
    """

    #: The FMI type element of the modelDescription (Real, Integer, Enumeration, Boolean, String).
    type_name = ""
    #: The FMI type the host gets and sets it as (fmi2Get/SetReal, Integer, Boolean, String): its value buffer.
    kind = ""
    _zero: object = None

    def __init__(self, start=None, *, causality="local", variability=None, initial=None,
                 description="", name=None, unit=None):
        self.start = start
        self.causality = causality
        self.variability = variability
        self.initial = initial
        self.description = description
        self.name = name
        self.unit = unit
        self.attribute = None
        #: index of this variable in its type's value buffer, set by the Slave class
        self.index = -1
        #: value reference, set by the Slave class
        self.value_reference = -1

    def __set_name__(self, owner, attribute):
        # validated by Slave.__init_subclass__, where a ValueError reaches the user unwrapped
        self.attribute = attribute
        if self.name is None:
            self.name = attribute

    def _fail(self, owner_name, message):
        raise ValueError(f"{owner_name}.{self.attribute} ({self.type_name} '{self.name}'): {message}")

    def validate(self, owner_name: str) -> None:
        """Check and complete the FMI attributes (defaults per FMI 2.0); ValueError names the variable."""
        if not (_FMI_NAME.match(self.name) or _DERIVATIVE_NAME.match(self.name)):
            self._fail(owner_name, "the FMI name may hold letters, digits, '_', '.', '[' and ']' only, or be "
                                   "der(such a name)")
        if self.causality not in CAUSALITIES:
            self._fail(owner_name, f"causality must be one of {CAUSALITIES}, not {self.causality!r}")
        if self.variability is None:
            if self.causality in ("parameter", "calculatedParameter"):
                self.variability = "fixed"
            else:
                self.variability = "continuous" if self.type_name == "Real" else "discrete"
        if self.variability not in VARIABILITIES:
            self._fail(owner_name, f"variability must be one of {VARIABILITIES}, not {self.variability!r}")
        if self.variability == "continuous" and self.type_name != "Real":
            self._fail(owner_name, "only Real variables can be continuous (use variability='discrete')")
        if self.variability not in _ALLOWED_VARIABILITY[self.causality]:
            self._fail(owner_name, f"causality {self.causality!r} allows variability "
                                   f"{_ALLOWED_VARIABILITY[self.causality]}, not {self.variability!r}")
        allowed, default = _initial_rule(self.causality, self.variability)
        if self.initial is None:
            self.initial = default
        if self.initial not in allowed:
            self._fail(owner_name, f"causality {self.causality!r} with variability {self.variability!r} "
                                   f"allows initial {allowed}, not {self.initial!r}")
        needs_start = self.causality == "input" or self.initial in ("exact", "approx")
        if needs_start and self.start is None:
            self.start = self._zero
        if not needs_start and self.start is not None:
            self._fail(owner_name, f"a start value is not allowed with initial='{self.initial}' "
                                   "(the slave calculates it in setup())")
        if self.start is not None:
            self.start = self._check_value(self.start, owner_name)
        if self.unit is not None and self.type_name != "Real":
            self._fail(owner_name, "only Real variables have a unit")

    def _check_value(self, value, owner_name):
        return value

    def __get__(self, slave, owner=None):
        # Only reached when the instance has no such attribute (class access, or a subclass
        # __init__ reading it before Slave.__init__ ran): answer the declaration or the start value.
        if slave is None:
            return self
        return self.initial_value

    @property
    def settable_in(self) -> int:
        """Bit mask of the FMI states in which fmi2Set* may change this variable."""
        if self.variability == "constant":
            return 0
        mask = 0
        if self.initial in ("exact", "approx") or self.causality == "input":
            mask |= SET_INSTANTIATED
        if self.initial == "exact" or self.causality == "input":
            mask |= SET_INITIALIZATION
        if self.causality == "input" or (self.causality == "parameter" and self.variability == "tunable"):
            mask |= SET_STEP
        return mask

    @property
    def changes_in_step(self) -> bool:
        """Whether ``step`` may change this variable, so the wrapper reads it back after every step.

        Outputs, locals and calculated parameters (which follow tunable parameters) may change;
        parameters and inputs belong to the host during stepping, and constants never change.
        """
        return self.variability != "constant" and self.causality in ("output", "local", "calculatedParameter")

    @property
    def initial_value(self):
        """The buffer's value at instantiation: the start value, or zero when calculated."""
        return self._zero if self.start is None else self.start

    def __repr__(self):
        return (f"{self.type_name}({self.name!r}, causality={self.causality!r}, "
                f"variability={self.variability!r}, initial={self.initial!r}, start={self.start!r})")


class Real(Variable):
    """A ``fmi2Real`` (double) variable; see :class:`Variable` for the parameters."""

    type_name = "Real"
    kind = "Real"
    _zero = 0.0

    def _check_value(self, value, owner_name):
        try:
            value = float(value)
        except (TypeError, ValueError):
            self._fail(owner_name, f"start must be a number, not {value!r}")
        if not math.isfinite(value):
            self._fail(owner_name, f"start must be finite, not {value!r}")
        return value



class Integer(Variable):
    """A ``fmi2Integer`` (32-bit int) variable; see :class:`Variable` for the parameters."""

    type_name = "Integer"
    kind = "Integer"
    _zero = 0

    def _check_value(self, value, owner_name):
        if isinstance(value, bool) or not isinstance(value, int) or not -2**31 <= value < 2**31:
            self._fail(owner_name, f"start must be a 32-bit integer, not {value!r}")
        return value



class Boolean(Variable):
    """A ``fmi2Boolean`` variable, read as a Python bool; see :class:`Variable`."""

    type_name = "Boolean"
    kind = "Boolean"
    _zero = False

    def _check_value(self, value, owner_name):
        if not isinstance(value, bool):
            self._fail(owner_name, f"start must be True or False, not {value!r}")
        return value



class String(Variable):
    """A ``fmi2String`` variable, read as a Python str; see :class:`Variable`."""

    type_name = "String"
    kind = "String"
    _zero = ""

    def _check_value(self, value, owner_name):
        if not isinstance(value, str) or "\0" in value:
            self._fail(owner_name, f"start must be a str without NUL characters, not {value!r}")
        return value



class Enumeration(Variable):
    """An FMI 2.0 Enumeration variable: one of the items of a declared type, read by the slave as the item's name.

    Parameters
    ----------
    start : str or int, optional
        The start item, by name or by value (1..N); default the first item.
    items : sequence of str
        The item names, in order: item k (from 1) has the value k. At least one, unique, non-empty,
        without surrounding or control whitespace.
    declared_type : str
        The name of the type (``<SimpleType name=...>`` in TypeDefinitions), for example
        ``"Controller"``. Several variables may share a type when they give the same items; the name
        may not be the name of a variable of the slave (FMI 2.0).
    **attributes
        As for :class:`Variable` (no ``unit``; ``variability`` defaults to "fixed" for parameters and
        "discrete" otherwise, never "continuous").

    The host gets and sets the variable with ``fmi2GetInteger``/``fmi2SetInteger`` and the item's
    value (FMI 2.0); a value outside 1..N is refused with fmi2Error and nothing is set. The slave
    reads the item's name (``self.mode == "fast"``) and assigns a name; anything else is an fmi2Error
    naming the variable. Value references are numbered with the Integers.
    """

    type_name = "Enumeration"
    kind = "Integer"

    def __init__(self, start=None, *, items, declared_type: str, **attributes):
        super().__init__(start, **attributes)
        self.items = tuple(items) if not isinstance(items, str) else (items,)
        self.declared_type = declared_type

    @property
    def _zero(self):
        return self.items[0] if self.items else None

    def validate(self, owner_name: str) -> None:
        if not self.items:
            self._fail(owner_name, "an Enumeration needs at least one item")
        for item in self.items:
            if not isinstance(item, str) or not item or item != item.strip() or not item.isprintable():
                self._fail(owner_name, f"item {item!r} must be a non-empty str without surrounding or control "
                                       "whitespace")
        if len(set(self.items)) != len(self.items):
            twice = next(item for item in self.items if self.items.count(item) > 1)
            self._fail(owner_name, f"item {twice!r} is listed twice")
        if not isinstance(self.declared_type, str) or not _FMI_NAME.match(self.declared_type):
            self._fail(owner_name, f"declared_type {self.declared_type!r} must be a name of letters, digits, '_', "
                                   "'.', '[' and ']'")
        super().validate(owner_name)

    def _check_value(self, value, owner_name):
        try:
            return self.item(value)
        except ValueError as exc:
            self._fail(owner_name, f"start: {exc}")

    def value_of(self, item) -> int:
        """The FMI value (1..N) of ``item``, given by name or by value; ValueError otherwise."""
        return self.items.index(self.item(item)) + 1

    def item(self, value) -> str:
        """The item name of ``value``, an item name or an item value (1..N); ValueError otherwise."""
        if isinstance(value, str):
            if value in self.items:
                return value
        elif not isinstance(value, bool):
            try:
                number = operator.index(value)
            except TypeError:
                number = None
            if number is not None and 1 <= number <= len(self.items):
                return self.items[number - 1]
        raise ValueError(f"{value!r} is not an item of the Enumeration {self.declared_type} "
                         f"({self.item_text()})")

    def item_text(self) -> str:
        """The items with their values, ``1 = adrc, 2 = cc1, 3 = cc2``."""
        return ", ".join(f"{value} = {item}" for value, item in enumerate(self.items, start=1))

    def __repr__(self):
        return (f"Enumeration({self.name!r}, declared_type={self.declared_type!r}, items={self.items!r}, "
                f"causality={self.causality!r}, variability={self.variability!r}, initial={self.initial!r}, "
                f"start={self.start!r})")


#: Order of the value buffers in the value-reference space: Reals first, then Integers (Enumerations
#: among them), Booleans, Strings (:attr:`Variable.kind`).
KINDS = ("Real", "Integer", "Boolean", "String")
#: The declaration classes (for messages and isinstance checks).
DECLARATIONS = (Real, Integer, Enumeration, Boolean, String)


class VariableGroup:
    """Variables declared together under one class attribute of a :class:`~pyfmu_build.slave.Slave` subclass.

    The Slave class makes each variable a class attribute of its own name, in the group's order at
    the place of the group's attribute (so value references follow that order, within each type);
    the group itself stays a class attribute. A name the class body defines too, or that another
    group of the class declares, is a ``ValueError`` when the class is defined.

    Parameters
    ----------
    variables : dict
        Attribute name -> :class:`Variable` (a fresh declaration each: a variable object belongs
        to one class).
    """

    def __init__(self, variables: dict):
        self.variables = dict(variables)
        for name, variable in self.variables.items():
            if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
                raise ValueError(f"{type(self).__name__}: {name!r} is not an attribute name")
            if not isinstance(variable, Variable):
                raise ValueError(f"{type(self).__name__}: {name!r} must be a Real, Integer, Enumeration, Boolean or "
                                 f"String declaration, not {type(variable).__name__}")
        #: The attribute names, in the group's order.
        self.names = tuple(self.variables)

    def __len__(self):
        return len(self.names)

    def __repr__(self):
        return f"{type(self).__name__}({list(self.names)!r})"


def _per_name(value, names, what: str, single: type) -> list:
    """``value`` for each of ``names``: None, one ``single`` value for all, a callable of the name, or a sequence."""
    if value is None or isinstance(value, single):
        return [value] * len(names)
    if callable(value):
        return [value(name) for name in names]
    values = list(value)
    if len(values) != len(names):
        raise ValueError(f"RealBlock: {len(values)} {what} for {len(names)} variables")
    return values


class RealBlock(VariableGroup):
    """A run of Real variables of one slave, declared, read and written together.

    Assign it to a class attribute of a Slave subclass (see :class:`VariableGroup`); then
    :meth:`read` and :meth:`write` move all the values at once. They work on the instance's
    ``__dict__``, where the slave's variables live (:mod:`pyfmu_build.slave`), with one
    ``operator.itemgetter`` and one generated unpacking assignment: for a run of a few dozen
    values several times faster than attribute access one by one, and what a slave's
    ``step`` calls on its hot path.

    Parameters
    ----------
    names : sequence of str
        The attribute names, which are also the FMI names unless ``fmi_names`` gives others.
    causality : str
        Causality of every variable of the block (default "local").
    units, descriptions : str, sequence of str or callable, optional
        One for all, one per name, or ``name -> str``; default none (no unit, empty description).
    starts : float, sequence of float or callable, optional
        Start values, as for :class:`Real` (inputs and parameters default to 0).
    variability, initial : str, optional
        As for :class:`Real`, the same for every variable.
    fmi_names : sequence of str or callable, optional
        The FMI names, one per name or ``name -> str``, when they differ from the attribute names (for
        example ``lambda name: f"der({name[4:]})"`` for a block of state derivatives ``der_x``, ...).
    """

    def __init__(self, names, causality: str = "local", *, units=None, descriptions=None, starts=None,
                 variability=None, initial=None, fmi_names=None):
        names = tuple(names)
        if not names:
            raise ValueError("RealBlock: a block needs at least one name")
        if len(set(names)) != len(names):
            twice = next(name for name in names if names.count(name) > 1)
            raise ValueError(f"RealBlock: {twice!r} is named twice")
        units = _per_name(units, names, "units", str)
        descriptions = _per_name(descriptions, names, "descriptions", str)
        starts = _per_name(starts, names, "start values", (int, float))
        fmi_names = names if fmi_names is None else _per_name(fmi_names, names, "FMI names", ())
        super().__init__({
            name: Real(start, causality=causality, variability=variability, initial=initial, name=fmi_name,
                       unit=unit, description=description or "")
            for name, fmi_name, unit, description, start in zip(names, fmi_names, units, descriptions, starts)})
        self._get = operator.itemgetter(*names)
        self._store = _unpacking_store(names)
        self._single = len(names) == 1

    def read(self, slave) -> tuple:
        """The block's current values, a tuple in block order."""
        values = self._get(slave.__dict__)
        return (values,) if self._single else values

    def write(self, slave, values) -> None:
        """Set the block's values from a sequence of the block's length (another length: ValueError)."""
        self._store(slave.__dict__, values)

    def first_non_finite(self, values) -> str | None:
        """Name of the first variable whose value in ``values`` (block order) is not finite, else None.

        None also when every value is finite but their sum overflowed (two values of 1e308): a caller that
        tests ``isfinite(sum(values))`` first must take None as "all finite", not index the names with it.
        """
        # A finite sum proves every term finite; only a non-finite one needs the search.
        if math.isfinite(sum(values)):
            return None
        for name, value in zip(self.names, values):
            if not math.isfinite(value):
                return name
        return None


def _unpacking_store(names):
    """``store(namespace, values)``: one unpacking assignment ``namespace[name_0], ... = values``.

    Generated once per block: it sets a run of dict items about twice as fast as
    ``dict.update(zip(names, values))`` (measured for 33 values), and it refuses a sequence of
    another length (ValueError), which ``zip`` would truncate silently. The names are
    identifiers (checked by :class:`VariableGroup`), written as string literals.
    """
    targets = ", ".join(f"namespace[{name!r}]" for name in names)
    source = f"def store(namespace, values):\n    {targets}, = values\n"
    code: dict = {}
    exec(compile(source, f"<RealBlock store of {len(names)} values>", "exec"), code)  # noqa: S102 (names checked)
    return code["store"]


def is_identifier(name: str) -> bool:
    """True when ``name`` can serve as an FMI modelIdentifier (a C identifier)."""
    return name.isidentifier() and not keyword.iskeyword(name) and name.isascii()
