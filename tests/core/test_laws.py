"""Eq. (15) (explicit and implicit), Han's fhan and tracking differentiator, the ADRC law."""

import math

import numpy as np
import pytest

from quav_ftc.core.laws import (
    FixedTimeFeedback,
    TrackingDifferentiator,
    adrc_law,
    fhan,
    fixed_time_feedback,
    implicit_fixed_time_feedback,
)
from quav_ftc.core.params import FixedTimeFeedbackGains
from quav_ftc.core.power import power

G = FixedTimeFeedbackGains()


def _sgn(x):
    return float(np.sign(x))


def fhan_older_form(x1, x2, r, h):
    """Han's fhan in its older, independently written form (d = r h, d0 = h d)."""
    d = r * h
    d0 = h * d
    y = x1 + h * x2
    a0 = math.sqrt(d * d + 8 * r * abs(y))
    a = x2 + (a0 - d) / 2 * _sgn(y) if abs(y) > d0 else x2 + y / h
    return -r * _sgn(a) if abs(a) > d else -r * a / d


def test_eq15_matches_its_formula_at_a_point():
    x1, x2 = -0.2, 0.05
    expected = -(G.l1 * power(x1, G.h1) + G.l1p * x1 + G.l1pp * power(x1, G.h1p)) - (
        G.l2 * power(x2, G.h2) + G.l2p * x2 + G.l2pp * power(x2, G.h2p)
    )
    assert fixed_time_feedback(x1, x2, G) == pytest.approx(expected, rel=1e-14)
    assert fixed_time_feedback(0.0, 0.0, G) == 0.0
    assert fixed_time_feedback(-x1, -x2, G) == -fixed_time_feedback(x1, x2, G)


def test_implicit_feedback_satisfies_the_law_at_the_end_of_the_sample():
    rng = np.random.default_rng(1)
    dt = 1e-3
    for _ in range(500):
        x1 = rng.normal() * 10 ** rng.uniform(-8, 0)
        x2 = rng.normal() * 10 ** rng.uniform(-8, 0)
        u, _ = implicit_fixed_time_feedback(x1, x2, dt, G)
        v = x2 + dt * u
        assert u == pytest.approx(fixed_time_feedback(x1 + dt * v, v, G), rel=1e-9, abs=1e-9)


def test_implicit_tends_to_explicit_as_dt_shrinks():
    x1, x2 = 0.3, -0.2
    explicit = fixed_time_feedback(x1, x2, G)
    gaps = [abs(implicit_fixed_time_feedback(x1, x2, dt, G)[0] - explicit) for dt in (1e-5, 1e-6, 1e-7)]
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[2] / abs(explicit) < 1e-3


def _sampled_double_integrator(discretisation, dt=1e-3, steps=3000, gains=G):
    """xi'' = U with U held over each sample (exact ZOH propagation)."""
    law = FixedTimeFeedback(gains, discretisation)
    x1, x2 = 0.5, 0.0
    us = []
    for _ in range(steps):
        u = law.control(x1, x2, dt)
        x1, x2 = x1 + dt * x2 + 0.5 * dt * dt * u, x2 + dt * u
        us.append(u)
    return x1, x2, np.array(us)


def _period_two_amplitude(dt=1e-3, g=G):
    """x2 amplitude A of the explicit period-2 cycle x2 -> -x2: 2 A = dt (l2 A^h2 + l2' A + l2'' A^h2').

    Keeping only the l2 term gives (dt l2 / 2)^(1 / (1 - h2)) = 1.25^5 ~ 3.05 at 1 ms.
    """
    lo, hi = 1e-9, 1e3
    for _ in range(200):
        a = 0.5 * (lo + hi)
        if dt * (g.l2 * a**g.h2 + g.l2p * a + g.l2pp * a**g.h2p) > 2 * a:
            lo = a
        else:
            hi = a
    return a


