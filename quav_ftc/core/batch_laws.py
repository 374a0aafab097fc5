"""The control laws of :mod:`quav_ftc.core.laws` over a run axis: eq. (15) explicit and implicit, fhan and
Han's tracking differentiator, on numpy arrays whose every element is one (channel, run) pair.

A separate implementation by necessity: the scalar laws are float Python with branches (``math.copysign``,
``if aa > 0``, an early ``return`` per converged solve) that cannot take arrays. Each formula here is the
scalar one with the branches turned into masks and its arithmetic written in the same order, so that an
element equals the scalar value to rounding (the pinned comparison is tests/core/test_batch.py). The ADRC
law itself is already array-ready and is :func:`quav_ftc.core.laws.adrc_law`, shared.

The implicit eq. (15) keeps the scalar semantics of :func:`~quav_ftc.core.laws.implicit_fixed_time_feedback`
exactly: up to three plain Newton steps from the warm start, each element stopping at its own first
converged step (a per-element convergence mask); the elements that do not converge in three, or meet
an exactly zero argument or an infinite slope, continue in the bracketed Newton/bisection iteration,
vectorised over just those elements with a per-element mask of the ones still iterating, or, when they
are few (:data:`SCALAR_FALLBACK`), solved one by one by the scalar solver itself (the same steps; counted
in :attr:`BatchFixedTimeFeedback.fallbacks`). In the closed loop cc2's theta and phi need it at about one
sample in seven.

All functions expect the caller to silence floating-point warnings (``numpy.errstate(all="ignore")``):
the masks discard the values of the branches not taken, which may be 0/0.
"""

from __future__ import annotations

import numpy as np

from quav_ftc.core.laws import _V_ABS_TOL, implicit_fixed_time_feedback

#: Plain Newton steps from the warm start before the bracketed solve (the scalar solver's three).
WARM_NEWTON_STEPS = 3
#: The scalar bracketed loop's ``range(1, 200)``.
_BRACKETED_STEPS = 200
#: Up to this many unconverged elements go to the scalar solver one by one, more to the vectorised loop.
SCALAR_FALLBACK = 12


def _stack_terms(terms) -> tuple:
    """The 13 gains of :func:`quav_ftc.core.laws._feedback_terms` per element: a tuple of arrays shaped like ``terms``.

    ``terms`` is a nested list (channels x runs) of the scalar 13-tuples.
    """
    table = np.array(terms, dtype=float)  # (channels, runs, 13)
    return tuple(np.ascontiguousarray(table[..., i]) for i in range(table.shape[-1]))


