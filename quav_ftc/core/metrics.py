"""Per-channel performance metrics of one closed-loop run (:class:`~quav_ftc.core.result.SimulationResult`).

Units are SI throughout: metres for X, Y, Z, radians for theta, phi, psi; the bands are given in
metres and degrees (:class:`MetricSettings`) and converted. The tracking error is
``e = y - y_d`` (:meth:`SimulationResult.channel_error`); theta_d and phi_d are the AISC outputs.

Windows (all inclusive of their end samples):

- the *evaluation window* ``[transient_end, end of run]`` (default ``transient_end`` = 5 s, which
  leaves out the initial transient from the paper's initial offsets, X 0 vs 0.5 m and psi 59 vs
  60 deg): ``rmse``, ``iae``, ``max_abs_error``, ``control_effort``, ``max_abs_control``,
  ``chattering_index``, ``eso_estimation_error``;
- the *disturbance window* (the scenario's, 10-20 s in the paper): ``rmse_disturbed``,
  ``max_abs_error_disturbed``;
- the *post-fault window* ``[onset, end]``: ``rmse_post_fault``, ``max_abs_error_post_fault``,
  ``recovery_time_s``, ``recovery_time_relative_s``, ``chattering_index_post_fault``;
- the *pre-fault window* ``[onset - pre_fault_window, onset)`` (default 5 s): the level that
  ``recovery_time_relative_s`` returns to;
- the *initial transient* ``[0, transient_end)``: ``overshoot``;
- the *quiet start* ``[0, first event)``, up to the start of the disturbance window or the fault
  onset, whichever comes first (the end of the run if neither): ``settling_time_s``.

Definitions:

``rmse``
    sqrt(mean(e^2)) over the window's samples.
``iae``
    integral of |e| dt (trapezoidal rule).
``max_abs_error``
    max |e|.
``recovery_time_s``
    time after the fault onset until |e| enters the band and stays inside it to the end of the run;
    0 if |e| never leaves the band after the onset; ``None`` if it is still outside at the end.
``recovery_time_relative_s``
    the same with the run's own pre-fault accuracy as the band: ``relative_band_factor`` (2) times
    max |e| over the pre-fault window, but at least ``relative_band_floor`` (1e-3) times the fixed
    band (so that a numerically exact pre-fault track does not make the band zero). It tells how
    long the fault costs a controller relative to how well it tracked before, where the fixed band
    only tells whether the fault pushed it out of an absolute tolerance.
``settling_time_s``
    the classic 5 % settling time of the initial offset: time from t = 0 until |e| enters
    ``settling_fraction`` (5 %) of |e(0)| and stays there to the end of the quiet start; ``None``
    if it is outside at the end of the quiet start, or when |e(0)| is below ``relative_band_floor``
    times the fixed band (no initial offset to settle: Y and Z start on their references).
``overshoot``
    how far the error crosses zero to the side opposite its initial value during the initial
    transient, max(0, max(-sgn(e(0)) e)); ``None`` when |e(0)| is below ``relative_band_floor``
    (1e-3) times the band (no initial step to overshoot).
``control_effort``
    RMS of the applied virtual control of the channel (U_X ... U_psi).
``max_abs_control``
    max |U| of the channel.
``chattering_index``
    total variation of the applied control per second: sum |U[k+1] - U[k]| / window length.
``chattering_index_post_fault``
    the same over the post-fault window (the paper's chattering claim is about the faulty phase).
``eso_estimation_error``
    RMS of Z3 - (true total disturbance) per channel.

A diverged run (``status != "ok"``) gets ``None`` for every metric: numbers over the part before
the divergence would look better than the run was.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quav_ftc.core.result import SimulationResult
from quav_ftc.core.vocabulary import ATTITUDE_CHANNELS, CHANNELS, CONTROL_NAMES

METRIC_NAMES = (
    "rmse",
    "iae",
    "max_abs_error",
    "rmse_disturbed",
    "max_abs_error_disturbed",
    "rmse_post_fault",
    "max_abs_error_post_fault",
    "recovery_time_s",
    "recovery_time_relative_s",
    "settling_time_s",
    "overshoot",
    "control_effort",
    "max_abs_control",
    "chattering_index",
    "chattering_index_post_fault",
    "eso_estimation_error",
)


@dataclass(frozen=True)
class MetricSettings:
    """Windows and bands of the metrics (see the module docstring).

    Attributes
    ----------
    transient_end : float
        End of the initial transient [s]; the evaluation window starts here.
    position_band_m : float
        |e| band of X, Y, Z for recovery [m].
    attitude_band_deg : float
        |e| band of theta, phi, psi for recovery [deg].
    pre_fault_window : float
        Length [s] of the window before the onset whose max |e| sets the relative band.
    relative_band_factor : float
        Relative band = this times that max |e| ...
    relative_band_floor : float
        ... but at least this fraction of the fixed band; also the smallest initial error that
        has an overshoot and a settling time.
    settling_fraction : float
        Settling band as a fraction of the initial offset |e(0)|.
    """

    transient_end: float = 5.0
    position_band_m: float = 0.05
    attitude_band_deg: float = 1.0
    pre_fault_window: float = 5.0
    relative_band_factor: float = 2.0
    relative_band_floor: float = 1e-3
    settling_fraction: float = 0.05

    def band(self, channel: str) -> float:
        """The band of ``channel`` in SI units (m or rad)."""
        if channel in ATTITUDE_CHANNELS:
            return math.radians(self.attitude_band_deg)
        return self.position_band_m


# --------------------------------------------------------------------------------------------
# Signal metrics on plain arrays


def format_metric(value) -> str:
    """How a metric value prints in tables: 4 significant digits, ``-`` for ``None``."""
    if value is None:
        return "-"
    if isinstance(value, float) and (value == 0 or 1e-3 <= abs(value) < 1e4):
        return f"{value:.4g}"
    return f"{value:.3g}"


def window_mask(t: np.ndarray, start: float, end: float = math.inf) -> np.ndarray:
    """Samples with ``start <= t <= end``."""
    return (t >= start) & (t <= end)


def rms(x: np.ndarray) -> float:
    """Root mean square; ``None`` for an empty signal."""
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else None


def integral_abs(t: np.ndarray, x: np.ndarray) -> float:
    """Trapezoidal integral of |x| dt."""
    return float(np.trapezoid(np.abs(x), t)) if x.size > 1 else 0.0


def max_abs(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if x.size else None


def total_variation_rate(t: np.ndarray, x: np.ndarray) -> float:
    """Total variation of ``x`` per unit time: sum |x[k+1] - x[k]| / (t[-1] - t[0])."""
    if x.size < 2 or t[-1] <= t[0]:
        return None
    return float(np.sum(np.abs(np.diff(x))) / (t[-1] - t[0]))


def time_to_stay_within(t: np.ndarray, error: np.ndarray, band: float, start: float) -> float | None:
    """Time after ``start`` until |error| is within ``band`` for the rest of the signal.

    Returns 0 when it never leaves the band after ``start`` and ``None`` when it is outside the band
    at the last sample. The entry instant is the first sample after the last one outside.
    """
    after = t >= start
    times, outside = t[after], np.abs(error[after]) > band
    if times.size == 0:
        return None
    if not outside.any():
        return 0.0
    last_outside = np.flatnonzero(outside)[-1]
    if last_outside == times.size - 1:
        return None
    return float(times[last_outside + 1] - start)


def overshoot(error: np.ndarray, min_initial_error: float) -> float | None:
    """Largest crossing of zero opposite to the initial error's sign; ``None`` if |e(0)| < ``min_initial_error``."""
    if error.size == 0 or abs(error[0]) < min_initial_error:
        return None
    return float(max(0.0, np.max(-np.sign(error[0]) * error)))