def test_explicit_sampling_chatters_and_implicit_does_not():
    _, _, u_exp = _sampled_double_integrator("explicit")
    x1, x2, u_imp = _sampled_double_integrator("implicit")
    tail_exp, tail_imp = u_exp[-500:], u_imp[-500:]
    assert np.abs(tail_exp).max() > 5e3
    assert np.all(np.sign(tail_exp[1:]) != np.sign(tail_exp[:-1]))  # period-2 sign flipping
    cycle_x2 = np.abs(tail_exp).mean() * 1e-3 / 2  # |U| = 2 A / dt
    assert cycle_x2 == pytest.approx(_period_two_amplitude(), rel=0.02)
    assert _period_two_amplitude() > 1.25**5  # the other x2 terms enlarge the leading-term estimate
    # implicit: no sign flipping, a smooth decay (measured |U| < 2e-3 over the last 0.5 s, |x1| ~ 1e-5)
    assert np.all(np.sign(tail_imp) == np.sign(tail_imp[-1]))
    assert np.abs(tail_imp).max() < 1e-2 and abs(x1) < 1e-4 and abs(x2) < 1e-3


def test_feedback_rejects_bad_gains_and_discretisation():
    with pytest.raises(ValueError, match="discretisation"):
        FixedTimeFeedback(G, "trapezoidal")
    with pytest.raises(ValueError, match="eta"):
        FixedTimeFeedback(FixedTimeFeedbackGains(eta=1.2))
    with pytest.raises(ValueError, match="l2p"):
        FixedTimeFeedback(FixedTimeFeedbackGains(l2p=0.0))
    with pytest.raises(ValueError, match="dt"):
        implicit_fixed_time_feedback(0.1, 0.1, 0.0, G)


def test_fhan_linear_and_saturated_branches_in_closed_form():
    r, h = 10.0, 0.01
    d = r * h * h
    # |y| <= d and |a| <= d: fhan = -(x1 + 2 h x2) / h^2
    x1, x2 = 2e-4, 1e-3
    assert abs(x1 + h * x2) <= d and abs(x1 + 2 * h * x2) <= d
    assert fhan(x1, x2, r, h) == pytest.approx(-(x1 + 2 * h * x2) / h**2, rel=1e-12)
    # far away: fhan = -r sgn(x1 + ...)
    assert fhan(5.0, 0.0, r, h) == -r and fhan(-5.0, 0.0, r, h) == r


def test_fhan_matches_the_older_form_in_every_branch():
    rng = np.random.default_rng(2)
    r, h = 50.0, 0.01
    d = r * h * h
    branches = set()
    for _ in range(4000):
        x1 = rng.normal() * 10 ** rng.uniform(-6, 0)
        x2 = rng.normal() * 10 ** rng.uniform(-4, 1)
        y = x1 + h * x2
        a0 = h * x2
        if abs(y) <= d:
            a = a0 + y
        else:
            a = a0 + np.sign(y) * (math.sqrt(d * (d + 8 * abs(y))) - d) / 2
        branches.add((abs(y) <= d, abs(a) <= d, np.sign(y) > 0))
        assert fhan(x1, x2, r, h) == pytest.approx(fhan_older_form(x1, x2, r, h), rel=1e-9, abs=1e-9)
    assert len(branches) == 8  # both y-branches x both a-branches x both signs of y were exercised


def fhan_with_fsg(x1, x2, r, h):
    """fhan exactly as printed in the docstring, through sgn and fsg (the branch-free form)."""
    sgn = lambda x: float((x > 0.0) - (x < 0.0))  # noqa: E731
    fsg = lambda x, d: 0.5 * (sgn(x + d) - sgn(x - d))  # noqa: E731
    d = r * h * h
    a0 = h * x2
    y = x1 + a0
    a1 = math.sqrt(d * (d + 8.0 * abs(y)))
    a2 = a0 + sgn(y) * (a1 - d) / 2.0
    a = (a0 + y) * fsg(y, d) + a2 * (1.0 - fsg(y, d))
    return -r * (a / d) * fsg(a, d) - r * sgn(a) * (1.0 - fsg(a, d))


