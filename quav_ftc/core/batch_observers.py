"""The extended state observers of :mod:`quav_ftc.core.observers` over a run axis: forward-Euler
updates of the fixed-time ESO (eq. 11) and the linear ESO (eq. 10) for every (channel, run) element
at once.

A separate implementation by necessity (the scalar observers are float Python objects with one
estimate each, and the fixed-time one branches on ``e == 0``); the arithmetic is the scalar one in
the same order, so an element equals the scalar estimate to rounding. The gains are read from the
scalar observers themselves (:meth:`BatchESO.from_observers`), so there is one construction and one
validation of them.
"""

from __future__ import annotations

import numpy as np

from quav_ftc.core.observers import FixedTimeESO, LinearESO

#: Gains of the fixed-time ESO per element, in the order :meth:`BatchESO.update` unpacks them.
_FIXED_TIME_GAINS = ("M1", "N1", "a1", "b1", "M2", "N2", "a2", "b2", "M3", "N3", "a3", "b3", "sK", "width", "B0")
_LINEAR_GAINS = ("beta1", "beta2", "beta3", "b0")


def _fixed_time_gains(o: FixedTimeESO) -> tuple:
    g = o.gains
    (a1, a2, a3), (b1, b2, b3) = o._a, o._b
    # robust_sign * K is the product the scalar derivative forms first.
    return (g.M1, g.N1, a1, b1, g.M2, g.N2, a2, b2, g.M3, g.N3, a3, b3, g.robust_sign * g.K, g.tanh_width, g.B0)


def _linear_gains(o: LinearESO) -> tuple:
    return (o.beta1, o.beta2, o.beta3, o.b0)


class BatchESO:
    """The observers of every channel of every run: gains of shape (channels, runs).

    Build with :meth:`from_observers`. The estimates are not held here (the batched controller
    holds ``z1, z2, z3``); :meth:`update` maps old estimates to new ones.
    """

    def __init__(self, kind: str, gains: dict, substeps: int):
        self.kind = kind
        self.gains = gains
        self.substeps = substeps

    @classmethod
    def from_observers(cls, observers) -> "BatchESO":
        """From a nested list (channels x runs) of scalar observers, all of one kind and sub-step count."""
        flat = [o for row in observers for o in row]
        kinds = {type(o) for o in flat}
        substeps = {o.substeps for o in flat}
        if len(kinds) != 1 or len(substeps) != 1:
            raise ValueError("a batch needs observers of one kind and one sub-step count")
        kind = kinds.pop()
        names, extract = ((_FIXED_TIME_GAINS, _fixed_time_gains) if kind is FixedTimeESO
                          else (_LINEAR_GAINS, _linear_gains))
        table = np.array([[extract(o) for o in row] for row in observers], dtype=float)
        gains = {name: np.ascontiguousarray(table[..., i]) for i, name in enumerate(names)}
        return cls("fixed_time" if kind is FixedTimeESO else "linear", gains, substeps.pop())

    def take(self, index) -> None:
        """Keep the runs ``index`` (run-axis gather)."""
        self.gains = {name: np.ascontiguousarray(g[:, index]) for name, g in self.gains.items()}

    def update(self, z1, z2, z3, y, u, dt: float):
        """The estimates after one sample of length ``dt`` with measurement ``y`` and input ``u`` held."""
        step = self._fixed_time_step if self.kind == "fixed_time" else self._linear_step
        h = dt / self.substeps  # exactly dt for one sub-step, as in the scalar observers
        for _ in range(self.substeps):
            z1, z2, z3 = step(z1, z2, z3, y, u, h)
        return z1, z2, z3

    def _fixed_time_step(self, z1, z2, z3, y, u, h):
        g = self.gains
        e = z1 - y
        ae = np.abs(e)
        r = g["sK"] * np.tanh(e / g["width"])
        d1 = z2 - np.copysign(g["M1"] * ae ** g["a1"] + g["N1"] * ae ** g["b1"], e)
        d2 = z3 - np.copysign(g["M2"] * ae ** g["a2"] + g["N2"] * ae ** g["b2"], e) + g["B0"] * u
        d3 = r - np.copysign(g["M3"] * ae ** g["a3"] + g["N3"] * ae ** g["b3"], e)
        return z1 + h * d1, z2 + h * d2, z3 + h * d3

    def _linear_step(self, z1, z2, z3, y, u, h):
        g = self.gains
        e = z1 - y
        return (z1 + h * (z2 - g["beta1"] * e), z2 + h * (z3 - g["beta2"] * e + g["b0"] * u),
                z3 - h * g["beta3"] * e)