# --------------------------------------------------------------------------------------------
# A run's metrics


@dataclass(frozen=True)
class _Windows:
    """The sample windows every channel of a run shares (masks over ``t`` and the times inside them)."""

    evaluation: np.ndarray
    transient: np.ndarray
    quiet: np.ndarray
    te: np.ndarray
    disturbed: np.ndarray | None
    post: np.ndarray | None
    t_post: np.ndarray | None
    before: np.ndarray | None


def _windows(t, fault_onset: float, disturbance_window, settings: "MetricSettings") -> _Windows:
    first_event = min(fault_onset, math.inf if disturbance_window is None else disturbance_window[0])
    evaluation = window_mask(t, settings.transient_end)
    faulted = math.isfinite(fault_onset) and fault_onset <= t[-1]
    post = window_mask(t, fault_onset) if faulted else None
    return _Windows(
        evaluation=evaluation,
        transient=t < settings.transient_end,
        quiet=t < first_event if first_event <= t[-1] else np.ones(t.size, bool),
        te=t[evaluation],
        disturbed=None if disturbance_window is None else window_mask(t, *disturbance_window),
        post=post,
        t_post=None if post is None else t[post],
        before=(t >= fault_onset - settings.pre_fault_window) & (t < fault_onset) if faulted else None,
    )


