"""The QUAV plant of eq. (1), (5), (7) with effectiveness faults and disturbances.

State (12,): X, Y, Z, theta, phi, psi, then their rates (``result.STATE_NAMES``).
Input ``u`` (7,): U1, U_X, U_Y, U_Z, U_theta, U_phi, U_psi (``result.CONTROL_NAMES``).
``rho`` (6,): effectiveness factors in [0, 1]; ``F`` (6,): additive disturbances, channel order
``params.CHANNELS``.

Two translation couplings:

- ``paper``: eq. (5) as printed, ``X'' = rho_X U_X - KF X'/M + F_X`` (likewise Y; Z has ``-G``);
  U1 is ignored and position does not depend on the attitude.
- ``rigid_body``: translation driven by the thrust U1 [N] through the actual attitude,
  ``X'' = rho_X (cos phi sin theta cos psi + sin phi sin psi) U1/M - KF X'/M + F_X``,
  ``Y'' = rho_Y (cos phi sin theta sin psi - sin phi cos psi) U1/M - KF Y'/M + F_Y``,
  ``Z'' = rho_Z cos phi cos theta U1/M - G - KF Z'/M + F_Z``; U_X, U_Y, U_Z are ignored.

Both use eq. (7) for the attitude: ``theta'' = rho_theta U_theta - KF theta'/J2 + (J3 - J1) phi' psi'/J2 + F_theta``,
``phi'' = rho_phi U_phi - KF phi'/J1 + (J2 - J3) theta' psi'/J1 + F_phi``,
``psi'' = rho_psi U_psi - KF psi'/J3 + (J1 - J2) theta' phi'/J3 + F_psi``.
"""

from __future__ import annotations

import math

import numpy as np

from quav_ftc.core.params import PlantParameters
from quav_ftc.core.vocabulary import COUPLINGS


