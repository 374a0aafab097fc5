"""``Clock``: a periodic input clock of a sampled slave (FMI 3.0 co-simulation with event mode).

A slave that computes its outputs only at sample instants declares the instants as a clock::

    class Sampler(Slave):
        u = Real(0.0, causality="input")
        y = Real(causality="output")
        tick = Clock(0.01, clocks=("y",), fmi2="step")   # or Clock("sample_period", ...): a method's result

        def step(self, time, step_size):     # one sample: at every tick in FMI 3.0, with step_size = the interval
            self.y = 2.0 * self.u

In the FMI 3.0 build the clock is a ``<Clock causality="input">`` variable (value reference after every other
variable and the independent ``time``) and the outputs named in ``clocks`` are discrete variables clocked by it.
The host ticks it:
``fmi3EnterEventMode``, set the inputs, ``fmi3SetClock(clock, true)``, ``fmi3UpdateDiscreteStates`` (which runs
``step(time, interval)``: one sample) and ``fmi3EnterStepMode``; ``fmi3DoStep`` then only advances the time, so
the outputs hold their values between ticks. The interval is either a number (``intervalVariability="constant"``,
written in the modelDescription) or the name of a method of the slave, without arguments, that returns it from the
parameters (``intervalVariability="fixed"``: evaluated once at ``fmi3ExitInitializationMode``; the host reads it
with ``fmi3GetIntervalDecimal``). The first tick is due at the start time.

FMI 2.0 has no clocks, so the builder refuses a slave with a clock for FMI 2.0, naming the declaration, unless it
says ``fmi2="step"``: then the FMI 2.0 FMU has no clock and every ``fmi2DoStep(t, h)`` is a sample of length
``h`` (the host's step is the sample time), exactly as without the declaration.

An FMI 3.0 build may leave the clock out in the same way (``build_fmu(..., fmi_version=3, clocks="step")``,
``pyfmu-build --fmi-version 3 --clocks step``): no ``<Clock>`` variable, the clocked outputs keep their declared
variability, and every ``fmi3DoStep(t, h)`` is a sample of length ``h``, so a host without event mode (ecos
instantiates every FMU with ``eventModeUsed = false``) runs it. Like FMI 2.0 this needs the declaration's
``fmi2="step"``, the slave's statement that a step of the host's length is a valid sample. The build writes
``clocks=step`` into ``resources/pyfmu_record.txt``, and the runtime then reports no clock to the C wrapper.

One input clock per slave; output clocks, countdown and triggered clocks are not provided.
"""

from __future__ import annotations

import math

#: What an FMI 2.0 build does with a clock: nothing but refuse (None), or leave it out, each fmi2DoStep a sample.
FMI2_CHOICES = (None, "step")
#: How a build expresses a slave's clock (build_fmu's ``clocks``): as an FMI 3.0 input clock the host ticks in event
#: mode, or left out, each doStep a sample (the only way of FMI 2.0).
CLOCK_MODES = ("clock", "step")


