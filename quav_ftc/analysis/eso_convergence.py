"""The fixed-time claim measured: ESO convergence time against the initial estimation error.

The paper (section 1, Lemma 1) claims that the convergence time of the fixed-time ESO of eq. (11)
"has an upper bound ... not influenced by the initial estimation error". This module measures it
for the core's observers (:class:`~quav_ftc.core.observers.FixedTimeESO`,
:class:`~quav_ftc.core.observers.LinearESO`, forward Euler at the controller's sample time), in
two settings:

- **open loop** (:func:`open_loop_errors`): the observer watches a known channel
  ``y'' = x3(t) + B0 u(t)`` (:class:`KnownChannel`, every signal analytic), started at the truth
  plus ``e0`` times a unit vector on one estimate;
- **closed loop** (:func:`closed_loop_errors`): a controller of :mod:`quav_ftc.core.controllers`
  flies a scenario on the core's plant; after :meth:`~quav_ftc.core.controllers.Controller.reset`
  one channel's estimate is offset by ``e0``. The truth is the plant's state and its total
  disturbance (acceleration minus ``B0`` times what the ESO is fed), as in the simulator.

**Convergence time** (:func:`convergence_time`): the first sample after which every estimation
error ``|E_i|`` (output, rate, total disturbance) stays within its band ``band_i`` to the end of
the run. The bands are relative to the steady error (:func:`steady_bands`):
``band_i = factor * max |E_i|`` of the unperturbed run (``e0 = 0``) over its second half, plus a
floor that keeps a band positive when that error is zero to rounding. One band per setting is
shared by the observers compared, so both are timed to the same accuracy.

The theory's bounds are in :mod:`quav_ftc.analysis.fixed_time_bounds`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from quav_ftc.core.controllers import Controller
from quav_ftc.core.metrics import time_to_stay_within
from quav_ftc.core.observers import FixedTimeESO, LinearESO
from quav_ftc.core.params import FixedTimeESOGains, LinearESOGains
from quav_ftc.core.plant import Plant
from quav_ftc.core.vocabulary import CHANNELS

#: Index of the estimate that carries the initial error: Z1 (output), Z2 (rate), Z3 (disturbance).
COMPONENTS = ("output", "rate", "disturbance")

#: Most samples one measured run may have (a 1000 s run at 1 ms): bounds a user's duration.
MAX_SAMPLES = 1_000_000


@dataclass(frozen=True)
class KnownChannel:
    """An exact channel: ``y = a cos(w t)``, input ``u = b sin(v t)``, so ``x3 = y'' - B0 u``.

    The defaults are the helix's X reference (eq. 38: 0.5 cos 0.5 t) with a unit sine input.

    Attributes
    ----------
    amplitude, frequency : float
        ``a`` [m] and ``w`` [rad/s] of the output.
    input_amplitude, input_frequency : float
        ``b`` and ``v`` [rad/s] of the input fed to the observer.
    """

    amplitude: float = 0.5
    frequency: float = 0.5
    input_amplitude: float = 1.0
    input_frequency: float = 1.0

    def input(self, t: np.ndarray) -> np.ndarray:
        """The input ``u(t)`` fed to the observer."""
        return self.input_amplitude * np.sin(self.input_frequency * t)

    def truth(self, t: np.ndarray, b0: float) -> np.ndarray:
        """``(N, 3)``: output, rate and total disturbance ``x3 = y'' - b0 u`` at times ``t``."""
        a, w = self.amplitude, self.frequency
        y = a * np.cos(w * t)
        rate = -a * w * np.sin(w * t)
        accel = -a * w * w * np.cos(w * t)
        return np.stack([y, rate, accel - b0 * self.input(t)], axis=1)


def _samples(duration: float, dt: float) -> int:
    if not (math.isfinite(dt) and dt > 0.0 and math.isfinite(duration) and duration >= dt):
        raise ValueError(f"need a sample time dt > 0 and a duration >= dt, got dt={dt!r}, duration={duration!r}")
    n = int(round(duration / dt)) + 1
    if n > MAX_SAMPLES:
        raise ValueError(f"{n} samples (duration {duration} s at {dt} s) exceed the limit of {MAX_SAMPLES}")
    return n


def _offset(e0: float, component: str) -> np.ndarray:
    if component not in COMPONENTS:
        raise ValueError(f"component must be one of {COMPONENTS}, got {component!r}")
    if not math.isfinite(e0):
        raise ValueError(f"initial error e0 must be finite, got {e0!r}")
    offset = np.zeros(3)
    offset[COMPONENTS.index(component)] = e0
    return offset


def make_observer(kind: str, gains, substeps: int = 1):
    """A core observer: ``kind`` ``"fixed_time"`` (eq. 11, :class:`FixedTimeESOGains`) or ``"linear"``
    (eq. 10, :class:`LinearESOGains`)."""
    if kind == "fixed_time":
        return FixedTimeESO(gains, substeps)
    if kind == "linear":
        return LinearESO(gains, substeps)
    raise ValueError(f"observer kind must be 'fixed_time' or 'linear', got {kind!r}")


def observer_gain(observer) -> float:
    """The input gain the observer models (``B0`` or ``b0``)."""
    return observer.gains.B0 if isinstance(observer, FixedTimeESO) else observer.gains.b0


def open_loop_errors(observer, channel: KnownChannel, e0: float, component: str = "output", *,
                     dt: float = 1e-3, duration: float = 10.0):
    """Estimation errors of ``observer`` watching ``channel`` from the truth plus ``e0`` on one estimate.

    Returns
    -------
    t : ndarray (N,)
    error : ndarray (N, 3)
        ``Z_i(t_k) - x_i(t_k)``; row k is the estimate built from samples up to ``t_{k-1}``.
    """
    n = _samples(duration, dt)
    t = np.arange(n) * dt
    truth = channel.truth(t, observer_gain(observer))
    u = channel.input(t)
    observer.reset(*(truth[0] + _offset(e0, component)))
    estimate = np.empty((n, 3))
    estimate[0] = observer.estimate
    y = truth[:, 0].tolist()
    u = u.tolist()
    update = observer.update
    for k in range(n - 1):
        estimate[k + 1] = update(y[k], u[k], dt)
    return t, estimate - truth


def closed_loop_errors(controller_kind: str, preset, scenario, channel: str, e0: float,
                       component: str = "output"):
    """Estimation errors of one channel's ESO while ``controller_kind`` flies ``scenario``.

    The run is the simulator's sampled loop (perfect measurement, inputs, rho and F zero-order
    held, ``preset.plant_substeps`` RK4 steps); the ESO of ``channel`` starts ``e0`` off on
    ``component`` after the controller's reset.

    Returns
    -------
    t : ndarray (M,)
        Up to the last finite sample (M < N when the run blows up: then the error is not finite).
    error : ndarray (M, 3)
    """
    if channel not in CHANNELS:
        raise ValueError(f"channel must be one of {CHANNELS}, got {channel!r}")
    i = CHANNELS.index(channel)
    dt = float(getattr(scenario, "sample_time", None) or preset.sample_time)
    if dt != preset.sample_time:
        preset = dataclasses.replace(preset, sample_time=dt)  # the scenario's sample time wins, as in simulate
    n = _samples(float(scenario.duration), dt)
    t = np.arange(n) * dt
    ref = np.asarray(scenario.reference_trace(t), dtype=float).reshape(n, 12).tolist()
    rho = np.asarray(scenario.effectiveness_trace(t), dtype=float).tolist()
    dist = np.asarray(scenario.disturbance_trace(t), dtype=float).tolist()
    plant = Plant(preset.plant, preset.coupling)
    controller = Controller(controller_kind, preset)
    x = tuple(np.asarray(scenario.initial_state, dtype=float).tolist())
    controller.reset(x)
    observer = controller.channels[i].observer
    observer.set_state(observer.get_state() + _offset(e0, component))
    b = controller.eso_gains[i]
    error = np.full((n, 3), np.nan)
    for k in range(n - 1):
        r = ref[k]
        u, _, _, eso, fed = controller.step(x, (r[0:3], r[3:6], r[6:9], r[9:12]))
        x_next, acc = plant.advance_fast_with_accelerations(x, u, rho[k], dist[k], dt, preset.plant_substeps)
        row = (eso[3 * i] - x[i], eso[3 * i + 1] - x[i + 6], eso[3 * i + 2] - (acc[i] - b * fed[i]))
        if not all(math.isfinite(v) for v in row + tuple(x_next)):
            return t[:k], error[:k]
        error[k] = row
        x = x_next
    return t[:-1], error[:-1]


def steady_bands(reference_errors, factor: float = 2.0, floor=(1e-9, 1e-8, 1e-7)) -> np.ndarray:
    """The bands ``factor * max |E_i|`` over the second half of the unperturbed runs, plus ``floor``.

    Parameters
    ----------
    reference_errors : sequence of ndarray (N, 3)
        The error of each observer compared, run with ``e0 = 0``; the largest steady error of
        them sets the shared band.
    factor : float
        How many times the steady error the band is.
    floor : sequence of 3 floats
        Added to each band [units of output, rate, disturbance].
    """
    if not (math.isfinite(factor) and factor >= 1.0):
        raise ValueError(f"band factor must be >= 1, got {factor!r}")
    steady = np.zeros(3)
    for error in reference_errors:
        error = np.asarray(error, dtype=float)
        steady = np.maximum(steady, np.max(np.abs(error[error.shape[0] // 2:]), axis=0))
    return factor * steady + np.asarray(floor, dtype=float)


def convergence_time(t: np.ndarray, error: np.ndarray, bands) -> float | None:
    """Time from ``t[0]`` until every ``|E_i|`` stays within ``bands[i]`` to the end; ``None`` if it never does.

    ``0.0`` if the error never leaves the bands (:func:`quav_ftc.core.metrics.time_to_stay_within`).
    """
    normalised = np.max(np.abs(np.asarray(error, dtype=float)) / np.asarray(bands, dtype=float), axis=1)
    return time_to_stay_within(np.asarray(t, dtype=float), normalised, 1.0, float(t[0]))


def converged_time(t: np.ndarray, error: np.ndarray, bands, samples: int) -> float | None:
    """:func:`convergence_time`, ``None`` when the run blew up (fewer than ``samples`` rows, see
    :func:`closed_loop_errors`): a truncated run inside its bands at its last sample has not converged."""
    if len(t) < samples:
        return None
    return convergence_time(t, error, bands)


def default_observers(eso: FixedTimeESOGains = FixedTimeESOGains(), linear: LinearESOGains | None = None,
                      substeps: int = 1) -> dict:
    """The pair compared: eq. (11) with ``eso`` and a linear ESO with the same ``B0`` and ``wo = M1 / 3``.

    Table 1's ``(M1, M2, M3) = (3 wo, 3 wo^2, wo^3)`` with ``wo = 12`` is the linear ESO's bandwidth
    parameterisation, and ``wo = 12`` is also the equivalent bandwidth ``3 l3 / l2`` of eq. (11)'s
    linear limit (docs/analysis.md).
    """
    linear = linear or LinearESOGains(wo=eso.M1 / 3.0, b0=eso.B0)
    return {"fixed_time": make_observer("fixed_time", eso, substeps),
            "linear": make_observer("linear", linear, substeps)}


def initial_errors(low_exponent: int = -3, high_exponent: int = 6, per_decade: int = 2) -> np.ndarray:
    """``e0`` on a log grid from ``10^low`` to ``10^high`` (``per_decade`` points per decade)."""
    if not (low_exponent < high_exponent and 1 <= per_decade <= 10 and high_exponent - low_exponent <= 20):
        raise ValueError(f"need low < high exponents spanning at most 20 decades and 1-10 points per decade, "
                         f"got {low_exponent}, {high_exponent}, {per_decade}")
    count = (high_exponent - low_exponent) * per_decade + 1
    return np.logspace(low_exponent, high_exponent, count)


def sweep(run, names, e0_values, components=COMPONENTS[::2], band_factor: float = 2.0, bands=None) -> dict:
    """Convergence times of several observers (or controllers) against ``e0``.

    Parameters
    ----------
    run : callable
        ``run(name, e0, component) -> (t, error)`` (a closure over :func:`open_loop_errors` or
        :func:`closed_loop_errors`); ``run(name, 0.0, component)`` is the unperturbed run.
    names : sequence of str
        What is compared (they share one band per component, :func:`steady_bands`).
    e0_values : sequence of float
    components : sequence of str
        Which estimate carries the initial error (:data:`COMPONENTS`).
    band_factor : float
    bands : dict, optional
        ``{component: 3 bands}`` shared by several settings (to time them to one accuracy): each
        band used is the larger of this and the sweep's own :func:`steady_bands`, so that an
        unperturbed run always converges.

    Returns
    -------
    dict
        ``{component: {"bands": [3] (those used), "own_steady_bands": [3] (of this sweep),
        "baseline_s": {name: T at e0 = 0}, "times_s": {name: [T or None per e0]}}}``.
    """
    out = {}
    for component in components:
        reference = {name: run(name, 0.0, component) for name in names}
        samples = {name: len(t) for name, (t, _) in reference.items()}
        own = steady_bands([e for _, e in reference.values()], band_factor)
        band = own if bands is None else np.maximum(own, np.asarray(bands[component], dtype=float))
        times = {}
        for name in names:
            times[name] = [converged_time(*run(name, float(e0), component), band, samples[name])
                           for e0 in e0_values]
        out[component] = {"bands": band.tolist(), "own_steady_bands": own.tolist(),
                          "baseline_s": {n: convergence_time(*reference[n], band) for n in names},
                          "times_s": times}
    return out


def fit_growth_models(e0, times, smallest_e0: float) -> dict:
    """Least-squares fits of the two candidate shapes of ``T(e0)`` over ``e0 >= smallest_e0``.

    - ``logarithmic``: ``T = a + b log10(e0)`` (a linear ESO: ``b ~ ln(10) / wo``);
    - ``saturating``: ``T = T_inf - C e0^-d`` (fixed time), ``d`` searched on a grid 0.02 .. 1 (the
      fit is linear in ``T_inf`` and ``C`` for each ``d``); bi-limit homogeneity predicts
      ``d`` = :func:`~quav_ftc.analysis.fixed_time_bounds.tail_exponent`.

    Returns
    -------
    dict
        ``{"logarithmic": {"a", "b", "rms_s"}, "saturating": {"T_inf", "C", "d", "rms_s"}, "points"}``;
        ``None`` entries when fewer than three converged points are in range.
    """
    e0 = np.asarray(e0, dtype=float)
    t = np.array([np.nan if v is None else v for v in times], dtype=float)
    keep = (e0 >= smallest_e0) & np.isfinite(t)
    x, y = e0[keep], t[keep]
    if x.size < 3:
        return {"logarithmic": None, "saturating": None, "points": int(x.size)}

    def linear_fit(basis):
        design = np.stack([np.ones_like(basis), basis], axis=1)
        coef, *_ = np.linalg.lstsq(design, y, rcond=None)
        return coef, float(np.sqrt(np.mean((design @ coef - y) ** 2)))

    (a, b), rms_log = linear_fit(np.log10(x))
    best = None
    for d in np.linspace(0.02, 1.0, 50):
        (t_inf, minus_c), rms = linear_fit(x ** -d)
        if best is None or rms < best[3]:
            best = (t_inf, -minus_c, d, rms)
    return {"logarithmic": {"a": float(a), "b": float(b), "rms_s": rms_log},
            "saturating": {"T_inf": float(best[0]), "C": float(best[1]), "d": float(best[2]), "rms_s": best[3]},
            "points": int(x.size)}
