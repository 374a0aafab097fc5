"""pyfmu_build: Python slaves as FMI 2.0 and 3.0 co-simulation FMUs behind a C wrapper that embeds CPython.

Write a :class:`Slave` subclass (see :mod:`pyfmu_build.slave` for a complete example), then build
it with ``pyfmu-build SLAVE.py --out DIR`` or :func:`build_fmu`.

This package is also bundled into every FMU it builds (``resources/python/pyfmu_build``); only
the runtime modules (variables, clocks, slave, runtime, state_format, _bootstrap) are imported there, so this file must
not import the builder eagerly.
"""

from .clocks import Clock
from .slave import Slave
from .variables import Boolean, Enumeration, Integer, Real, RealBlock, String, VariableGroup

__all__ = ["Slave", "Clock", "Real", "Integer", "Enumeration", "Boolean", "String", "RealBlock", "VariableGroup"]


def __getattr__(name):
    # lazy: an FMU bundles only the runtime modules of this package, not the builder
    if name == "build_fmu":
        from .builder import build_fmu  # lazy

        return build_fmu
    raise AttributeError(f"module 'pyfmu_build' has no attribute {name!r}")