def _as_vector(name: str, value, size: int) -> list[float]:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size != size:
        raise ValueError(f"plant input {name} must have {size} elements, got shape {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"plant input {name}[{bad}] is not finite ({arr[bad]!r})")
    return arr.tolist()


def _check_rho(rho: list[float]) -> None:
    for i, r in enumerate(rho):
        if not 0.0 <= r <= 1.0:
            raise ValueError(f"effectiveness rho[{i}] = {r!r} is outside [0, 1]")


class Plant:
    """The 12-state QUAV plant.

    Parameters
    ----------
    params : PlantParameters
        Table 1 by default. M, J1, J2, J3 must be > 0, KF >= 0, all finite.
    coupling : {"paper", "rigid_body"}
        Translation coupling (module docstring).
    """

    def __init__(self, params: PlantParameters = PlantParameters(), coupling: str = "paper"):
        if coupling not in COUPLINGS:
            raise ValueError(f"coupling must be one of {COUPLINGS}, got {coupling!r}")
        for name in ("M", "J1", "J2", "J3"):
            value = getattr(params, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"plant parameter {name} must be a finite number > 0, got {value!r}")
        if not (math.isfinite(params.KF) and params.KF >= 0.0):
            raise ValueError(f"plant parameter KF must be a finite number >= 0, got {params.KF!r}")
        if not math.isfinite(params.G):
            raise ValueError(f"plant parameter G must be finite, got {params.G!r}")
        self.params = params
        self.coupling = coupling
        p = params
        # Pre-computed coefficients of the per-step path.
        self._kv = (p.KF / p.M, p.KF / p.M, p.KF / p.M, p.KF / p.J2, p.KF / p.J1, p.KF / p.J3)
        self._gyro = ((p.J3 - p.J1) / p.J2, (p.J2 - p.J3) / p.J1, (p.J1 - p.J2) / p.J3)
        self._inv_m = 1.0 / p.M
        self._g = p.G

    # -- the per-step path: plain floats ------------------------------------------------------
    def accelerations_fast(self, x, drive, thrust):
        """Six accelerations at state ``x`` (sequence of 12 floats), unchecked per-step path.

        ``drive`` = (6,) constant part (rho U + F, gravity included for the paper coupling);
        ``thrust`` = (rho_X U1/M, rho_Y U1/M, rho_Z U1/M) for the rigid-body coupling, else None.
        """
        # Runs four times per sample: tuples unpacked once instead of indexed term by term.
        kx, ky, kz, kt, kp, ks = self._kv
        gt, gp, gs = self._gyro
        dx, dy, dz, dth, dph, dps = drive
        _, _, _, theta, phi, psi, vx, vy, vz, wt, wp, ws = x
        if thrust is None:
            ax = dx - kx * vx
            ay = dy - ky * vy
            az = dz - kz * vz
        else:
            ct, st = math.cos(theta), math.sin(theta)
            cp, sp = math.cos(phi), math.sin(phi)
            cs, ss = math.cos(psi), math.sin(psi)
            ax = thrust[0] * (cp * st * cs + sp * ss) + dx - kx * vx
            ay = thrust[1] * (cp * st * ss - sp * cs) + dy - ky * vy
            az = thrust[2] * cp * ct + dz - kz * vz
        at = dth - kt * wt + gt * wp * ws
        ap = dph - kp * wp + gp * wt * ws
        as_ = dps - ks * ws + gs * wt * wp
        return ax, ay, az, at, ap, as_

    def held_drive(self, u, rho, F):
        """The parts of the accelerations that are constant over a zero-order-held sample.

        Returns ``(drive, thrust)`` for :meth:`accelerations_fast` (sequences of floats, unchecked).
        """
        g = self._g
        attitude = (rho[3] * u[4] + F[3], rho[4] * u[5] + F[4], rho[5] * u[6] + F[5])
        if self.coupling == "paper":
            return (rho[0] * u[1] + F[0], rho[1] * u[2] + F[1], rho[2] * u[3] + F[2] - g) + attitude, None
        a = u[0] * self._inv_m
        return (F[0], F[1], F[2] - g) + attitude, (rho[0] * a, rho[1] * a, rho[2] * a)

    def _rk4(self, x, drive, thrust, dt, substeps):
        """``(x_next, accelerations at x)``: RK4 over ``dt``; the second item is the first stage."""
        h = dt / substeps
        h2 = 0.5 * h
        h6 = h / 6.0
        acc = self.accelerations_fast
        start = None
        for _ in range(substeps):
            p0, p1, p2, p3, p4, p5, v0, v1, v2, v3, v4, v5 = x
            a1 = acc(x, drive, thrust)
            if start is None:
                start = a1
            xa = (p0 + h2 * v0, p1 + h2 * v1, p2 + h2 * v2, p3 + h2 * v3, p4 + h2 * v4, p5 + h2 * v5,
                  v0 + h2 * a1[0], v1 + h2 * a1[1], v2 + h2 * a1[2], v3 + h2 * a1[3], v4 + h2 * a1[4], v5 + h2 * a1[5])
            a2 = acc(xa, drive, thrust)
            xb = (p0 + h2 * xa[6], p1 + h2 * xa[7], p2 + h2 * xa[8], p3 + h2 * xa[9], p4 + h2 * xa[10], p5 + h2 * xa[11],
                  v0 + h2 * a2[0], v1 + h2 * a2[1], v2 + h2 * a2[2], v3 + h2 * a2[3], v4 + h2 * a2[4], v5 + h2 * a2[5])
            a3 = acc(xb, drive, thrust)
            xc = (p0 + h * xb[6], p1 + h * xb[7], p2 + h * xb[8], p3 + h * xb[9], p4 + h * xb[10], p5 + h * xb[11],
                  v0 + h * a3[0], v1 + h * a3[1], v2 + h * a3[2], v3 + h * a3[3], v4 + h * a3[4], v5 + h * a3[5])
            a4 = acc(xc, drive, thrust)
            x = (
                p0 + h6 * (v0 + 2.0 * (xa[6] + xb[6]) + xc[6]),
                p1 + h6 * (v1 + 2.0 * (xa[7] + xb[7]) + xc[7]),
                p2 + h6 * (v2 + 2.0 * (xa[8] + xb[8]) + xc[8]),
                p3 + h6 * (v3 + 2.0 * (xa[9] + xb[9]) + xc[9]),
                p4 + h6 * (v4 + 2.0 * (xa[10] + xb[10]) + xc[10]),
                p5 + h6 * (v5 + 2.0 * (xa[11] + xb[11]) + xc[11]),
                v0 + h6 * (a1[0] + 2.0 * (a2[0] + a3[0]) + a4[0]),
                v1 + h6 * (a1[1] + 2.0 * (a2[1] + a3[1]) + a4[1]),
                v2 + h6 * (a1[2] + 2.0 * (a2[2] + a3[2]) + a4[2]),
                v3 + h6 * (a1[3] + 2.0 * (a2[3] + a3[3]) + a4[3]),
                v4 + h6 * (a1[4] + 2.0 * (a2[4] + a3[4]) + a4[4]),
                v5 + h6 * (a1[5] + 2.0 * (a2[5] + a3[5]) + a4[5]),
            )
        return x, start

    def advance_fast(self, x, u, rho, F, dt: float, substeps: int = 1) -> tuple:
        """:meth:`advance` on sequences of floats without input validation (simulator path).

        The caller guarantees finite inputs and rho in [0, 1]; returns a 12-tuple of floats.
        """
        drive, thrust = self.held_drive(u, rho, F)
        return self._rk4(tuple(x), drive, thrust, dt, substeps)[0]

    def advance_fast_with_accelerations(self, x, u, rho, F, dt: float, substeps: int = 1) -> tuple:
        """:meth:`advance_fast` that also returns the six accelerations at ``x`` under the held inputs
        (RK4's first stage, so the simulator records the true total disturbance at no extra cost)."""
        drive, thrust = self.held_drive(u, rho, F)
        return self._rk4(tuple(x), drive, thrust, dt, substeps)

    # -- the checked public API ---------------------------------------------------------------
    def _checked(self, x, u, rho, F):
        x = _as_vector("x", x, 12)
        u = _as_vector("u", u, 7)
        rho = _as_vector("rho", rho, 6)
        F = _as_vector("F", F, 6)
        _check_rho(rho)
        return x, u, rho, F

    def accelerations(self, x, u, rho, F) -> np.ndarray:
        """The six second derivatives (X'', ..., psi'') at state ``x`` under the inputs."""
        x, u, rho, F = self._checked(x, u, rho, F)
        drive, thrust = self.held_drive(u, rho, F)
        return np.array(self.accelerations_fast(x, drive, thrust))

    def derivatives(self, x, u, rho, F) -> np.ndarray:
        """``dx/dt`` (12,) of eq. (1), (5), (7) for the chosen coupling."""
        x_list = _as_vector("x", x, 12)
        return np.concatenate([x_list[6:], self.accelerations(x_list, u, rho, F)])

    def advance(self, x, u, rho, F, dt: float, substeps: int = 1) -> np.ndarray:
        """Integrate over ``dt`` with ``substeps`` classical RK4 steps, inputs zero-order held.

        Raises
        ------
        ValueError
            Non-finite inputs, rho outside [0, 1], wrong shapes, dt <= 0 or substeps < 1.
        """
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be a positive finite number, got {dt!r}")
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
        x, u, rho, F = self._checked(x, u, rho, F)
        return np.array(self.advance_fast(x, u, rho, F, dt, int(substeps)))

    def hover_input(self) -> np.ndarray:
        """The input holding a level, resting vehicle still (rho = 1, no disturbance)."""
        u = np.zeros(7)
        u[0] = self.params.M * self.params.G
        u[3] = self.params.G
        return u


def total_disturbance(plant: Plant, x, u, rho, F, eso_input, eso_gain) -> np.ndarray:
    """What each channel's ESO state Z3 should equal: ``y'' - B0 * (the input the ESO is fed)``.

    An ESO models its channel as ``y'' = Z3 + B0 u_eso``; the true total disturbance is therefore
    the actual acceleration minus ``B0 u_eso`` (it contains the fault ``(rho - B0) u`` part, the
    drag, gravity, gyroscopic and coupling terms and F).

    Parameters
    ----------
    plant : Plant
    x, u, rho, F : array_like
        State and plant inputs at the instant.
    eso_input, eso_gain : array_like (6,)
        The input each ESO is fed and its input gain B0 (b0 for a linear ESO).
    """
    acc = plant.accelerations(x, u, rho, F)
    return acc - np.asarray(eso_gain, dtype=float) * np.asarray(eso_input, dtype=float)
