"""The plant of :mod:`quav_ftc.core.plant` over a run axis: eq. (1), (5), (7) and the RK4 step with
zero-order-held inputs for many runs at once, states as (12, runs) arrays.

A separate implementation by necessity: the scalar per-step path works on tuples of floats
(``math.cos``, one term per state). Here the RK4 stages are whole (12, runs) arrays; per element
the arithmetic is the scalar one in the same order (``p + h/2 v``, then ``x + h/6 (k1 + 2 (k2 + k3) + k4)``
written as the scalar's ``v0 + 2 (xa + xb) + xc``), so with the ``paper`` coupling an element is the
scalar value bit for bit, and with ``rigid_body`` equal to the rounding of numpy's sin/cos. The
coefficients are read from the scalar plants (:meth:`BatchPlant.from_plants`).
"""

from __future__ import annotations

import numpy as np

from quav_ftc.core.plant import Plant

#: The couplings this module implements (a plant of another coupling is refused).
BATCH_COUPLINGS = ("paper", "rigid_body")


class BatchPlant:
    """Many plants of one coupling; coefficients of shape (6, runs), (3, runs) and (runs,)."""

    def __init__(self, coupling: str, kv, gyro, inv_m, g):
        if coupling not in BATCH_COUPLINGS:
            raise ValueError(f"the batched plant implements the couplings {BATCH_COUPLINGS}, not {coupling!r}")
        self.coupling = coupling
        self.kv, self.gyro, self.inv_m, self.g = kv, gyro, inv_m, g

    @classmethod
    def from_plants(cls, plants: list[Plant]) -> "BatchPlant":
        couplings = {p.coupling for p in plants}
        if len(couplings) != 1:
            raise ValueError(f"a batch needs plants of one coupling, got {sorted(couplings)}")
        kv = np.array([p._kv for p in plants], dtype=float).T.copy()
        gyro = np.array([p._gyro for p in plants], dtype=float).T.copy()
        return cls(couplings.pop(), kv, gyro, np.array([p._inv_m for p in plants]), np.array([p._g for p in plants]))

    def take(self, index) -> None:
        """Keep the runs ``index`` (run-axis gather)."""
        self.kv, self.gyro = self.kv[:, index].copy(), self.gyro[:, index].copy()
        self.inv_m, self.g = self.inv_m[index], self.g[index]

    def held_drive(self, u, rho, F):
        """:meth:`Plant.held_drive` for (7, runs) inputs and (6, runs) rho, F (or (6, 1), shared by every run):
        ``(drive (6, runs), thrust or None)``."""
        if self.coupling == "paper":
            drive = rho * u[1:] + F
            drive[2] -= self.g
            return drive, None
        drive = np.empty(u[1:].shape)
        drive[0:2] = F[0:2]
        drive[2] = F[2] - self.g
        drive[3:] = rho[3:] * u[4:] + F[3:]
        return drive, rho[:3] * (u[0] * self.inv_m)

    def accelerations(self, x, drive, thrust):
        """The six accelerations (6, runs) at states ``x`` (12, runs) under the held inputs."""
        kx, ky, kz, kt, kp, ks = self.kv
        gt, gp, gs = self.gyro
        theta, phi, psi = x[3], x[4], x[5]
        wt, wp, ws = x[9], x[10], x[11]
        out = np.empty((6,) + x.shape[1:])
        if thrust is None:
            out[:3] = drive[:3] - self.kv[:3] * x[6:9]
        else:
            ct, st = np.cos(theta), np.sin(theta)
            cp, sp = np.cos(phi), np.sin(phi)
            cs, ss = np.cos(psi), np.sin(psi)
            out[0] = thrust[0] * (cp * st * cs + sp * ss) + drive[0] - kx * x[6]
            out[1] = thrust[1] * (cp * st * ss - sp * cs) + drive[1] - ky * x[7]
            out[2] = thrust[2] * cp * ct + drive[2] - kz * x[8]
        out[3] = drive[3] - kt * wt + gt * wp * ws
        out[4] = drive[4] - kp * wp + gp * wt * ws
        out[5] = drive[5] - ks * ws + gs * wt * wp
        return out

    def _slope(self, x, drive, thrust):
        """``dx/dt`` (12, runs): the rates, then the accelerations; returns it and the accelerations."""
        acc = self.accelerations(x, drive, thrust)
        return np.concatenate((x[6:], acc)), acc

    def advance(self, x, drive, thrust, dt: float, substeps: int = 1):
        """``(x_next, accelerations at x)``: RK4 over ``dt`` in ``substeps`` steps (:meth:`Plant._rk4`)."""
        h = dt / substeps
        h2 = 0.5 * h
        h6 = h / 6.0
        start = None
        for _ in range(substeps):
            k1, a1 = self._slope(x, drive, thrust)
            if start is None:
                start = a1
            k2, _ = self._slope(x + h2 * k1, drive, thrust)
            k3, _ = self._slope(x + h2 * k2, drive, thrust)
            k4, _ = self._slope(x + h * k3, drive, thrust)
            x = x + h6 * (k1 + 2.0 * (k2 + k3) + k4)
        return x, start