def channel_metrics(
    result: SimulationResult,
    channel: str,
    *,
    fault_onset: float = math.inf,
    disturbance_window: tuple[float, float] | None = None,
    settings: MetricSettings = MetricSettings(),
    windows: _Windows | None = None,
) -> dict:
    """All of :data:`METRIC_NAMES` for one channel of one run (``None`` where undefined).

    Parameters
    ----------
    result : SimulationResult
        The run.
    channel : str
        One of :data:`~quav_ftc.core.params.CHANNELS`.
    fault_onset : float
        Onset of the actuator fault [s]; ``inf`` (no fault) makes the post-fault metrics ``None``.
    disturbance_window : (float, float) or None
        Start and end of the external disturbance [s]; ``None`` makes ``rmse_disturbed`` ``None``.
    settings : MetricSettings
        Windows and bands.
    windows : optional
        The windows of ``result.t`` for these arguments, as :func:`run_metrics` computes them once for all
        channels (the same masks: the same values).
    """
    if channel not in CHANNELS:
        raise ValueError(f"unknown channel {channel!r} (expected one of {', '.join(CHANNELS)})")
    if result.status != "ok":
        return dict.fromkeys(METRIC_NAMES)
    t = result.t
    error = result.channel_error(channel)
    index = CHANNELS.index(channel)
    control = result.control[:, CONTROL_NAMES.index(f"U_{channel}")]
    band = settings.band(channel)

    w = _windows(t, fault_onset, disturbance_window, settings) if windows is None else windows
    evaluation, transient, quiet = w.evaluation, w.transient, w.quiet
    te, ee, ue = w.te, error[evaluation], control[evaluation]
    metrics = {
        "rmse": rms(ee),
        "iae": integral_abs(te, ee),
        "max_abs_error": max_abs(ee),
        "rmse_disturbed": None,
        "max_abs_error_disturbed": None,
        "rmse_post_fault": None,
        "max_abs_error_post_fault": None,
        "recovery_time_s": None,
        "recovery_time_relative_s": None,
        "settling_time_s": None,
        "overshoot": overshoot(error[transient], settings.relative_band_floor * band),
        "control_effort": rms(ue),
        "max_abs_control": max_abs(ue),
        "chattering_index": total_variation_rate(te, ue),
        "chattering_index_post_fault": None,
        "eso_estimation_error": rms(result.eso[evaluation, index, 2] - result.total_disturbance[evaluation, index]),
    }
    if abs(error[0]) >= settings.relative_band_floor * band:
        metrics["settling_time_s"] = time_to_stay_within(
            t[quiet], error[quiet], settings.settling_fraction * abs(error[0]), 0.0
        )
    if w.disturbed is not None:
        disturbed = w.disturbed
        metrics["rmse_disturbed"] = rms(error[disturbed])
        metrics["max_abs_error_disturbed"] = max_abs(error[disturbed])
    if w.post is not None:
        post = w.post
        metrics["rmse_post_fault"] = rms(error[post])
        metrics["max_abs_error_post_fault"] = max_abs(error[post])
        metrics["recovery_time_s"] = time_to_stay_within(t, error, band, fault_onset)
        metrics["chattering_index_post_fault"] = total_variation_rate(w.t_post, control[post])
        before = w.before
        if before.any():
            relative = max(settings.relative_band_factor * max_abs(error[before]), settings.relative_band_floor * band)
            metrics["recovery_time_relative_s"] = time_to_stay_within(t, error, relative, fault_onset)
    return metrics


def run_metrics(result: SimulationResult, scenario=None, settings: MetricSettings = MetricSettings()) -> dict:
    """``{channel: {metric: value}}`` for every channel; windows taken from ``scenario`` when given.

    ``scenario`` is a :class:`~quav_ftc.core.scenario.Scenario` (its fault onset and disturbance
    window); without it the post-fault and disturbance-window metrics are ``None``.
    """
    onset = math.inf if scenario is None else scenario.fault_onset
    window = None if scenario is None else (scenario.disturbances.start, scenario.disturbances.end)
    windows = _windows(result.t, onset, window, settings) if result.status == "ok" else None
    return {
        channel: channel_metrics(result, channel, fault_onset=onset, disturbance_window=window, settings=settings,
                                 windows=windows)
        for channel in CHANNELS
    }


def finite_or_none(value):
    """``value`` with every non-finite float, at any depth of dicts and lists, replaced by None.

    JSON has no ``inf`` or ``nan``: a metric that is undefined (``nan``) or unbounded (``inf``, e.g.
    a recovery that never happened) is written to ``metrics.json`` as ``null``, which
    docs/reproduce.md documents as "undefined" (the campaign summary keeps ``inf`` apart as "never"
    on purpose). Every ``metrics.json`` goes through this one conversion.

    Parameters
    ----------
    value : float, dict, list or any JSON value

    Returns
    -------
    The same structure (new dicts and lists), ready for :func:`json.dumps` without ``allow_nan``.
    """
    if isinstance(value, dict):
        return {key: finite_or_none(item) for key, item in value.items()}
    if isinstance(value, list):
        return [finite_or_none(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
