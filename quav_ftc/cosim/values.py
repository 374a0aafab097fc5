"""Typed parameter values: the one conversion between FMI types and their text and Python forms.

SSP parameter values (.ssv files, SSD bindings), command-line ``NAME=VALUE`` pairs and Python
overrides all meet the FMI variable types here, so a Boolean is spelled the same way everywhere
and a value that is not of its type is refused with the same message.

An FMI Enumeration is set as an Integer, its item's value; where its items are known (``items``),
:func:`parse_value` takes the item's name too (``controller=cc1`` on a command line, ``"cc1"`` in an
override, an ``ssv:String`` of a parameter set written before the parameter became an Enumeration)
and refuses a name or value that is not an item.
"""

from __future__ import annotations

#: The SSP parameter types (ssv:Real, ssv:Integer, ssv:Boolean, ssv:String).
PARAMETER_TYPES = ("Real", "Integer", "Boolean", "String")
_BOOLEAN_TEXT = {"true": True, "false": False, "1": True, "0": False}


def parse_value(type_name: str, text, items=None, declared_type: str = ""):
    """``text`` (a string, or an already typed start value) as the Python value of FMI type ``type_name``.

    Parameters
    ----------
    type_name : {"Real", "Integer", "Enumeration", "Boolean", "String"}
    text : str, float, int or bool
    items : mapping, optional
        For an Enumeration, ``{item name: item value}`` of its declared type: ``text`` may then be an
        item's name or value, and anything else is refused. Without it any integer passes.
    declared_type : str, optional
        The Enumeration's type name, for the messages.

    Returns
    -------
    float, int, bool or str
        An Enumeration's value is the item's value (an int).

    Raises
    ------
    ValueError
        ``text`` is not a value of that type (the message quotes it and names the type).
    """
    if isinstance(text, bool) and type_name == "Boolean":
        return text
    if type_name == "Enumeration" and items is not None:
        return _enumeration_value(text, items, declared_type)
    try:
        if type_name == "Real":
            return float(text)
        if type_name in ("Integer", "Enumeration"):
            return int(text)
    except (TypeError, ValueError):
        raise ValueError(f"{text!r} is not a valid {type_name}") from None
    if type_name == "Boolean":
        value = _BOOLEAN_TEXT.get(str(text).strip().lower())
        if value is None:
            raise ValueError(f"{text!r} is not a Boolean (true/false)")
        return value
    return "" if text is None else str(text)


def _enumeration_value(text, items, declared_type: str) -> int:
    values = {name: int(value) for name, value in items.items()}
    if isinstance(text, str) and text.strip() in values:
        return values[text.strip()]
    try:
        number = None if isinstance(text, (bool, float)) else int(text)
    except (TypeError, ValueError):
        number = None
    if number is not None and number in values.values():
        return number
    listed = ", ".join(f"{name} ({value})" for name, value in values.items())
    kind = f"the Enumeration {declared_type}" if declared_type else "this Enumeration"
    raise ValueError(f"{text!r} is not an item of {kind}: choose one of {listed}, by name or value")


def item_name(value: int, items) -> str:
    """The name of the item whose value is ``value`` in ``items`` (``{name: value}``); ValueError if none."""
    for name, item_value in items.items():
        if int(item_value) == value:
            return name
    raise ValueError(f"{value!r} is not the value of an item ({', '.join(items)})")


def typed_text(value) -> tuple[str, str]:
    """``(SSP type, value text)`` of a Python value: bool -> Boolean, int -> Integer, float -> Real, str -> String.

    An Enumeration's value (an item's value, an int) is therefore an ``ssv:Integer``.

    Raises
    ------
    TypeError
        Any other Python type.
    """
    if isinstance(value, bool):
        return "Boolean", "true" if value else "false"
    if isinstance(value, int):
        return "Integer", str(value)
    if isinstance(value, float):
        return "Real", repr(value)
    if isinstance(value, str):
        return "String", value
    raise TypeError(f"parameter value {value!r} is not a bool, int, float or str")


__all__ = ["PARAMETER_TYPES", "item_name", "parse_value", "typed_text"]
