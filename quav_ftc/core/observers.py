"""Single-channel extended state observers: the fixed-time ESO of eq. (11) and the linear ESO of
eq. (10).

Both estimate, for a channel ``y'' = f + b u``, the output ``Z1 ~ y``, its rate ``Z2 ~ y'`` and
the total disturbance ``Z3 ~ f + (b - B0) u`` (everything except the ``B0 u`` the observer
models). Both are discretised by forward Euler at the controller's sample time:
``update(y, u, dt)`` takes the measurement ``y`` at the start of the interval and the input
``u`` applied (zero-order held) over it and returns the estimate at the end of the interval,
so the estimate a controller uses at ``t_k`` was built from samples up to ``t_{k-1}``
(no direct feed-through, no algebraic loop with the law). ``substeps > 1`` splits ``dt`` into
equal Euler steps with the same held ``y`` and ``u``.
"""

from __future__ import annotations

import math

import numpy as np

from quav_ftc.core.params import FixedTimeESOGains, LinearESOGains


def _check_dt(dt: float) -> float:
    dt = float(dt)
    if not (dt > 0.0 and math.isfinite(dt)):
        raise ValueError(f"ESO step dt must be a positive finite number, got {dt!r}")
    return dt


class _ExtendedStateEstimate:
    """The estimate ``(Z1, Z2, Z3)`` shared by both observers: reset, read, save and restore."""

    z1 = z2 = z3 = 0.0

    def reset(self, y0: float, rate0: float = 0.0, disturbance0: float = 0.0) -> None:
        """Start the estimate at ``(y0, rate0, disturbance0)``."""
        self.z1, self.z2, self.z3 = float(y0), float(rate0), float(disturbance0)

    @property
    def estimate(self) -> tuple[float, float, float]:
        return self.z1, self.z2, self.z3

    def get_state(self) -> np.ndarray:
        return np.array([self.z1, self.z2, self.z3])

    def set_state(self, state) -> None:
        self.z1, self.z2, self.z3 = (float(v) for v in state)


class FixedTimeESO(_ExtendedStateEstimate):
    """Fixed-time ESO of eq. (11) for one channel.

    ``Z1' = Z2 - M1 [[E1]]^A1 - N1 [[E1]]^B1``,
    ``Z2' = Z3 - M2 [[E1]]^A2 - N2 [[E1]]^B2 + B0 u``,
    ``Z3' = -M3 [[E1]]^A3 - N3 [[E1]]^B3 + s K tanh(E1 / eps)``, with ``E1 = Z1 - y``,
    ``s = gains.robust_sign`` (+1 as printed) and ``eps = gains.tanh_width`` (1 in the paper).

    Parameters
    ----------
    gains : FixedTimeESOGains
        Gains and exponents of one channel (Table 1 by default).
    substeps : int
        Forward-Euler sub-steps per ``update``.
    """

    def __init__(self, gains: FixedTimeESOGains = FixedTimeESOGains(), substeps: int = 1):
        if not 0.0 < gains.A < 1.0 or not gains.B > 1.0:
            raise ValueError(f"fixed-time ESO needs 0 < A < 1 < B, got A={gains.A}, B={gains.B}")
        if gains.tanh_width <= 0.0:
            raise ValueError(f"tanh_width must be > 0, got {gains.tanh_width}")
        if int(substeps) < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        self.gains = gains
        self.substeps = int(substeps)
        self._a = gains.exponents_A
        self._b = gains.exponents_B

    def derivative(self, z1: float, z2: float, z3: float, y: float, u: float):
        """Right-hand side of eq. (11) at estimate ``(z1, z2, z3)``; returns a 3-tuple."""
        g = self.gains
        e = z1 - y
        if e == 0.0:
            return z2, z3 + g.B0 * u, 0.0
        ae = abs(e)
        a1, a2, a3 = self._a
        b1, b2, b3 = self._b
        r = g.robust_sign * g.K * math.tanh(e / g.tanh_width)
        d1 = z2 - math.copysign(g.M1 * ae**a1 + g.N1 * ae**b1, e)
        d2 = z3 - math.copysign(g.M2 * ae**a2 + g.N2 * ae**b2, e) + g.B0 * u
        d3 = r - math.copysign(g.M3 * ae**a3 + g.N3 * ae**b3, e)
        return d1, d2, d3

    def update(self, y: float, u: float, dt: float):
        """Advance the estimate by ``dt`` (forward Euler); returns ``(Z1, Z2, Z3)``."""
        if self.substeps == 1:
            d1, d2, d3 = self.derivative(self.z1, self.z2, self.z3, y, u)
            self.z1 += dt * d1
            self.z2 += dt * d2
            self.z3 += dt * d3
            return self.z1, self.z2, self.z3
        h = dt / self.substeps
        z1, z2, z3 = self.z1, self.z2, self.z3
        for _ in range(self.substeps):
            d1, d2, d3 = self.derivative(z1, z2, z3, y, u)
            z1 += h * d1
            z2 += h * d2
            z3 += h * d3
        self.z1, self.z2, self.z3 = z1, z2, z3
        return z1, z2, z3


