"""Typed parameter values: the one conversion between FMI types and their text and Python forms.

SSP parameter values (.ssv files, SSD bindings), command-line ``NAME=VALUE`` pairs and Python
overrides all meet the FMI variable types here, so a Boolean is spelled the same way everywhere
and a value that is not of its type is refused with the same message.
"""

from __future__ import annotations

#: The SSP parameter types (ssv:Real, ssv:Integer, ssv:Boolean, ssv:String).
PARAMETER_TYPES = ("Real", "Integer", "Boolean", "String")
_BOOLEAN_TEXT = {"true": True, "false": False, "1": True, "0": False}


def parse_value(type_name: str, text):
    """``text`` (a string, or an already typed start value) as the Python value of FMI type ``type_name``.

    Parameters
    ----------
    type_name : {"Real", "Integer", "Enumeration", "Boolean", "String"}
    text : str, float, int or bool

    Returns
    -------
    float, int, bool or str

    Raises
    ------
    ValueError
        ``text`` is not a value of that type (the message quotes it and names the type).
    """
    if isinstance(text, bool) and type_name == "Boolean":
        return text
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


def typed_text(value) -> tuple[str, str]:
    """``(SSP type, value text)`` of a Python value: bool -> Boolean, int -> Integer, float -> Real, str -> String.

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


__all__ = ["PARAMETER_TYPES", "parse_value", "typed_text"]
