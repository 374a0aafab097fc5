"""Helpers of the FMU tests: open an extracted FMU in FMPy, hosted by the co-simulation's Component (its logger)."""

from __future__ import annotations

from types import SimpleNamespace

from quav_ftc.cosim.components import Component


def open_fmu(unzipped_dir, instance_name: str = "test"):
    """An instantiated ``FMU2Slave`` with ``.vr`` (name -> value reference) and ``.logger.messages``.

    The instance is a :class:`Component`'s, with debug logging off, so that its messages take the
    one logger path of the package; ``.logger.messages`` is the component's log of ``(status, text)``.
    """
    component = Component(instance_name, unzipped_dir, unzipped_dir, logging_on=False)
    slave = component.fmu
    slave.logger = SimpleNamespace(messages=component.log)
    slave.vr = {name: variable.valueReference for name, variable in component.variables.items()}
    slave.description = component.model
    return slave


def refs(slave, names) -> list:
    return [slave.vr[name] for name in names]


def set_named(slave, name: str, value: str) -> None:
    """Set a String, or an Enumeration by its item's name (``fmi2SetInteger`` of the item's value)."""
    variable = next(v for v in slave.description.modelVariables if v.name == name)
    if variable.type == "Enumeration":
        slave.setInteger([slave.vr[name]], [enumeration_value(variable, value)])
    else:
        slave.setString([slave.vr[name]], [value])


def enumeration_value(variable, item: str) -> int:
    """The value of the item named ``item`` of an Enumeration variable (FMPy ModelVariable)."""
    for candidate in variable.declaredType.items:
        if candidate.name == item:
            return int(candidate.value)
    raise ValueError(f"{item!r} is not an item of {variable.name}'s Enumeration {variable.declaredType.name}")


def initialise(slave, start_time: float = 0.0, reals=None, strings=None) -> None:
    """setupExperiment, parameters (before init), enter/exit initialisation.

    ``strings``: ``{name: text}`` of Strings and of Enumerations given by item name (:func:`set_named`).
    """
    for name, value in (strings or {}).items():
        set_named(slave, name, value)
    for name, value in (reals or {}).items():
        slave.setReal([slave.vr[name]], [value])
    slave.setupExperiment(startTime=start_time)
    slave.enterInitializationMode()
    slave.exitInitializationMode()


def logged(slave) -> str:
    return "\n".join(text for _, text in slave.logger.messages)