class LinearESO(_ExtendedStateEstimate):
    """Linear ESO of eq. (10): ``Z1' = Z2 - b1 E1``, ``Z2' = Z3 - b2 E1 + b0 u``, ``Z3' = -b3 E1``.

    Parameters
    ----------
    gains : LinearESOGains
        Bandwidth ``wo`` (betas = 3 wo, 3 wo^2, wo^3) and input gain ``b0``.
    substeps : int
        Forward-Euler sub-steps per ``update``.
    """

    def __init__(self, gains: LinearESOGains = LinearESOGains(), substeps: int = 1):
        if not gains.wo > 0.0:
            raise ValueError(f"LinearESO bandwidth wo must be > 0, got {gains.wo}")
        if int(substeps) < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        self.gains = gains
        self.substeps = int(substeps)
        self.beta1, self.beta2, self.beta3 = gains.betas
        self.b0 = gains.b0

    def derivative(self, z1: float, z2: float, z3: float, y: float, u: float):
        """Right-hand side of the linear ESO; returns a 3-tuple."""
        e = z1 - y
        return z2 - self.beta1 * e, z3 - self.beta2 * e + self.b0 * u, -self.beta3 * e

    def update(self, y: float, u: float, dt: float):
        """Advance the estimate by ``dt`` (forward Euler); returns ``(Z1, Z2, Z3)``."""
        h = dt / self.substeps
        z1, z2, z3 = self.z1, self.z2, self.z3
        b1, b2, b3, b0 = self.beta1, self.beta2, self.beta3, self.b0
        for _ in range(self.substeps):
            e = z1 - y
            z1, z2, z3 = z1 + h * (z2 - b1 * e), z2 + h * (z3 - b2 * e + b0 * u), z3 - h * b3 * e
        self.z1, self.z2, self.z3 = z1, z2, z3
        return z1, z2, z3

    def continuous_matrices(self):
        """``(A, B, C)`` of ``z' = A z + B [u, y]``: the observer as a linear system."""
        A = np.array([[-self.beta1, 1.0, 0.0], [-self.beta2, 0.0, 1.0], [-self.beta3, 0.0, 0.0]])
        B = np.array([[0.0, self.beta1], [self.b0, self.beta2], [0.0, self.beta3]])
        return A, B, np.eye(3)

    def discrete_matrices(self, dt: float):
        """``(Ad, Bd)`` of one ``update(y, u, dt)``: ``z+ = Ad z + Bd [u, y]`` (forward Euler)."""
        dt = _check_dt(dt)
        A, B, _ = self.continuous_matrices()
        h = dt / self.substeps
        Ad_step, Bd_step = np.eye(3) + h * A, h * B
        Ad, Bd = np.eye(3), np.zeros((3, 2))
        for _ in range(self.substeps):
            Ad, Bd = Ad_step @ Ad, Ad_step @ Bd + Bd_step
        return Ad, Bd
