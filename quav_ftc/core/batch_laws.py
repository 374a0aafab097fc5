"""The control laws of :mod:`quav_ftc.core.laws` as compiled per-element kernels: eq. (15) explicit and
implicit, fhan and Han's tracking differentiator, for the batched controller (:mod:`.batch_controllers`).

A separate implementation by necessity: the scalar laws are float Python called through objects, which a
compiled loop over many runs cannot call; and they stay plain Python because the FMU slaves run them (a
standalone FMU carries only what its slave imports, and numba with LLVM would add a compiler to every FMU). Each function here is its scalar namesake statement by
statement, in the same arithmetic order and with the same branches (the implicit solver's three warm
Newton steps, its bracketed Newton/bisection iteration and its three ways to stop), so an element equals
the scalar value bit for bit (:mod:`quav_ftc.core.jit`; pinned in tests/core/test_batch.py). The gains of
eq. (15) come as a 13-element array in the order of :func:`quav_ftc.core.laws._feedback_terms`, which
forms them.

Where the scalar laws raise (an overflowing power, a division by zero) these return a non-finite value:
the batched simulator then redoes that run's sample with the scalar controller, whose exception is the
run's reported failure.
"""

from __future__ import annotations

import math

from quav_ftc.core.jit import kernel
from quav_ftc.core.laws import _V_ABS_TOL

#: Plain Newton steps from the warm start before the bracketed solve (the scalar solver's three).
WARM_NEWTON_STEPS = 3
#: The scalar bracketed loop's ``range(1, 200)``.
BRACKETED_STEPS = 200


@kernel(inline=True)
def phi_and_slopes(a, b, k):
    """:func:`quav_ftc.core.laws._phi_and_slopes`: ``Phi(a, b)`` and its partial derivatives."""
    aa, ab = abs(a), abs(b)
    if aa > 0.0:
        pa = aa ** k[3]
        ppa = aa / pa * aa
        phi_a = math.copysign(k[0] * pa + k[2] * ppa, a) + k[1] * a
        slope_a = k[9] * pa / aa + k[1] + k[10] * ppa / aa
    else:
        phi_a, slope_a = 0.0, math.inf
    if ab > 0.0:
        pb, ppb = ab ** k[7], ab ** k[8]
        phi_b = math.copysign(k[4] * pb + k[6] * ppb, b) + k[5] * b
        slope_b = k[11] * pb / ab + k[5] + k[12] * ppb / ab
    else:
        phi_b, slope_b = 0.0, math.inf
    return phi_a + phi_b, slope_a, slope_b


@kernel(inline=True)
def explicit_feedback(xi1, xi2, k):
    """Eq. (15) sampled at the start of the interval (:class:`~quav_ftc.core.laws.FixedTimeFeedback`, explicit)."""
    return -phi_and_slopes(xi1, xi2, k)[0]


@kernel
def implicit_feedback(xi1, xi2, dt, k, guess):
    """:func:`quav_ftc.core.laws.implicit_fixed_time_feedback` with a warm start ``guess``: the input ``U``."""
    l1, l1p, l1pp, h1, l2, l2p, l2pp, h2, h2p = k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], k[8]
    l1h1, l1pph1p, l2h2, l2pph2p = k[9], k[10], k[11], k[12]
    v = xi2 + dt * guess
    for _ in range(WARM_NEWTON_STEPS):
        a = xi1 + dt * v
        aa, ab = abs(a), abs(v)
        if aa == 0.0 or ab == 0.0:
            break
        pa = aa**h1
        ppa = aa / pa * aa
        pb, ppb = ab**h2, ab**h2p
        phi = (math.copysign(l1 * pa + l1pp * ppa, a) + l1p * a) + (math.copysign(l2 * pb + l2pp * ppb, v) + l2p * v)
        slope = 1.0 + dt * (dt * (l1h1 * pa / aa + l1p + l1pph1p * ppa / aa)
                            + (l2h2 * pb / ab + l2p + l2pph2p * ppb / ab))
        if slope == math.inf:
            break
        step = (v - xi2 + dt * phi) / slope
        v -= step
        if abs(step) <= 1e-9 * (abs(v) + abs(xi2)) + _V_ABS_TOL:
            return (v - xi2) / dt
    start = v
    g0 = dt * phi_and_slopes(xi1 + dt * xi2, xi2, k)[0]
    if g0 == 0.0:
        return 0.0
    explicit = xi2 - g0
    if g0 > 0.0:
        lo, hi = explicit, xi2
    else:
        lo, hi = xi2, explicit
    v = start if lo < start < hi else explicit
    for _ in range(1, BRACKETED_STEPS):
        phi, sa, sb = phi_and_slopes(xi1 + dt * v, v, k)
        gv = v - xi2 + dt * phi
        if gv > 0.0:
            hi = v
        elif gv < 0.0:
            lo = v
        else:
            break
        slope = 1.0 + dt * (dt * sa + sb)
        if slope == math.inf:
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
    return (v - xi2) / dt


@kernel(inline=True)
def _sgn(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


@kernel(inline=True)
def fhan(x1, x2, r, h):
    """Han's fhan (:func:`quav_ftc.core.laws.fhan`, its branches in its order)."""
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


@kernel(inline=True)
def tracking_differentiator_update(v1, v2, v, R, h0, dt):
    """One step of Han's TD (:meth:`quav_ftc.core.laws.TrackingDifferentiator.update`): the new ``(v1, v2, v2')``."""
    a = fhan(v1 - v, v2, R, h0)
    return v1 + dt * v2, v2 + dt * a, a
