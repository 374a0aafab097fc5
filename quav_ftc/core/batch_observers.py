"""The extended state observers of :mod:`quav_ftc.core.observers` as compiled per-element kernels: one
forward-Euler update of the fixed-time ESO (eq. 11) or the linear ESO (eq. 10), for the batched controller
(:mod:`.batch_controllers`).

A separate implementation by necessity (the scalar observers are float Python objects with one estimate
each); each kernel is the scalar ``update`` statement by statement, its ``e == 0`` branch included, so an
element equals the scalar estimate bit for bit (:mod:`quav_ftc.core.jit`). The gains are read from the
scalar observers (:func:`observer_gains`), so there is one construction and one validation of them.
"""

from __future__ import annotations

import math

import numpy as np

from quav_ftc.core.jit import kernel
from quav_ftc.core.observers import FixedTimeESO, LinearESO

#: Gains of the fixed-time ESO per element, in the order :func:`fixed_time_update` reads them.
FIXED_TIME_GAINS = ("M1", "N1", "a1", "b1", "M2", "N2", "a2", "b2", "M3", "N3", "a3", "b3", "sK", "width", "B0")
#: Gains of the linear ESO per element.
LINEAR_GAINS = ("beta1", "beta2", "beta3", "b0")


def _fixed_time_gains(o: FixedTimeESO) -> tuple:
    g = o.gains
    (a1, a2, a3), (b1, b2, b3) = o._a, o._b
    # robust_sign * K is the product the scalar derivative forms first.
    return (g.M1, g.N1, a1, b1, g.M2, g.N2, a2, b2, g.M3, g.N3, a3, b3, g.robust_sign * g.K, g.tanh_width, g.B0)


def _linear_gains(o: LinearESO) -> tuple:
    return (o.beta1, o.beta2, o.beta3, o.b0)


def observer_gains(observers) -> tuple:
    """``(fixed_time, substeps, gains)`` of a nested list (channels x runs) of scalar observers of one kind and
    one sub-step count; ``gains`` is (channels, runs, :data:`FIXED_TIME_GAINS` or :data:`LINEAR_GAINS`)."""
    flat = [o for row in observers for o in row]
    kinds = {type(o) for o in flat}
    substeps = {o.substeps for o in flat}
    if len(kinds) != 1 or len(substeps) != 1:
        raise ValueError("a batch needs observers of one kind and one sub-step count")
    fixed_time = kinds.pop() is FixedTimeESO
    extract = _fixed_time_gains if fixed_time else _linear_gains
    gains = np.array([[extract(o) for o in row] for row in observers], dtype=float)
    return fixed_time, substeps.pop(), gains


@kernel(inline=True)
def _fixed_time_derivative(z1, z2, z3, y, u, g):
    e = z1 - y
    if e == 0.0:
        return z2, z3 + g[14] * u, 0.0
    ae = abs(e)
    r = g[12] * math.tanh(e / g[13])
    d1 = z2 - math.copysign(g[0] * ae ** g[2] + g[1] * ae ** g[3], e)
    d2 = z3 - math.copysign(g[4] * ae ** g[6] + g[5] * ae ** g[7], e) + g[14] * u
    d3 = r - math.copysign(g[8] * ae ** g[10] + g[9] * ae ** g[11], e)
    return d1, d2, d3


@kernel(inline=True)
def fixed_time_update(z1, z2, z3, y, u, dt, substeps, g):
    """:meth:`quav_ftc.core.observers.FixedTimeESO.update` from estimate ``(z1, z2, z3)``: the new estimate."""
    if substeps == 1:
        d1, d2, d3 = _fixed_time_derivative(z1, z2, z3, y, u, g)
        return z1 + dt * d1, z2 + dt * d2, z3 + dt * d3
    h = dt / substeps
    for _ in range(substeps):
        d1, d2, d3 = _fixed_time_derivative(z1, z2, z3, y, u, g)
        z1 += h * d1
        z2 += h * d2
        z3 += h * d3
    return z1, z2, z3


@kernel(inline=True)
def linear_update(z1, z2, z3, y, u, dt, substeps, g):
    """:meth:`quav_ftc.core.observers.LinearESO.update` from estimate ``(z1, z2, z3)``: the new estimate."""
    h = dt / substeps
    b1, b2, b3, b0 = g[0], g[1], g[2], g[3]
    for _ in range(substeps):
        e = z1 - y
        z1, z2, z3 = z1 + h * (z2 - b1 * e), z2 + h * (z3 - b2 * e + b0 * u), z3 - h * b3 * e
    return z1, z2, z3
