"""The fixed-time design (ESO of eq. 11 + feedback of eq. 15) seen as a linear ADRC.

Two of the three linearisations live here, both computed from the same Table 1 parameter
objects the core uses (:mod:`quav_ftc.core.params`):

(a) :func:`linear_limit` - set ``A = B = 1`` and ``eta = 1``: every exponent becomes 1
    (``A_i = B_i = 1``; ``h1 = h2 = h1' = h2' = 1``), the ESO gains become ``M_i + N_i`` and the
    feedback gains ``kp = l1 + l1' + l1''``, ``kd = l2 + l2' + l2''``. The ``s K tanh(E1/eps)``
    term enters ``Z3'`` with its slope at 0, ``s K/eps`` (``s = +1`` as printed, ``eps = 1``), so
    ``l3 = M3 + N3 - s K/eps`` (3455.5 instead of 3456 for Table 1).
(b) :func:`equivalent_design` - replace each ``[[e]]^a`` by its describing-function gain at a
    sine amplitude (see :mod:`quav_ftc.analysis.describing`).

The third, ``control.linearize`` of the nonlinear channel, is in :mod:`quav_ftc.analysis.nonlinear`.

``U0`` is eq. (15) on the estimated errors ``x1 = Z1 - r``, ``x2 = Z2`` (set point, so
``r' = r'' = 0``), closed as the core's controllers do (:data:`quav_ftc.core.presets.CLOSURES`):

- ``input_gain``: ``u = (U0 - Z3) / B0``, the ESO fed ``u``: a :class:`LinearADRC` with ``b0 = B0``;
- ``law_gain``: ``u = B0 U0 - Z3``, the ESO fed ``u / B0`` (so its ``B0 u`` term is ``u``): a
  :class:`LinearADRC` with ``b0 = 1`` and feedback gains ``B0 kp``, ``B0 kd``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from quav_ftc.analysis.describing import numerical_describing_function, power_describing_function
from quav_ftc.analysis.ladrc import LinearADRC
from quav_ftc.core.params import FixedTimeESOGains, FixedTimeFeedbackGains
from quav_ftc.core.vocabulary import CLOSURES


def model_gain(eso: FixedTimeESOGains, closure: str) -> float:
    """The ``b0`` of the equivalent :class:`LinearADRC`: ``B0`` (``input_gain``) or 1 (``law_gain``)."""
    if closure not in CLOSURES:
        raise ValueError(f"closure must be one of {CLOSURES}, got {closure!r}")
    return eso.B0 if closure == "input_gain" else 1.0


def _closed(eso: FixedTimeESOGains, closure: str, l1, l2, l3, kp, kd) -> LinearADRC:
    """Gains of eq. (11)/(15) as the :class:`LinearADRC` of ``closure`` (module docstring)."""
    law_scale = 1.0 if closure == "input_gain" else eso.B0
    return LinearADRC(l1=float(l1), l2=float(l2), l3=float(l3), kp=float(law_scale * kp),
                      kd=float(law_scale * kd), b0=model_gain(eso, closure))


def linear_limit(eso: FixedTimeESOGains = FixedTimeESOGains(),
                 law: FixedTimeFeedbackGains = FixedTimeFeedbackGains(),
                 closure: str = "input_gain") -> LinearADRC:
    """Linear limit (a): the design with ``A = B = 1`` and ``eta = 1``.

    The exponents are taken from the parameter objects themselves (``exponents_A``, ``h1``...)
    with ``A``, ``B``, ``eta`` replaced, and checked to be 1, so a change in how
    :mod:`quav_ftc.core.params` derives them cannot go unnoticed.
    """
    eso1 = replace(eso, A=1.0, B=1.0)
    law1 = replace(law, eta=1.0)
    exponents = (*eso1.exponents_A, *eso1.exponents_B, law1.h1, law1.h2, law1.h1p, law1.h2p)
    if not np.allclose(exponents, 1.0):
        raise ValueError(f"exponents at A = B = eta = 1 are not all 1: {exponents}")
    tanh_slope = eso.robust_sign * eso.K / eso.tanh_width
    return _closed(eso, closure, eso.M1 + eso.N1, eso.M2 + eso.N2, eso.M3 + eso.N3 - tanh_slope,
                   law.l1 + law.l1p + law.l1pp, law.l2 + law.l2p + law.l2pp)


def equivalent_observer_gains(eso: FixedTimeESOGains, amplitude) -> np.ndarray:
    """Describing-function gains ``(l1, l2, l3)`` of eq. (11) for ``E1 = X sin(wt)``.

    ``l_i(X) = M_i N_{A_i}(X) + N_i N_{B_i}(X)``, and ``l3`` also carries ``-s K N(X)`` with
    ``N`` the describing function of ``tanh(x/eps)`` (by quadrature).

    Returns
    -------
    ndarray
        Shape ``(3,) + shape(amplitude)``.
    """
    x = np.asarray(amplitude, dtype=float)
    gains = []
    for m, n, a, b in zip((eso.M1, eso.M2, eso.M3), (eso.N1, eso.N2, eso.N3),
                          eso.exponents_A, eso.exponents_B):
        gains.append(m * power_describing_function(a, x) + n * power_describing_function(b, x))
    width = eso.tanh_width
    gains[2] = gains[2] - eso.robust_sign * eso.K * numerical_describing_function(
        lambda e: np.tanh(e / width), x)
    return np.stack(gains)


def equivalent_feedback_gains(law: FixedTimeFeedbackGains, amplitude) -> np.ndarray:
    """Describing-function gains ``(kp, kd)`` of eq. (15) for a position error ``x1 = X sin(wt)``.

    ``kp(X) = l1 N_h1(X) + l1' + l1'' N_h1'(X)``. The rate error's amplitude is taken as
    ``wn X`` with ``wn = sqrt(kp(X))``, the natural frequency of the equivalent loop, so
    ``kd = l2 N_h2(wn X) + l2' + l2'' N_h2'(wn X)``. This tie between the two amplitudes is
    a modelling choice (a sine of frequency ``wn``), stated in docs/analysis.md.

    Returns
    -------
    ndarray
        Shape ``(2,) + shape(amplitude)``.
    """
    x = np.asarray(amplitude, dtype=float)
    kp = law.l1 * power_describing_function(law.h1, x) + law.l1p \
        + law.l1pp * power_describing_function(law.h1p, x)
    rate_amplitude = np.sqrt(kp) * x
    kd = law.l2 * power_describing_function(law.h2, rate_amplitude) + law.l2p \
        + law.l2pp * power_describing_function(law.h2p, rate_amplitude)
    return np.stack([kp, kd])


def equivalent_design(eso: FixedTimeESOGains, law: FixedTimeFeedbackGains,
                      amplitude: float, closure: str = "input_gain") -> LinearADRC:
    """Linearisation (b): the linear ADRC with the describing-function gains at one amplitude.

    The same amplitude ``X`` is used for the ESO's output error ``E1`` and the tracking error
    ``x1`` (see :func:`equivalent_feedback_gains` for ``x2``).

    Parameters
    ----------
    eso, law : FixedTimeESOGains, FixedTimeFeedbackGains
        The fixed-time design.
    amplitude : float
        Sine amplitude ``X > 0``.
    closure : {"input_gain", "law_gain"}
        How ``Z3`` and ``B0`` enter the input (module docstring).
    """
    if not (np.isscalar(amplitude) and amplitude > 0.0):
        raise ValueError(f"amplitude must be a positive scalar, got {amplitude!r}")
    l1, l2, l3 = equivalent_observer_gains(eso, amplitude)
    kp, kd = equivalent_feedback_gains(law, amplitude)
    return _closed(eso, closure, l1, l2, l3, kp, kd)


def matched_ladrc(eso: FixedTimeESOGains, law: FixedTimeFeedbackGains, amplitude: float,
                  closure: str = "input_gain") -> LinearADRC:
    """The fair LADRC counterpart: bandwidth-parameterised, with the equivalent bandwidths at ``amplitude``.

    ``wo`` and ``wc`` come from :meth:`LinearADRC.equivalent_bandwidths` of
    :func:`equivalent_design` (same integrated errors), ``b0`` is the closure's model gain.
    """
    design = equivalent_design(eso, law, amplitude, closure)
    wo, wc = design.equivalent_bandwidths()
    return LinearADRC.from_bandwidths(wo, wc, design.b0)


def _signed_power_slope(exponent: float, value: float) -> float:
    """``d/dx [[x]]^a = a |x|^(a-1)`` (infinite at 0 for ``a < 1``)."""
    if value == 0.0:
        return float(exponent) if exponent == 1.0 else (np.inf if exponent < 1.0 else 0.0)
    return exponent * abs(value) ** (exponent - 1.0)


def tangent_design(eso: FixedTimeESOGains, law: FixedTimeFeedbackGains, *, observer_error: float,
                   tracking_error: float, rate_error: float, closure: str = "input_gain") -> LinearADRC:
    """The exact Jacobian of the fixed-time controller at a point, written as a linear ADRC.

    At ``E1 = Z1 - y``, ``x1 = Z1 - r`` and ``x2 = Z2`` the tangent gains are
    ``l_i = M_i A_i |E1|^(A_i-1) + N_i B_i |E1|^(B_i-1)`` (``l3`` minus the tanh term's slope)
    and ``kp``, ``kd`` the slopes of eq. (15); :func:`quav_ftc.analysis.nonlinear.linearize_controller`
    approaches this as its finite-difference step shrinks. Every error must be non-zero: with
    exponents below 1 the slope at 0 is infinite.
    """
    for name, value in (("observer_error", observer_error), ("tracking_error", tracking_error),
                        ("rate_error", rate_error)):
        if not (np.isfinite(value) and value != 0.0):
            raise ValueError(f"tangent_design needs a finite non-zero {name}, got {value!r} "
                             "(the slope of [[e]]^a with a < 1 is infinite at 0)")
    e = observer_error
    l = [m * _signed_power_slope(a, e) + n * _signed_power_slope(b, e)
         for m, n, a, b in zip((eso.M1, eso.M2, eso.M3), (eso.N1, eso.N2, eso.N3),
                               eso.exponents_A, eso.exponents_B)]
    tanh_slope = eso.robust_sign * eso.K / eso.tanh_width / np.cosh(e / eso.tanh_width) ** 2
    kp = law.l1 * _signed_power_slope(law.h1, tracking_error) + law.l1p \
        + law.l1pp * _signed_power_slope(law.h1p, tracking_error)
    kd = law.l2 * _signed_power_slope(law.h2, rate_error) + law.l2p \
        + law.l2pp * _signed_power_slope(law.h2p, rate_error)
    return _closed(eso, closure, l[0], l[1], l[2] - tanh_slope, kp, kd)
