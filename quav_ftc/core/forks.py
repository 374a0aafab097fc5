"""Forks: which runs share a prefix, and up to which sample.

Two runs share their first K samples when nothing they are given differs before sample K: the same
controller, the same preset (so the same gains and plant), the same initial state and sample grid,
and scenario signals that are equal on every sample before K. The rule, decided from the scenario
data and conservative (:func:`shared_until`):

- every scenario field other than ``faults`` and ``disturbances`` (reference, initial state, timing,
  wind, rotor and sensor faults, and any field added later) must be equal, else nothing is shared;
- different ``faults`` are equal before the earlier of the two runs' first fault onsets
  (``Scenario.fault_onset``: profile onsets and total-loss starts): every effectiveness is exactly 1
  before its onset;
- different ``disturbances`` are equal before the earlier of their two start times (every term is
  exactly 0 before its window opens).

A time ``T`` so found becomes a sample count with a margin of twice the scenario's time tolerance:
``K`` = the number of samples ``t_k < T - 2 TIME_TOLERANCE`` (the fault and window comparisons accept
``t_k >= T - TIME_TOLERANCE``). At sample K the shared lane is copied: the plant state, the
controller's whole discrete state (estimates, differentiators, the implicit solver's warm start)
and, for an FMU run, each FMU's serialized state.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math

import numpy as np

from quav_ftc.core.scenario import TIME_TOLERANCE

#: Scenario fields whose differences :func:`shared_until` reasons about (all others must be equal).
_TIMED_FIELDS = ("faults", "disturbances")
_LABELS = ("name", "description")


def shared_until(a, b) -> float:
    """The time [s] before which scenarios ``a`` and ``b`` give the same signals (module docstring); 0 if unsure."""
    if a is b:
        return math.inf
    if type(a) is not type(b) or not dataclasses.is_dataclass(a):
        return 0.0
    until = math.inf
    for f in dataclasses.fields(a):
        if f.name in _LABELS:
            continue
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if va == vb:
            continue
        if f.name == "faults":
            until = min(until, _onset(va), _onset(vb))
        elif f.name == "disturbances":
            until = min(until, va.start, vb.start)
        else:
            return 0.0
    return until


def prefix_signature(scenario, preset, controller: str) -> str:
    """A digest that two runs which may share a prefix have in common: the controller, the preset and every
    scenario field but the labels and the timed ones (:func:`shared_until` decides how long they share).

    Runs with different signatures never share a sample; sorting by it puts candidates next to each other.
    """
    parts = [controller, repr(preset)]
    if dataclasses.is_dataclass(scenario):
        parts += [repr(getattr(scenario, f.name)) for f in dataclasses.fields(scenario)
                  if f.name not in _LABELS + _TIMED_FIELDS]
    else:
        parts.append(str(id(scenario)))
    return hashlib.sha256("\x00".join(parts).encode()).hexdigest()[:16]


def _onset(faults) -> float:
    """The earliest time any effectiveness of ``faults`` (a :class:`~quav_ftc.core.scenario.Faults`) leaves 1."""
    onsets = [faults.onset if p.onset is None else p.onset for p in faults.profiles.values()]
    onsets += [loss.start for loss in faults.losses]
    return min(onsets, default=math.inf)


def shared_samples(until: float, t: np.ndarray) -> int:
    """The number of samples of the grid ``t`` strictly before ``until`` with the margin of the module docstring."""
    if until <= 0.0:
        return 0
    return int(np.searchsorted(t, until - 2.0 * TIME_TOLERANCE, side="left"))


def fork_groups(runs, t: np.ndarray) -> tuple[list[list[int]], int]:
    """Group runs that share a prefix on the grid ``t``; returns ``(groups, K)``.

    Parameters
    ----------
    runs : sequence of (scenario, preset, controller, initial_state)
        The runs (on one grid ``t``).
    t : numpy.ndarray
        The sample instants.

    Returns
    -------
    groups : list of lists of run indices
        Every run is in exactly one group; a group's runs share their first K samples.
    K : int
        The samples every group of two or more runs shares (the smallest group prefix; 0 when no two
        runs share a sample).
    """
    groups: list[list[int]] = []
    prefix: list[int] = []
    for i, (scenario, preset, controller, x0) in enumerate(runs):
        for g, members in enumerate(groups):
            first = runs[members[0]]
            if controller != first[2] or preset != first[1] or not np.array_equal(x0, first[3]):
                continue
            k = shared_samples(shared_until(first[0], scenario), t)
            if k > 0:
                members.append(i)
                prefix[g] = min(prefix[g], k)
                break
        else:
            groups.append([i])
            prefix.append(t.size)
    shared = [k for members, k in zip(groups, prefix) if len(members) > 1]
    return groups, min(shared, default=0)