def test_fhan_branches_equal_the_fsg_form_bit_for_bit_including_the_boundaries():
    rng = np.random.default_rng(3)
    r, h = 50.0, 0.01
    points = [(rng.normal() * 10 ** rng.uniform(-6, 0), rng.normal() * 10 ** rng.uniform(-4, 1)) for _ in range(4000)]
    # fsg = 1/2: y = +-d exactly (x2 = 0, x1 = +-d) and a = +-d exactly (r = 4, h = 0.5: d = 1,
    # x1 = 0, x2 = +-1 gives y = +-0.5 and a = +-1), where neither branch form applies.
    boundaries = [(r * h * h, 0.0, r, h), (-r * h * h, 0.0, r, h), (0.0, 1.0, 4.0, 0.5), (0.0, -1.0, 4.0, 0.5)]
    for x1, x2, rr, hh in [(x1, x2, r, h) for x1, x2 in points] + boundaries:
        assert fhan(x1, x2, rr, hh) == fhan_with_fsg(x1, x2, rr, hh)
    assert fhan(0.0, 1.0, 4.0, 0.5) == -4.0  # a = d: -r (a/d) / 2 - r / 2 = -r, continuous with both sides
    assert fhan(0.0, 0.0, r, h) == 0.0


def test_fhan_bad_parameters():
    with pytest.raises(ValueError):
        fhan(0.0, 0.0, -1.0, 0.01)


def test_tracking_differentiator_reaches_a_step_and_differentiates_a_ramp():
    td = TrackingDifferentiator(R=20.0, h0=0.01)
    td.reset(0.0)
    dt = 1e-3
    for _ in range(2000):
        v1, v2, _ = td.update(1.0, dt)
    # time-optimal bound for a 1 m move at 20 m/s^2 is 2 sqrt(1/20) = 0.45 s; after 2 s it has settled
    assert v1 == pytest.approx(1.0, abs=1e-6) and abs(v2) < 1e-4
    td.reset(0.0)
    for k in range(3000):
        v1, v2, _ = td.update(0.3 * k * dt, dt)
    assert v2 == pytest.approx(0.3, rel=1e-3)


def test_adrc_law_formula():
    assert adrc_law(1.0, 0.5, 0.8, 0.1, 0.2, 16.0, 8.0, 2.0) == pytest.approx((16 * 0.2 + 8 * 0.4 - 0.2) / 2)
    assert adrc_law(1.0, 0.5, 0.8, 0.1, 0.2, 16.0, 8.0, 2.0, 0.7) == pytest.approx((16 * 0.2 + 8 * 0.4 + 0.7 - 0.2) / 2)
    # the printed eq. (10), K1 (v1 - Z1) - K2 Z2 - Z3, is the rate reference v2 = 0
    assert adrc_law(1.0, 0.0, 0.8, 0.1, 0.2, 16.0, 8.0, 1.0) == pytest.approx(16 * 0.2 - 8 * 0.1 - 0.2)


def test_adrc_law_sums_in_the_closures_order_bit_for_bit():
    # ((U0 + feedforward) - Z3) / b0, the order the controllers' results are pinned in; b0 = 1
    # (law-gain closure) leaves the sum exactly as it is
    rng = np.random.default_rng(9)
    for _ in range(1000):
        v1, v2, z1, z2, z3, ff = rng.normal(size=6)
        K1, K2, b0 = rng.uniform(0.1, 20.0, size=3)
        u0 = K1 * (v1 - z1) + K2 * (v2 - z2)
        assert adrc_law(v1, v2, z1, z2, z3, K1, K2, b0, ff) == (u0 + ff - z3) / b0
        assert adrc_law(v1, v2, z1, z2, z3, K1, K2, 1.0) == u0 + 0.0 - z3
    # the zero feedforward is added before Z3 is subtracted, so a -0.0 law term sums to +0.0
    assert math.copysign(1.0, adrc_law(-0.0, -0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0)) == 1.0


def test_warm_started_solve_agrees_with_the_cold_bracketed_solve():
    # measured worst relative difference 1.1e-15 (scale |U| + |xi2|/dt) over these 5000 inputs
    rng = np.random.default_rng(5)
    dt = 1e-3
    worst = 0.0
    for _ in range(5000):
        x1 = rng.normal() * 10 ** rng.uniform(-8, 0)
        x2 = rng.normal() * 10 ** rng.uniform(-8, 0)
        cold, _ = implicit_fixed_time_feedback(x1, x2, dt, G)
        warm, _ = implicit_fixed_time_feedback(x1, x2, dt, G, guess=cold * (1 + 0.05 * rng.normal()))
        worst = max(worst, abs(warm - cold) / (abs(cold) + abs(x2) / dt))
    assert worst < 1e-12
