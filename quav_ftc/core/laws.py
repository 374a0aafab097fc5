"""Single-channel control laws: the fixed-time continuous feedback of eq. (15) (explicit and
implicit discretisation), the ADRC law of eq. (10), Han's fhan and tracking differentiator.
"""

from __future__ import annotations

import math

from quav_ftc.core.params import FixedTimeFeedbackGains
from quav_ftc.core.vocabulary import FEEDBACK_DISCRETISATIONS

#: Absolute tolerance on the implicit solution xi2+ [units of xi2]: 1e-14 keeps U exact to
#: 1e-11 at 1 ms and stops bisecting rounding noise once a channel has converged.
_V_ABS_TOL = 1e-14


def _feedback_terms(g: FixedTimeFeedbackGains):
    """The gains of eq. (15) and the products its slopes use, in the order of :func:`_phi_and_slopes`.

    ``l1 h1`` etc. are formed here once; the slope formulas multiply left to right, so the
    precomputed product is the one they would form first.
    """
    return (g.l1, g.l1p, g.l1pp, g.h1, g.l2, g.l2p, g.l2pp, g.h2, g.h2p,
            g.l1 * g.h1, g.l1pp * g.h1p, g.l2 * g.h2, g.l2pp * g.h2p)


def _phi_and_slopes(a, b, k):
    """``Phi(a, b)`` = the bracket sum of eq. (15) (so U = -Phi) and its partial derivatives."""
    l1, l1p, l1pp, h1, l2, l2p, l2pp, h2, h2p, l1h1, l1pph1p, l2h2, l2pph2p = k
    aa, ab = abs(a), abs(b)
    if aa > 0.0:
        # h1 + h1' = 2 for every eta (eq. 15), so |a|^h1' = a^2 / |a|^h1: one power fewer.
        pa = aa**h1
        ppa = aa / pa * aa
        phi_a = math.copysign(l1 * pa + l1pp * ppa, a) + l1p * a
        slope_a = l1h1 * pa / aa + l1p + l1pph1p * ppa / aa
    else:
        phi_a, slope_a = 0.0, math.inf
    if ab > 0.0:
        pb, ppb = ab**h2, ab**h2p
        phi_b = math.copysign(l2 * pb + l2pp * ppb, b) + l2p * b
        slope_b = l2h2 * pb / ab + l2p + l2pph2p * ppb / ab
    else:
        phi_b, slope_b = 0.0, math.inf
    return phi_a + phi_b, slope_a, slope_b


def fixed_time_feedback(xi1: float, xi2: float, gains: FixedTimeFeedbackGains = FixedTimeFeedbackGains()) -> float:
    """Eq. (15) evaluated at ``(xi1, xi2)`` (tracking error and its rate).

    ``U = -(l1 [[xi1]]^h1 + l1' xi1 + l1'' [[xi1]]^h1') - (l2 [[xi2]]^h2 + l2' xi2 + l2'' [[xi2]]^h2')``.
    """
    return -_phi_and_slopes(float(xi1), float(xi2), _feedback_terms(gains))[0]


