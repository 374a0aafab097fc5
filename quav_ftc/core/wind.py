"""Dryden turbulence (MIL-F-8785C low-altitude form), seeded, as a disturbance beside eq. (37).

The turbulence velocities u, v, w [m/s] are white noise through the Dryden shaping filters

    H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + (L_u / V) s)
    H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) (L_v / V) s) / (1 + (L_v / V) s)^2

(H_w as H_v with sigma_w, L_w), whose output has the one-sided PSD ``Phi(omega) = |H(j omega)|^2``
over omega [rad/s] (so ``2 pi |H(j 2 pi f)|^2`` per Hz) and variance sigma^2. Low-altitude scales and
intensities (MIL-F-8785C; h in feet inside the brackets, valid below 1000 ft):
``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2``, ``sigma_w = 0.1 W20``,
``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4``, W20 the wind speed 20 ft above ground
(light 15 kn = 7.7 m/s, moderate 30 kn, severe 45 kn). V is the speed at which the frozen
turbulence field passes the vehicle (Taylor's hypothesis; for a vehicle near hover, the mean wind
speed); fdcl-ftc's and pyfly's Dryden models use the same form.

Discretisation: each filter by the bilinear transform at the scenario's sample time, driven by
white noise of variance pi / dt (one-sided PSD 1 over omega), from ``numpy.random.default_rng(seed)``
(three streams, ``(seed, 0..2)`` for u, v, w); the filters run ``burn_in`` (10 slowest time constants)
before t = 0 so the record starts stationary. u acts along X, v along Y, w along Z (earth axes: the
turbulence frame is taken aligned with a mean wind along X).

Effect on the vehicle: the plant's drag is linear in the air-relative velocity, so a wind velocity
W adds ``drag_rate * W`` to the X, Y, Z accelerations, ``drag_rate`` = (linear drag coefficient) / M
[1/s] (Table 1: KF / M = 0.006 1/s; the linear rotor drag of a real quadrotor is much larger, e.g.
RotorPy's Hummingbird 4 k_d omega_hover / m = 0.45 1/s). A constant mean wind ``mean_m_s`` adds to
the turbulence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import cont2discrete, lfilter

_FEET = 0.3048
#: Longest burn-in [samples] before t = 0 (a bound on work a user's parameters control).
MAX_BURN_IN_SAMPLES = 2_000_000


@dataclass(frozen=True)
class DrydenWind:
    """Seeded Dryden turbulence and a mean wind, active for ``start <= t <= end`` (module docstring)."""

    seed: int = 0
    w20: float = 15 * 0.5144
    altitude_m: float = 10.0
    airspeed_m_s: float = 10.0
    mean_m_s: tuple = (0.0, 0.0, 0.0)
    drag_rate: float = 0.012 / 2.0
    start: float = 0.0
    end: float = math.inf

    def __post_init__(self) -> None:
        for name in ("w20", "drag_rate"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"wind: {name} must be a finite number >= 0, got {value!r}")
        if not (math.isfinite(self.altitude_m) and 0.0 < self.altitude_m <= 1000 * _FEET):
            raise ValueError(f"wind: altitude_m must be in (0, 304.8] (the low-altitude model), "
                             f"got {self.altitude_m!r}")
        if not (math.isfinite(self.airspeed_m_s) and self.airspeed_m_s > 0.0):
            raise ValueError(f"wind: airspeed_m_s must be a finite number > 0, got {self.airspeed_m_s!r}")
        if len(self.mean_m_s) != 3 or not all(math.isfinite(v) for v in self.mean_m_s):
            raise ValueError(f"wind: mean_m_s must be 3 finite numbers, got {self.mean_m_s!r}")
        if not (self.end >= self.start):
            raise ValueError(f"wind: end {self.end!r} is before start {self.start!r}")

    # -- the model --------------------------------------------------------------------------------
    @property
    def scales(self) -> tuple:
        """``((sigma_u, sigma_v, sigma_w), (L_u, L_v, L_w))`` [m/s], [m]."""
        h_ft = self.altitude_m / _FEET
        base = 0.177 + 0.000823 * h_ft
        sigma_w = 0.1 * self.w20
        sigma_uv = sigma_w / base**0.4
        length_uv = self.altitude_m / base**1.2
        return (sigma_uv, sigma_uv, sigma_w), (length_uv, length_uv, self.altitude_m)

    def transfer_functions(self) -> list:
        """``[(num, den)]`` for u, v, w (continuous, numpy polynomial order: highest power first)."""
        (su, sv, sw), (lu, lv, lw) = self.scales
        v = self.airspeed_m_s
        out = [([su * math.sqrt(2.0 * lu / (math.pi * v))], [lu / v, 1.0])]
        for sigma, length in ((sv, lv), (sw, lw)):
            k, tau = sigma * math.sqrt(length / (math.pi * v)), length / v
            out.append(([k * math.sqrt(3.0) * tau, k], [tau * tau, 2.0 * tau, 1.0]))
        return out

    def psd(self, f: np.ndarray) -> np.ndarray:
        """The model's one-sided PSD per Hz, ``2 pi |H(j 2 pi f)|^2``, shape (len(f), 3)."""
        s = 2j * math.pi * np.asarray(f, dtype=float)
        return np.stack([2.0 * math.pi * np.abs(np.polyval(num, s) / np.polyval(den, s)) ** 2
                         for num, den in self.transfer_functions()], axis=1)

    def burn_in(self, dt: float) -> int:
        """Samples run before t = 0: ten of the slowest filter time constant."""
        (_, _, _), lengths = self.scales
        return min(int(math.ceil(10.0 * max(lengths) / self.airspeed_m_s / dt)), MAX_BURN_IN_SAMPLES)

    def velocity_grid(self, n: int, dt: float) -> np.ndarray:
        """Turbulence velocities u, v, w at ``k * dt``, k = 0 .. n-1, shape (n, 3) (no mean, no window)."""
        if self.w20 == 0.0:
            return np.zeros((n, 3))  # no turbulence (the filters' gains would all be 0)
        skip = self.burn_in(dt)
        out = np.empty((n, 3))
        for j, (num, den) in enumerate(self.transfer_functions()):
            b, a, _ = cont2discrete((num, den), dt, method="bilinear")
            white = np.random.default_rng((self.seed, j)).standard_normal(skip + n) * math.sqrt(math.pi / dt)
            out[:, j] = lfilter(np.ravel(b), a, white)[skip:]
        return out

    def acceleration_trace(self, t: np.ndarray, dt: float, duration: float) -> np.ndarray:
        """The wind's X, Y, Z accelerations at times ``t`` of a run of ``duration`` at sample time ``dt``, (N, 3).

        The turbulence is generated on the run's sample grid (the same numbers whatever ``t`` asks
        for) and read at ``t`` by linear interpolation (exact on the grid).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        n = int(round(duration / dt)) + 1
        grid = self.velocity_grid(n, dt)
        k = np.arange(n) * dt
        velocity = np.stack([np.interp(t, k, grid[:, j]) for j in range(3)], axis=1) + np.asarray(self.mean_m_s)
        active = (t >= self.start - 1e-9) & (t <= self.end + 1e-9)
        velocity[~active] = 0.0
        return self.drag_rate * velocity
