"""Sensor faults and measurement noise: what the controller measures instead of the true state.

A :class:`SensorFault` acts on one of the 12 states (:data:`~quav_ftc.core.vocabulary.STATE_NAMES`)
for ``start <= t <= end``; values are in the state's SI unit (m, rad, m/s, rad/s). Types
(:data:`SENSOR_FAULT_TYPES`):

- ``bias``: + ``value``;
- ``drift``: + ``value * (t - start)`` (``value`` per second);
- ``noise``: + white Gaussian noise of spectral density ``value`` [unit/sqrt(Hz)]: per-sample
  standard deviation ``value / sqrt(dt)`` at the sample time dt, so the sampled sequence has the
  two-sided PSD value^2 (one-sided 2 value^2) up to the Nyquist frequency;
- ``frozen``: the measurement holds the value it had at the last sample before ``start``;
- ``delay``: the measurement is the state ``value`` samples old (an integer >= 0; before the run's
  first sample the first one is repeated).

Order of application at sample k: delay and frozen act on the true state (frozen wins), then bias,
drift and noise are added (their sum is one table over the sample grid, filled once).

Seeded and reproducible: noise term j draws from ``numpy.random.default_rng((seed, j))`` (PCG64), j
counting the noise faults in file order, so adding a term does not change the others' noise.
:class:`Measurement` holds the run-time part (the delay line and the frozen values); its
:meth:`~Measurement.get_state` / :meth:`~Measurement.set_state` round-trip it exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quav_ftc.core.vocabulary import STATE_NAMES

#: Sensor fault types (module docstring).
SENSOR_FAULT_TYPES = ("bias", "drift", "noise", "frozen", "delay")
#: Longest delay [samples] a fault may ask for (a bound on the delay line a user controls).
MAX_DELAY_SAMPLES = 100_000
_TIME_TOLERANCE = 1e-9


@dataclass(frozen=True)
class SensorFault:
    """One fault on the measurement of one state (module docstring)."""

    state: str
    type: str
    value: float = 0.0
    start: float = 0.0
    end: float = math.inf

    def __post_init__(self) -> None:
        if self.state not in STATE_NAMES:
            raise ValueError(f"sensor fault: state must be one of {STATE_NAMES}, got {self.state!r}")
        if self.type not in SENSOR_FAULT_TYPES:
            raise ValueError(f"sensor fault: type must be one of {SENSOR_FAULT_TYPES}, got {self.type!r}")
        if not math.isfinite(self.value):
            raise ValueError(f"sensor fault: value must be finite, got {self.value!r}")
        if not (self.end >= self.start):
            raise ValueError(f"sensor fault: end {self.end!r} is before start {self.start!r}")
        if self.type == "noise" and self.value < 0.0:
            raise ValueError(f"sensor fault: a noise density must be >= 0, got {self.value!r}")
        if self.type == "delay" and not (self.value == int(self.value) and 0 <= self.value <= MAX_DELAY_SAMPLES):
            raise ValueError(f"sensor fault: a delay must be an integer number of samples in "
                             f"[0, {MAX_DELAY_SAMPLES}], got {self.value!r}")

    def active(self, t: np.ndarray) -> np.ndarray:
        return (t >= self.start - _TIME_TOLERANCE) & (t <= self.end + _TIME_TOLERANCE)


@dataclass(frozen=True)
class Sensors:
    """The scenario's sensor faults and the seed of their noise."""

    seed: int = 0
    faults: tuple = ()

    def additive_trace(self, t: np.ndarray, dt: float) -> np.ndarray:
        """Bias + drift + noise per state on the time array ``t`` (the grid of sample time ``dt``), (N, 12)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((t.size, len(STATE_NAMES)))
        noise_index = 0
        for fault in self.faults:
            column = out[:, STATE_NAMES.index(fault.state)]
            on = fault.active(t)
            if fault.type == "bias":
                column[on] += fault.value
            elif fault.type == "drift":
                column[on] += fault.value * (t[on] - fault.start)
            elif fault.type == "noise":
                rng = np.random.default_rng((self.seed, noise_index))
                noise_index += 1
                # Drawn for every sample (not only the active ones) so the window does not shift the stream.
                column[on] += (fault.value / math.sqrt(dt)) * rng.standard_normal(t.size)[on]
        return out

    @property
    def has_state(self) -> bool:
        """Whether a fault needs the run-time part (delay or frozen)."""
        return any(f.type in ("delay", "frozen") for f in self.faults)


class Measurement:
    """The measurement of one run: ``measure(k, x)`` at sample k of the grid ``k * dt``.

    Parameters
    ----------
    sensors : Sensors
    t : numpy.ndarray
        The sample instants of the run.
    dt : float
        The sample time.
    """

    def __init__(self, sensors: Sensors, t: np.ndarray, dt: float):
        n = t.size
        self._additive = sensors.additive_trace(t, dt).tolist()
        delays = [0] * 12
        delay_on = [[False] * n for _ in range(12)]
        frozen_on = [[False] * n for _ in range(12)]
        for fault in sensors.faults:
            i = STATE_NAMES.index(fault.state)
            on = fault.active(t).tolist()
            if fault.type == "delay":
                delays[i] = max(delays[i], int(fault.value))
                delay_on[i] = [a or b for a, b in zip(delay_on[i], on)]
            elif fault.type == "frozen":
                frozen_on[i] = [a or b for a, b in zip(frozen_on[i], on)]
        self._delays = delays
        self._delay_on = delay_on
        self._frozen_on = frozen_on
        # One sample more than the longest delay: a frozen value is the sample before the fault.
        self._depth = max(delays) + 2
        self.reset()

    def reset(self) -> None:
        #: The last ``depth`` true states (newest last) and the frozen values.
        self.history = []
        self.frozen = [None] * 12

    def measure(self, k: int, x) -> list:
        """The 12 measured values at sample ``k`` for the true state ``x``."""
        history = self.history
        history.append(list(x))
        if len(history) > self._depth:
            del history[0]
        y = list(x)
        for i in range(12):
            if self._delay_on[i][k]:
                y[i] = history[max(len(history) - 1 - self._delays[i], 0)][i]
            if self._frozen_on[i][k]:
                if self.frozen[i] is None:
                    previous = history[-2] if len(history) > 1 else history[-1]
                    self.frozen[i] = previous[i]
                y[i] = self.frozen[i]
            else:
                self.frozen[i] = None
        extra = self._additive[k]
        return [a + b for a, b in zip(y, extra)]

    def get_state(self) -> list:
        """The delay line and frozen values as one flat list of floats (NaN = not frozen)."""
        out = [float(len(self.history))]
        for row in self.history:
            out += row
        out += [math.nan if v is None else v for v in self.frozen]
        return out

    def set_state(self, state) -> None:
        values = [float(v) for v in state]
        m = int(values[0]) if values and math.isfinite(values[0]) else -1
        if not 0 <= m <= self._depth or len(values) != 1 + 12 * m + 12:
            raise ValueError("measurement state has the wrong layout")
        self.history = [values[1 + 12 * j: 13 + 12 * j] for j in range(m)]
        self.frozen = [None if math.isnan(v) else v for v in values[1 + 12 * m:]]