def implicit_fixed_time_feedback(
    xi1: float, xi2: float, dt: float, gains: FixedTimeFeedbackGains = FixedTimeFeedbackGains(), *, terms=None,
    guess: float | None = None,
) -> tuple[float, int]:
    """Implicit (backward-Euler) discretisation of the closed loop ``xi1' = xi2, xi2' = U(xi1, xi2)``.

    Returns the constant input ``U`` for the coming sample such that
    ``xi2+ = xi2 + dt U`` and ``xi1+ = xi1 + dt xi2+`` satisfy ``U = eq.(15)(xi1+, xi2+)``:
    the law evaluated at the end of the sample instead of its start (Acary & Brogliato 2010,
    Polyakov, Efimov & Brogliato 2019). With ``v = xi2+`` this is the scalar equation
    ``g(v) = v - xi2 + dt Phi(xi1 + dt v, v) = 0``; ``g`` is strictly increasing (every term of
    ``Phi`` is odd and increasing), so the root is unique. It lies between ``xi2`` and the explicit
    step ``xi2 - dt Phi(xi1 + dt xi2, xi2)``, which bracket it; a safeguarded Newton iteration
    (bisection whenever Newton leaves the bracket) finds it to about 1e-15 relative.

    Parameters
    ----------
    xi1, xi2 : float
        Tracking error and its rate at the start of the sample.
    dt : float
        Sample time (> 0).
    gains : FixedTimeFeedbackGains
        Gains of eq. (15).
    terms : tuple, optional
        Pre-extracted gains (speed path used by the controllers).
    guess : float, optional
        A guess of ``U`` (the previous sample's value): up to three plain Newton steps from it are
        tried first and accepted once a step is below 1e-9 of the scale of ``xi2+`` (Newton converges
        quadratically there, so the value is then exact to rounding); otherwise the
        bracketed iteration runs from scratch. The result is deterministic for given arguments.

    Returns
    -------
    U : float
        The input to hold over the sample.
    iterations : int
        Newton/bisection iterations used.
    """
    k = terms if terms is not None else _feedback_terms(gains)
    xi1, xi2 = float(xi1), float(xi2)
    if not dt > 0.0:
        raise ValueError(f"implicit feedback needs dt > 0, got {dt!r}")
    start = None
    if guess is not None:
        # The warm start converges in about two steps on almost every sample (six solves per cc2
        # sample), so here _phi_and_slopes is written out with the same arithmetic: the call and
        # its tuples were about a tenth of the solve's cost (1.22 us before, 1.08 us now). An
        # exactly zero argument (infinite slope)
        # leaves for the bracketed iteration below, as the generic form does.
        l1, l1p, l1pp, h1, l2, l2p, l2pp, h2, h2p, l1h1, l1pph1p, l2h2, l2pph2p = k
        copysign = math.copysign
        v = xi2 + dt * guess
        for iterations in range(1, 4):
            a = xi1 + dt * v
            aa, ab = abs(a), abs(v)
            if aa == 0.0 or ab == 0.0:
                break
            pa = aa**h1
            ppa = aa / pa * aa
            pb, ppb = ab**h2, ab**h2p
            phi = (copysign(l1 * pa + l1pp * ppa, a) + l1p * a) + (copysign(l2 * pb + l2pp * ppb, v) + l2p * v)
            slope = 1.0 + dt * (dt * (l1h1 * pa / aa + l1p + l1pph1p * ppa / aa)
                                + (l2h2 * pb / ab + l2p + l2pph2p * ppb / ab))
            if slope == math.inf:
                break
            step = (v - xi2 + dt * phi) / slope
            v -= step
            if abs(step) <= 1e-9 * (abs(v) + abs(xi2)) + _V_ABS_TOL:
                return (v - xi2) / dt, iterations
        start = v
    g0 = dt * _phi_and_slopes(xi1 + dt * xi2, xi2, k)[0]
    if g0 == 0.0:
        return 0.0, 0
    explicit = xi2 - g0
    # g(xi2) = g0 and g(explicit) has the opposite sign: [lo, hi] brackets the root.
    lo, hi = (explicit, xi2) if g0 > 0.0 else (xi2, explicit)
    # Continue from where the plain Newton steps got to when that lies inside the bracket.
    v = start if start is not None and lo < start < hi else explicit
    iterations = 0
    for iterations in range(1, 200):
        phi, sa, sb = _phi_and_slopes(xi1 + dt * v, v, k)
        gv = v - xi2 + dt * phi
        if gv > 0.0:
            hi = v
        elif gv < 0.0:
            lo = v
        else:
            break
        slope = 1.0 + dt * (dt * sa + sb)
        if slope == math.inf:
            # v or xi1 + dt v is exactly 0, where the slope is infinite: no Newton information.
            candidate = 0.5 * (lo + hi)
        else:
            step = gv / slope
            if abs(step) <= 1e-15 * abs(v):
                break
            candidate = v - step
            if not lo < candidate < hi:
                candidate = 0.5 * (lo + hi)
        if hi - lo <= 4e-16 * (abs(lo) + abs(hi)) + _V_ABS_TOL:
            v = candidate
            break
        v = candidate
    return (v - xi2) / dt, iterations


class FixedTimeFeedback:
    """Eq. (15) as a sampled law: ``control(xi1, xi2, dt)`` returns the input held over the sample.

    Parameters
    ----------
    gains : FixedTimeFeedbackGains
        Gains of eq. (15).
    discretisation : {"explicit", "implicit"}
        ``explicit``: the law sampled at the start of the interval (as printed; chatters with
        large ``l2`` at 1 ms). ``implicit``: see :func:`implicit_fixed_time_feedback`.
    """

    def __init__(self, gains: FixedTimeFeedbackGains = FixedTimeFeedbackGains(), discretisation: str = "implicit"):
        if discretisation not in FEEDBACK_DISCRETISATIONS:
            raise ValueError(f"discretisation must be one of {FEEDBACK_DISCRETISATIONS}, got {discretisation!r}")
        if not 0.0 < gains.eta < 1.0:
            raise ValueError(f"eq. (15) needs 0 < eta < 1, got eta={gains.eta}")
        for name in ("l1", "l1p", "l1pp", "l2", "l2p", "l2pp"):
            if not getattr(gains, name) > 0.0:
                raise ValueError(f"eq. (15) gain {name} must be > 0, got {getattr(gains, name)}")
        self.gains = gains
        self.discretisation = discretisation
        self._implicit = discretisation == "implicit"
        self._terms = _feedback_terms(gains)
        self.last_iterations = 0
        #: The previous sample's output: the implicit solver's starting guess (part of the state).
        self.last_u = 0.0

    def control(self, xi1: float, xi2: float, dt: float) -> float:
        """The input to hold over the coming sample of length ``dt``."""
        if self._implicit:
            u, self.last_iterations = implicit_fixed_time_feedback(xi1, xi2, dt, terms=self._terms, guess=self.last_u)
        else:
            u = -_phi_and_slopes(xi1, xi2, self._terms)[0]
        self.last_u = u
        return u


