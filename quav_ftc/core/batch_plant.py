"""The plant of :mod:`quav_ftc.core.plant` over a run axis: eq. (1), (5), (7) and the RK4 step with
zero-order-held inputs for many runs at once, as one compiled kernel per sample (:func:`plant_sample`).

A separate implementation by necessity: the scalar per-step path works on tuples of floats (``math.cos``,
one term per state) through a Python object. The kernel is that path per run, statement by statement in
its order (``p + h/2 v``, then ``p + h/6 (v + 2 (xa + xb) + xc)``), so an element is the scalar value bit
for bit (:mod:`quav_ftc.core.jit`). The coefficients are read from the scalar plants
(:meth:`BatchPlant.from_plants`).
"""

from __future__ import annotations

import math

import numpy as np

from quav_ftc.core.jit import kernel
from quav_ftc.core.plant import Plant

#: The couplings this module implements (``rotors``: :mod:`quav_ftc.core.batch_rotors`).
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

    def sample(self, x, record, k: int, rho, F, b, fed, dt: float, substeps: int, advance: bool, alive, x_next,
               flag) -> int:
        """One sample of every live run (:func:`plant_sample`); returns the number of runs flagged."""
        return plant_sample(x, record, k, rho, F, b, fed, self.kv, self.gyro, self.inv_m, self.g,
                            self.coupling != "paper", dt, substeps, advance, alive, x_next, flag)


@kernel(inline=True)
def _accelerations(s, drive, thrust, rigid, kv, gyro, j, out):
    """:meth:`Plant.accelerations_fast` at stage state ``s`` (12,) of run ``j`` into ``out`` (6,)."""
    if rigid:
        ct, st = math.cos(s[3]), math.sin(s[3])
        cp, sp = math.cos(s[4]), math.sin(s[4])
        cs, ss = math.cos(s[5]), math.sin(s[5])
        out[0] = thrust[0] * (cp * st * cs + sp * ss) + drive[0] - kv[0, j] * s[6]
        out[1] = thrust[1] * (cp * st * ss - sp * cs) + drive[1] - kv[1, j] * s[7]
        out[2] = thrust[2] * cp * ct + drive[2] - kv[2, j] * s[8]
    else:
        out[0] = drive[0] - kv[0, j] * s[6]
        out[1] = drive[1] - kv[1, j] * s[7]
        out[2] = drive[2] - kv[2, j] * s[8]
    out[3] = drive[3] - kv[3, j] * s[9] + gyro[0, j] * s[10] * s[11]
    out[4] = drive[4] - kv[4, j] * s[10] + gyro[1, j] * s[9] * s[11]
    out[5] = drive[5] - kv[5, j] * s[11] + gyro[2, j] * s[9] * s[10]


@kernel
def plant_sample(x, record, k, rho, F, b, fed, kv, gyro, inv_m, g, rigid, dt, substeps, advance, alive, x_next,
                 flag):
    """One zero-order-held sample of the plant for every live run (``alive``).

    Parameters
    ----------
    x : (12, runs)
        States at the sample.
    record, k : (runs, samples, 45), int
        The record of sample ``k`` (:func:`~quav_ftc.core.batch_controllers.controller_sample`): the controllers'
        outputs ``record[j, k, 12:19]``, held, are read; the true total disturbance is written to
        ``record[j, k, 39:45]``.
    rho, F : (runs, 6) or (1, 6)
        Effectiveness and disturbance, held (one row: shared by every run).
    b, fed : (6, runs)
        The ESOs' input gains and what they were fed: the true total disturbance is ``acc - b fed``.
    dt, substeps, advance
        RK4 over ``dt`` in ``substeps`` steps into ``x_next`` when ``advance`` (not at a run's last sample).

    Writes ``x_next`` and the true total disturbance (the accelerations at ``x`` minus ``b fed``); ``flag[j] = 3``
    where the rigid-body step left run j non-finite (the scalar plant may raise there: math.cos(inf)).
    Returns the number of runs flagged.
    """
    h = dt / substeps
    h2 = 0.5 * h
    h6 = h / 6.0
    drive, thrust = np.empty(6), np.empty(3)
    s, p = np.empty(12), np.empty(12)
    a1, a2, a3, a4 = np.empty(6), np.empty(6), np.empty(6), np.empty(6)
    acc0, va, vb = np.empty(6), np.empty(6), np.empty(6)
    rho_shared, F_shared = rho.shape[0] == 1, F.shape[0] == 1
    flagged = 0
    for j in range(x.shape[1]):
        if not alive[j]:
            continue
        c, f = (0 if rho_shared else j), (0 if F_shared else j)
        # held_drive
        if rigid:
            drive[0], drive[1], drive[2] = F[f, 0], F[f, 1], F[f, 2] - g[j]
            a = record[j, k, 12] * inv_m[j]
            thrust[0], thrust[1], thrust[2] = rho[c, 0] * a, rho[c, 1] * a, rho[c, 2] * a
        else:
            drive[0] = rho[c, 0] * record[j, k, 13] + F[f, 0]
            drive[1] = rho[c, 1] * record[j, k, 14] + F[f, 1]
            drive[2] = rho[c, 2] * record[j, k, 15] + F[f, 2] - g[j]
        drive[3] = rho[c, 3] * record[j, k, 16] + F[f, 3]
        drive[4] = rho[c, 4] * record[j, k, 17] + F[f, 4]
        drive[5] = rho[c, 5] * record[j, k, 18] + F[f, 5]
        for i in range(12):
            p[i] = x[i, j]
        if advance:
            for step in range(substeps):
                _accelerations(p, drive, thrust, rigid, kv, gyro, j, a1)
                if step == 0:
                    acc0[:] = a1
                for i in range(6):
                    s[i] = p[i] + h2 * p[6 + i]
                    s[6 + i] = p[6 + i] + h2 * a1[i]
                _accelerations(s, drive, thrust, rigid, kv, gyro, j, a2)
                for i in range(6):
                    va[i] = s[6 + i]
                    s[i] = p[i] + h2 * va[i]
                    s[6 + i] = p[6 + i] + h2 * a2[i]
                _accelerations(s, drive, thrust, rigid, kv, gyro, j, a3)
                for i in range(6):
                    vb[i] = s[6 + i]
                    s[i] = p[i] + h * vb[i]
                    s[6 + i] = p[6 + i] + h * a3[i]
                _accelerations(s, drive, thrust, rigid, kv, gyro, j, a4)
                for i in range(6):
                    vc = s[6 + i]
                    p[6 + i], p[i] = (p[6 + i] + h6 * (a1[i] + 2.0 * (a2[i] + a3[i]) + a4[i]),
                                      p[i] + h6 * (p[6 + i] + 2.0 * (va[i] + vb[i]) + vc))
            finite = True
            for i in range(12):
                x_next[i, j] = p[i]
                finite = finite and math.isfinite(p[i])
            if rigid and not finite:
                flag[j] = 3
                flagged += 1
        else:
            _accelerations(p, drive, thrust, rigid, kv, gyro, j, acc0)
        for i in range(6):
            record[j, k, 39 + i] = acc0[i] - b[i, j] * fed[i, j]
    return flagged
