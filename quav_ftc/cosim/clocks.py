"""Periodic input clocks of FMI 3.0 co-simulation FMUs: which clocks a host ticks, and on which steps.

An FMI 3.0 FMU declares a clock as a ``<Clock>`` variable; one of ``causality="input"`` is ticked by
the host, which enters the FMU's event mode at the tick, activates the clock with ``fmi3SetClock``
and lets the FMU update its clocked variables with ``fmi3UpdateDiscreteStates``
(:meth:`quav_ftc.cosim.components.Component.tick`). A *periodic* clock has its interval from the
FMU: ``intervalVariability="constant"`` in the modelDescription's ``intervalDecimal`` (and
``shiftDecimal``, default 0), ``"fixed"`` or ``"tunable"`` from ``fmi3GetIntervalDecimal`` /
``fmi3GetShiftDecimal`` after initialisation. The fixed-step master ticks it at the communication
points ``t_k = start + k h`` with ``k = offset + j * period``: the interval and the shift must be
whole numbers of communication steps (a tick between two communication points would need the
other FMUs stopped there too). Aperiodic clocks (``changing``, ``countdown``, ``triggered``) and
output clocks are not ticked by this master: an FMU with an aperiodic input clock is refused.
"""

from __future__ import annotations

import ctypes
import zipfile
from dataclasses import dataclass
from pathlib import Path

from fmpy.fmi3 import fmi3Float64, fmi3IntervalQualifier, fmi3ValueReference
from lxml import etree

#: intervalVariability of the input clocks the master ticks (periodic clocks).
PERIODIC = ("constant", "fixed", "tunable")
#: Relative tolerance of "a whole number of communication steps".
GRID_TOLERANCE = 1e-9


def input_clocks(model, label) -> list:
    """The input clocks of an FMI 3.0 model description (FMPy's), in modelDescription order.

    Raises
    ------
    ValueError
        An input clock that is not periodic (its intervalVariability named).
    """
    clocks = [v for v in model.modelVariables if v.type == "Clock" and v.causality == "input"]
    for clock in clocks:
        if clock.intervalVariability not in PERIODIC:
            raise ValueError(f"{label}: input clock {clock.name!r} has intervalVariability="
                             f"{clock.intervalVariability!r}; the fixed-step master ticks periodic clocks only "
                             f"({', '.join(PERIODIC)})")
    return clocks


@dataclass(frozen=True)
class ClockSchedule:
    """The communication steps at which an FMU's input clocks tick: ``k = offset + j * period``, ``j >= 0``.

    Attributes
    ----------
    interval, shift : float
        The clocks' interval and shift [s] as the FMU gives them.
    period, offset : int
        The same in communication steps.
    """

    interval: float
    shift: float
    period: int
    offset: int

    def ticks(self, k: int) -> bool:
        """Whether the clocks tick at communication point ``k``."""
        return k >= self.offset and (k - self.offset) % self.period == 0


def _steps(seconds: float, step_size: float, what: str, label: str, minimum: int) -> int:
    count = round(seconds / step_size)
    if count < minimum or abs(count * step_size - seconds) > GRID_TOLERANCE * max(abs(seconds), step_size):
        raise ValueError(f"{label}: the clock {what} {seconds!r} s is not a whole number "
                         f"{'(>= 1) ' if minimum else ''}of communication steps of {step_size!r} s")
    return count


def constant_intervals(unzip_dir, clocks) -> dict:
    """``{value reference: (intervalDecimal, shiftDecimal)}`` of the constant clocks, read from the modelDescription
    (FMPy does not read these attributes); a clock without ``intervalDecimal`` maps to None."""
    wanted = {clock.valueReference for clock in clocks if clock.intervalVariability == "constant"}
    if not wanted:
        return {}
    path = Path(unzip_dir) / "modelDescription.xml"
    if path.is_file():
        root = etree.parse(str(path)).getroot()
    else:
        with zipfile.ZipFile(unzip_dir) as archive:
            root = etree.fromstring(archive.read("modelDescription.xml"))
    found = {}
    for element in root.iterfind("ModelVariables/Clock"):
        vr = int(element.get("valueReference"))
        if vr in wanted:
            interval = element.get("intervalDecimal")
            found[vr] = None if interval is None else (float(interval), float(element.get("shiftDecimal", "0")))
    return found


def clock_schedule(component, step_size: float, label: str) -> ClockSchedule:
    """The schedule of ``component``'s input clocks on the communication grid of ``step_size``.

    Parameters
    ----------
    component : quav_ftc.cosim.components.Component
        An FMI 3.0 component with input clocks, initialised (a fixed or tunable interval is read from it).
    step_size : float
        The communication step.
    label : str
        The start of every message (the archive member).

    Raises
    ------
    ValueError
        A clock without a known interval, an interval or shift that is not a whole number of steps, or
        clocks of one FMU with different intervals or shifts (they would need separate events).
    """
    constant = constant_intervals(component.unzip_dir, component.clocks)
    timings = []
    for clock in component.clocks:
        if clock.intervalVariability == "constant":
            timing = constant.get(clock.valueReference)
            if timing is None:
                raise ValueError(f"{label}: constant input clock {clock.name!r} has no intervalDecimal")
        else:
            timing = _queried_timing(component, clock, label)
        timings.append(timing)
    if len(set(timings)) > 1:
        listed = ", ".join(f"{c.name} ({i!r} s, shift {s!r} s)" for c, (i, s) in zip(component.clocks, timings))
        raise ValueError(f"{label}: input clocks with different intervals or shifts ({listed}) are not supported")
    interval, shift = timings[0]
    return ClockSchedule(interval, shift, _steps(interval, step_size, "interval", label, 1),
                         _steps(shift, step_size, "shift", label, 0))


def _queried_timing(component, clock, label: str) -> tuple:
    """``(interval, shift)`` of a fixed or tunable clock from fmi3GetIntervalDecimal / fmi3GetShiftDecimal."""
    vr = (fmi3ValueReference * 1)(clock.valueReference)
    interval, shift, qualifier = (fmi3Float64 * 1)(), (fmi3Float64 * 1)(), (fmi3IntervalQualifier * 1)()
    fmu = component.fmu
    # FMPy's raw functions: a status to report, not its FMICallException
    status = fmu._functions["fmi3GetIntervalDecimal"](fmu.component, vr, ctypes.c_size_t(1), interval, qualifier)
    if status > 1 or qualifier[0] == 0:  # fmi3IntervalNotYetKnown
        raise ValueError(f"{label}: input clock {clock.name!r}: fmi3GetIntervalDecimal gave no interval "
                         f"(status {status}, qualifier {qualifier[0]}): {component.last_log()}")
    status = fmu._functions["fmi3GetShiftDecimal"](fmu.component, vr, ctypes.c_size_t(1), shift)
    if status > 1:
        raise ValueError(f"{label}: input clock {clock.name!r}: fmi3GetShiftDecimal failed: {component.last_log()}")
    return float(interval[0]), float(shift[0])