def _sgn(x: float) -> float:
    return (x > 0.0) - (x < 0.0)


def fhan(x1: float, x2: float, r: float, h: float) -> float:
    """Han's time-optimal synthesis function fhan (Han, IEEE TIE 56(3) 2009).

    ``d = r h^2; a0 = h x2; y = x1 + a0; a1 = sqrt(d (d + 8|y|)); a2 = a0 + sgn(y)(a1 - d)/2;
    a = (a0 + y) fsg(y, d) + a2 (1 - fsg(y, d)); fhan = -r (a/d) fsg(a, d) - r sgn(a)(1 - fsg(a, d))``
    with ``fsg(x, d) = (sgn(x + d) - sgn(x - d)) / 2``.
    """
    if not (r > 0.0 and h > 0.0):
        raise ValueError(f"fhan needs r > 0 and h > 0, got r={r!r}, h={h!r}")
    # fsg(x, d) is 1 inside (-d, d), 0 outside [-d, d] and 1/2 on the boundary (or for a NaN), so
    # the formula is evaluated branch by branch: it runs up to eight times per controller sample
    # and the sgn/fsg calls were most of its cost (0.78 us per call before, 0.20-0.33 us now).
    # Each branch is the formula's arithmetic with fsg substituted, equal to it except possibly
    # for the sign of a zero.
    d = r * h * h
    a0 = h * x2
    y = x1 + a0
    if -d < y < d:
        a = a0 + y
    else:
        a2 = a0 + _sgn(y) * (math.sqrt(d * (d + 8.0 * abs(y))) - d) / 2.0
        a = a2 if (y > d or y < -d) else (a0 + y) * 0.5 + a2 * 0.5
    if -d < a < d:
        return -r * (a / d)
    if a > d:
        return -r
    if a < -d:
        return r
    return -r * (a / d) * 0.5 - r * _sgn(a) * 0.5


class TrackingDifferentiator:
    """Han's discrete tracking differentiator: ``v1 += dt v2; v2 += dt fhan(v1 - v, v2, R, h0)``.

    ``v1`` tracks the input ``v``, ``v2`` is its derivative and the last fhan value its second
    derivative (bounded by ``R``).

    Parameters
    ----------
    R : float
        Speed factor (acceleration bound).
    h0 : float
        Filter factor of fhan (>= the step for noise filtering).
    """

    def __init__(self, R: float, h0: float):
        if not (R > 0.0 and h0 > 0.0):
            raise ValueError(f"tracking differentiator needs R > 0 and h0 > 0, got R={R!r}, h0={h0!r}")
        self.R, self.h0 = float(R), float(h0)
        self.v1 = self.v2 = self.a = 0.0

    def reset(self, v1: float, v2: float = 0.0) -> None:
        self.v1, self.v2, self.a = float(v1), float(v2), 0.0

    def update(self, v: float, dt: float):
        """One step of length ``dt`` towards the input ``v``; returns ``(v1, v2, v2')``."""
        a = fhan(self.v1 - v, self.v2, self.R, self.h0)
        self.v1 += dt * self.v2
        self.v2 += dt * a
        self.a = a
        return self.v1, self.v2, a

    def get_state(self):
        return [self.v1, self.v2, self.a]

    def set_state(self, state) -> None:
        self.v1, self.v2, self.a = (float(s) for s in state)


def adrc_law(v1: float, v2: float, z1: float, z2: float, z3: float, K1: float, K2: float, b0: float,
             feedforward: float = 0.0) -> float:
    """ADRC law of eq. (10): ``u = (K1 (v1 - Z1) + K2 (v2 - Z2) + feedforward - Z3) / b0``.

    This is the law the ``adrc`` and ``cc1`` controllers apply on every channel, before the
    channel's input bound (:class:`~quav_ftc.core.controllers.Controller`).

    Parameters
    ----------
    v1, v2 : float
        Reference and its rate (the tracking differentiator's outputs). The paper prints
        ``K1 (v1 - Z1) - K2 Z2 - Z3``: that is ``v2 = 0`` (``Preset.adrc_rate_reference = "none"``).
    z1, z2, z3 : float
        ESO estimates of the output, its rate and the total disturbance.
    K1, K2 : float
        Feedback gains.
    b0 : float
        Input gain the law divides by. The controllers pass the linear ESO's b0 (adrc) and 1 for the
        law-gain closure (cc1), whose law output is already an acceleration (``presets.CLOSURES``).
    feedforward : float, optional
        Reference acceleration added before Z3 is subtracted, as in the controllers' closure
        ``U0 + r'' - Z3``; eq. (10) and the controllers use 0.

    Returns
    -------
    u : float
    """
    # (U0 + feedforward) - Z3 is the order the pinned regression results were computed in; with
    # feedforward = 0 other orders differ from it only in the sign of a zero result.
    return (K1 * (v1 - z1) + K2 * (v2 - z2) + feedforward - z3) / b0
