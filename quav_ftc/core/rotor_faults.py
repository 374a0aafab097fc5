"""Per-rotor faults of the ``rotors`` coupling as scenario data, evaluated into the 8 rotor inputs.

A :class:`RotorFault` acts on one rotor (1..4, numbering of :mod:`quav_ftc.core.rotors`) for
``onset <= t <= end`` (``end`` omitted: to the end of the run). Types (:data:`ROTOR_FAULT_TYPES`):

- ``effectiveness``: loss of effectiveness, eta(t) of a :class:`~quav_ftc.core.scenario.FaultProfile`
  (``step``, ``ramp``, ``sine``, ``intermittent``: constant or time-varying), clipped to [0, 1];
  the rotor delivers eta times its (lagged) thrust;
- ``stuck``: the rotor's thrust is ``thrust`` [N] whatever it is commanded (lock in place at a
  stated thrust, in [0, T_max]);
- ``float``: the rotor delivers no thrust (spins freely: stuck at 0 N);
- ``loss``: complete loss of the rotor (eta = 0). In this model ``float`` and ``loss`` give the
  same (zero) thrust; ``loss`` acts through the effectiveness, ``float`` through the stuck value,
  as the Plant's two inputs do.

Several faults on one rotor combine: effectiveness factors multiply; a stuck or float fault wins
over them; the latest-starting stuck value wins over an earlier one.

:meth:`RotorFaults.trace` gives ``(N, 8)``: eta_1..4 then s_1..4 (s < 0: free), the rows of
:data:`quav_ftc.core.rotors.ROTOR_INPUT_NAMES`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quav_ftc.core.rotors import HEALTHY_ROTOR_INPUTS

#: Rotor fault types (module docstring).
ROTOR_FAULT_TYPES = ("effectiveness", "stuck", "float", "loss")
#: Slack [s] on onsets and ends (sampled times k * dt with rounding errors), as for the channel faults.
_TIME_TOLERANCE = 1e-9


@dataclass(frozen=True)
class RotorFault:
    """One rotor's fault (module docstring).

    Attributes
    ----------
    rotor : int
        1..4.
    type : str
        :data:`ROTOR_FAULT_TYPES`.
    onset, end : float
        Active for ``onset <= t <= end`` [s].
    profile : FaultProfile or None
        eta(t) from the onset on, for ``effectiveness``.
    thrust : float
        The stuck thrust [N], for ``stuck``.
    """

    rotor: int
    type: str
    onset: float
    end: float = math.inf
    profile: object = None
    thrust: float = 0.0

    def __post_init__(self) -> None:
        if self.rotor not in (1, 2, 3, 4):
            raise ValueError(f"rotor fault: rotor must be 1, 2, 3 or 4, got {self.rotor!r}")
        if self.type not in ROTOR_FAULT_TYPES:
            raise ValueError(f"rotor fault: type must be one of {ROTOR_FAULT_TYPES}, got {self.type!r}")
        if self.type == "effectiveness" and self.profile is None:
            raise ValueError("rotor fault: an effectiveness fault needs a profile")
        if not (self.end >= self.onset):
            raise ValueError(f"rotor fault: end {self.end!r} is before onset {self.onset!r}")
        if not (math.isfinite(self.thrust) and self.thrust >= 0.0):
            raise ValueError(f"rotor fault: stuck thrust must be a finite number >= 0, got {self.thrust!r}")

    def active(self, t: np.ndarray) -> np.ndarray:
        return (t >= self.onset - _TIME_TOLERANCE) & (t <= self.end + _TIME_TOLERANCE)


@dataclass(frozen=True)
class RotorFaults:
    """The scenario's rotor faults (a tuple of :class:`RotorFault`)."""

    faults: tuple = ()

    def trace(self, t: np.ndarray) -> np.ndarray:
        """The rotor inputs over a time array, shape (N, 8) (module docstring)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.tile(np.asarray(HEALTHY_ROTOR_INPUTS, dtype=float), (t.size, 1))
        # Stuck values in order of onset, so the latest-starting one is written last.
        for fault in sorted(self.faults, key=lambda f: (f.type in ("stuck", "float"), f.onset)):
            on = fault.active(t)
            i = fault.rotor - 1
            if fault.type == "effectiveness":
                out[on, i] *= np.clip(fault.profile.unclipped_trace(t[on], fault.onset), 0.0, 1.0)
            elif fault.type == "loss":
                out[on, i] = 0.0
            else:
                out[on, 4 + i] = fault.thrust if fault.type == "stuck" else 0.0
        return out

    @property
    def first_onset(self) -> float:
        """The earliest onset, ``inf`` without faults."""
        return min((f.onset for f in self.faults), default=math.inf)

    def check_thrust(self, max_thrust: float) -> None:
        """Refuse a stuck thrust beyond what a rotor can push."""
        for k, fault in enumerate(self.faults):
            if fault.type == "stuck" and fault.thrust > max_thrust:
                raise ValueError(f"rotor_faults[{k}]: stuck thrust {fault.thrust:g} N exceeds the rotor's "
                                 f"T_max = {max_thrust:g} N")