class BatchFixedTimeFeedback:
    """Eq. (15) as a sampled law on arrays (:class:`quav_ftc.core.laws.FixedTimeFeedback` per element).

    Parameters
    ----------
    terms : nested list (channels x runs) of 13-tuples
        Each element's pre-extracted gains (``FixedTimeFeedback._terms`` of the scalar law).
    implicit : bool
        The implicit discretisation (else explicit).
    """

    def __init__(self, terms, implicit: bool):
        self.scalar_terms = terms
        self.k = _stack_terms(terms)
        self.implicit = implicit
        #: Elements solved by the scalar bracketed iteration so far.
        self.fallbacks = 0

    def take(self, index) -> None:
        """Keep the runs ``index`` (a run-axis gather: forks and re-ordering)."""
        index = np.asarray(index)
        self.scalar_terms = [[row[i] for i in index] for row in self.scalar_terms]
        self.k = tuple(np.ascontiguousarray(g[:, index]) for g in self.k)

    def control(self, xi1, xi2, dt: float, guess, active=None):
        """The inputs to hold over the coming sample; ``guess`` is the previous sample's output.

        ``active`` (runs,) bool: runs whose unconverged elements get the scalar fallback (default all);
        the others keep the last plain Newton iterate.
        """
        if not self.implicit:
            return -_phi_and_slopes(xi1, xi2, self.k)[0]
        return self._implicit(xi1, xi2, dt, guess, active)

    def _implicit(self, xi1, xi2, dt, guess, active):
        l1, l1p, l1pp, h1, l2, l2p, l2pp, h2, h2p, l1h1, l1pph1p, l2h2, l2pph2p = self.k
        v = xi2 + dt * guess
        scale = np.abs(xi2)
        pending = None
        converged = np.zeros(v.shape, dtype=bool)
        for _ in range(WARM_NEWTON_STEPS):
            a = xi1 + dt * v
            aa, ab = np.abs(a), np.abs(v)
            pa = aa**h1
            ppa = aa / pa * aa
            pb, ppb = ab**h2, ab**h2p
            phi_v = (np.copysign(l1 * pa + l1pp * ppa, a) + l1p * a) + (np.copysign(l2 * pb + l2pp * ppb, v) + l2p * v)
            slope = 1.0 + dt * (dt * (l1h1 * pa / aa + l1p + l1pph1p * ppa / aa)
                                + (l2h2 * pb / ab + l2p + l2pph2p * ppb / ab))
            # The scalar loop leaves for the bracketed solve at an exactly zero argument (0/0 above: NaN) or
            # an infinite slope.
            usable = np.isfinite(slope)
            if pending is not None:
                usable &= pending
            step = (v - xi2 + dt * phi_v) / slope
            moved = v - step
            v = np.where(usable, moved, v)
            done = usable & (np.abs(step) <= 1e-9 * (np.abs(moved) + scale) + _V_ABS_TOL)
            converged |= done
            pending = usable & ~done
            if not pending.any():
                break
        u = (v - xi2) / dt
        if not converged.all():
            where = ~converged if active is None else ~converged & active
            at = np.nonzero(where)
            if at[0].size <= SCALAR_FALLBACK:
                # A few elements: the scalar solver itself (its warm steps are the ones above, then its
                # bracketed iteration) is far cheaper than the vectorised loop's per-iteration numpy calls.
                self.fallbacks += at[0].size
                for c, j in zip(*at):
                    u[c, j] = implicit_fixed_time_feedback(float(xi1[c, j]), float(xi2[c, j]), dt,
                                                           terms=self.scalar_terms[c][j], guess=float(guess[c, j]))[0]
            else:
                self._fallback(u, at, xi1, xi2, dt, v)
        return u

    def _fallback(self, u, at, xi1, xi2, dt, start) -> None:
        """The scalar solver's bracketed iteration for the elements ``at`` (indices), vectorised (in place into ``u``).

        ``start`` is where the plain Newton steps got to (the scalar ``start``). Each element follows
        the scalar loop exactly: bracket from ``xi2`` and the explicit step, Newton inside it, bisection
        where Newton leaves it or the slope is infinite, the same three ways to stop, at most 199 steps.
        """
        self.fallbacks += at[0].size
        k = tuple(g[at] for g in self.k)
        xi1, xi2, start = xi1[at], xi2[at], start[at]
        g0 = dt * _phi_and_slopes(xi1 + dt * xi2, xi2, k)[0]
        explicit = xi2 - g0
        lo, hi = np.where(g0 > 0.0, explicit, xi2), np.where(g0 > 0.0, xi2, explicit)
        v = np.where((lo < start) & (start < hi), start, explicit)
        running = g0 != 0.0
        for _ in range(1, _BRACKETED_STEPS):
            if not running.any():
                break
            phi_v, sa, sb = _phi_and_slopes(xi1 + dt * v, v, k)
            gv = v - xi2 + dt * phi_v
            hi = np.where(running & (gv > 0.0), v, hi)
            lo = np.where(running & (gv < 0.0), v, lo)
            root = ~((gv > 0.0) | (gv < 0.0))  # exactly zero, or NaN: the scalar loop stops
            slope = 1.0 + dt * (dt * sa + sb)
            newton = slope != np.inf
            step = gv / slope
            settled = newton & (np.abs(step) <= 1e-15 * np.abs(v))
            candidate = v - step
            candidate = np.where(newton & (lo < candidate) & (candidate < hi), candidate, 0.5 * (lo + hi))
            stay = root | settled
            narrow = hi - lo <= 4e-16 * (np.abs(lo) + np.abs(hi)) + _V_ABS_TOL
            v = np.where(running & ~stay, candidate, v)
            running &= ~stay & ~narrow
        u[at] = np.where(g0 != 0.0, (v - xi2) / dt, 0.0)


def _phi_and_slopes(a, b, k):
    """:func:`quav_ftc.core.laws._phi_and_slopes` elementwise: ``Phi(a, b)`` and its partial derivatives
    (infinite at an exactly zero argument)."""
    l1, l1p, l1pp, h1, l2, l2p, l2pp, h2, h2p, l1h1, l1pph1p, l2h2, l2pph2p = k
    aa, ab = np.abs(a), np.abs(b)
    pa = aa**h1
    ppa = aa / pa * aa
    pb, ppb = ab**h2, ab**h2p
    phi_a = np.where(aa > 0.0, np.copysign(l1 * pa + l1pp * ppa, a) + l1p * a, 0.0)
    slope_a = np.where(aa > 0.0, l1h1 * pa / aa + l1p + l1pph1p * ppa / aa, np.inf)
    phi_b = np.where(ab > 0.0, np.copysign(l2 * pb + l2pp * ppb, b) + l2p * b, 0.0)
    slope_b = np.where(ab > 0.0, l2h2 * pb / ab + l2p + l2pph2p * ppb / ab, np.inf)
    return phi_a + phi_b, slope_a, slope_b


def fhan(x1, x2, r, h):
    """Han's fhan elementwise (:func:`quav_ftc.core.laws.fhan`, branch by branch as masks)."""
    d = r * h * h
    a0 = h * x2
    y = x1 + a0
    a2 = a0 + np.sign(y) * (np.sqrt(d * (d + 8.0 * np.abs(y))) - d) / 2.0
    a = np.where((-d < y) & (y < d), a0 + y, np.where((y > d) | (y < -d), a2, (a0 + y) * 0.5 + a2 * 0.5))
    edge = -r * (a / d) * 0.5 - r * np.sign(a) * 0.5
    return np.where((-d < a) & (a < d), -r * (a / d), np.where(a > d, -r, np.where(a < -d, r, edge)))


def tracking_differentiator_update(v1, v2, v, R, h0, dt: float):
    """One step of Han's TD (:meth:`quav_ftc.core.laws.TrackingDifferentiator.update`) elementwise.

    Returns the new ``(v1, v2, v2')`` (new arrays; the inputs are not modified).
    """
    a = fhan(v1 - v, v2, R, h0)
    return v1 + dt * v2, v2 + dt * a, a