class Clock:
    """A periodic input clock: the slave's ``step`` runs at its ticks (module docstring).

    Parameters
    ----------
    interval : float or str
        The tick interval in seconds (positive, finite), or the name of a method of the slave that returns it
        (evaluated at the end of initialisation, from the parameters).
    causality : str
        "input", the only kind provided (the host ticks the clock).
    clocks : sequence of str
        Attribute names of the outputs that change only at the ticks (written ``clocks="<clock vr>"`` and
        ``variability="discrete"`` in FMI 3.0).
    description : str
        Free text for the modelDescription.
    name : str, optional
        The FMI name, when it differs from the attribute.
    fmi2 : None or "step"
        None: an FMI 2.0 build is refused; "step": an FMI 2.0 build leaves the clock out and samples at every
        ``fmi2DoStep``.
    """

    def __init__(self, interval, *, causality: str = "input", clocks=(), description: str = "", name=None,
                 fmi2=None):
        self.interval = interval
        self.causality = causality
        self.clocks = clocks
        self.description = description
        self.name = name
        self.fmi2 = fmi2
        self.attribute = None

    def __set_name__(self, owner, attribute):
        self.attribute = attribute
        if self.name is None:
            self.name = attribute

    def _fail(self, owner_name: str, message: str):
        raise ValueError(f"{owner_name}.{self.attribute} (Clock '{self.name}'): {message}")

    @property
    def interval_variability(self) -> str:
        """FMI 3.0's intervalVariability: "constant" for a number, "fixed" for a method's result."""
        return "fixed" if isinstance(self.interval, str) else "constant"

    def validate(self, slave_class) -> None:
        """Check the declaration against its class; ValueError naming the clock and the entry."""
        owner = slave_class.__name__
        if self.causality != "input":
            self._fail(owner, f"causality must be 'input' (the host ticks the clock), not {self.causality!r}")
        if isinstance(self.interval, str):
            if not callable(getattr(slave_class, self.interval, None)):
                self._fail(owner, f"interval {self.interval!r} names no method of {owner}")
        elif isinstance(self.interval, bool) or not isinstance(self.interval, (int, float)) \
                or not (math.isfinite(self.interval) and self.interval > 0):
            self._fail(owner, f"interval must be a positive finite number of seconds or a method name, "
                              f"not {self.interval!r}")
        if self.fmi2 not in FMI2_CHOICES:
            self._fail(owner, f"fmi2 must be one of {FMI2_CHOICES}, not {self.fmi2!r}")
        if isinstance(self.clocks, str) or not hasattr(self.clocks, "__iter__"):
            self._fail(owner, f"clocks must be a tuple of output attribute names, not {self.clocks!r}")
        self.clocks = tuple(self.clocks)
        by_attribute = {variable.attribute: variable for variable, _ in slave_class._pyfmu_variables}
        for attribute in self.clocks:
            variable = by_attribute.get(attribute) if isinstance(attribute, str) else None
            if variable is None or variable.causality != "output" or variable.type_name == "String":
                what = ("not a declared variable" if variable is None
                        else "a String" if variable.type_name == "String" else f"causality {variable.causality!r}")
                self._fail(owner, f"clocks: {attribute!r} must be a Real, Integer, Enumeration or Boolean output "
                                  f"attribute ({what})")
            if variable.variability == "constant":
                self._fail(owner, f"clocks: {attribute!r} is a constant; a clocked variable changes at the ticks")

    def interval_of(self, slave) -> float:
        """The interval for ``slave`` (its method's result checked); ValueError naming the clock."""
        if not isinstance(self.interval, str):
            return float(self.interval)
        value = getattr(slave, self.interval)()
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
            raise ValueError(f"the interval of the clock '{self.name}' ({type(slave).__name__}.{self.interval}()) "
                             f"is {value!r}, not a positive finite number of seconds")
        return float(value)


def time_reference(slave_class) -> int:
    """The value reference of FMI 3.0's independent variable ``time``: the one after every variable."""
    return len(slave_class._pyfmu_variables)


def clock_references(slave_class) -> dict:
    """``{clock attribute: value reference}``: the clocks follow the time (:func:`time_reference`)."""
    first = time_reference(slave_class) + 1
    return {clock.attribute: first + index for index, clock in enumerate(slave_class._pyfmu_clocks)}


def declared_clocks(slave_class) -> tuple:
    """The clocks of ``slave_class`` (its own and inherited, by attribute), each validated; ValueError beyond one."""
    found = {}
    for klass in reversed(slave_class.__mro__):
        for attribute, value in vars(klass).items():
            if isinstance(value, Clock):
                found[attribute] = value
    clocks = tuple(found.values())
    for clock in clocks:
        clock.validate(slave_class)
    if len(clocks) > 1:
        raise ValueError(f"{slave_class.__name__}: declares the clocks {[c.attribute for c in clocks]}; pyfmu_build "
                         "provides one input clock per slave")
    return clocks


__all__ = ["CLOCK_MODES", "Clock", "clock_references", "declared_clocks", "time_reference"]
