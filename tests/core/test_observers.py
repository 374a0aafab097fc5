"""Linear ESO (eq. 10) and fixed-time ESO (eq. 11)."""

import math

import numpy as np
import pytest

from quav_ftc.core.observers import FixedTimeESO, LinearESO
from quav_ftc.core.params import FixedTimeESOGains, LinearESOGains


@pytest.mark.parametrize("wo", [3.0, 12.0, 40.0])
def test_leso_poles_are_a_triple_pole_at_minus_wo(wo):
    eso = LinearESO(LinearESOGains(wo=wo))
    A, _, _ = eso.continuous_matrices()
    # characteristic polynomial (s + wo)^3 = s^3 + 3 wo s^2 + 3 wo^2 s + wo^3
    assert np.allclose(np.poly(A), [1.0, 3 * wo, 3 * wo**2, wo**3], rtol=1e-12)
    assert np.allclose(np.linalg.eigvals(A).real, -wo, rtol=1e-3)


def test_discrete_leso_poles_are_one_minus_dt_wo():
    wo, dt = 12.0, 1e-3
    eso = LinearESO(LinearESOGains(wo=wo))
    Ad, _ = eso.discrete_matrices(dt)
    z = 1.0 - dt * wo
    assert np.allclose(np.poly(Ad), [1.0, -3 * z, 3 * z**2, -(z**3)], rtol=1e-12)


def test_discrete_matrices_reproduce_update():
    eso = LinearESO(LinearESOGains(wo=12.0, b0=0.7), substeps=3)
    eso.reset(0.1, -0.2, 0.3)
    z0 = eso.get_state()
    Ad, Bd = eso.discrete_matrices(1e-3)
    eso.update(0.4, 2.0, 1e-3)
    assert np.allclose(eso.get_state(), Ad @ z0 + Bd @ [2.0, 0.4], rtol=1e-13, atol=1e-15)


def test_fixed_time_eso_reduces_to_linear_eso_at_unit_exponents():
    g = FixedTimeESOGains(A=1.0 - 1e-12, B=1.0 + 1e-12, K=0.0)
    ft = FixedTimeESO.__new__(FixedTimeESO)  # bypass the 0 < A < 1 < B check to reach the limit
    ft.gains, ft.substeps, ft._a, ft._b = g, 1, g.exponents_A, g.exponents_B
    d = ft.derivative(0.3, -0.1, 0.05, 0.2, 1.5)
    e = 0.1
    expected = (-0.1 - (g.M1 + g.N1) * e, 0.05 - (g.M2 + g.N2) * e + g.B0 * 1.5, -(g.M3 + g.N3) * e)
    assert np.allclose(d, expected, rtol=1e-9)


def test_fixed_time_eso_derivative_matches_eq11_with_the_printed_plus_k_term():
    g = FixedTimeESOGains()
    eso = FixedTimeESO(g)
    z1, z2, z3, y, u = 0.2, 0.1, -0.3, 0.15, 2.0
    e = z1 - y
    a1, a2, a3 = g.exponents_A
    b1, b2, b3 = g.exponents_B
    p = lambda x, k: math.copysign(abs(x) ** k, x)  # noqa: E731
    expected = (
        z2 - g.M1 * p(e, a1) - g.N1 * p(e, b1),
        z3 - g.M2 * p(e, a2) - g.N2 * p(e, b2) + g.B0 * u,
        -g.M3 * p(e, a3) - g.N3 * p(e, b3) + g.K * math.tanh(e),
    )
    assert np.allclose(eso.derivative(z1, z2, z3, y, u), expected, rtol=1e-14)
    flipped = FixedTimeESO(FixedTimeESOGains(robust_sign=-1.0, tanh_width=0.1))
    assert flipped.derivative(z1, z2, z3, y, u)[2] == pytest.approx(expected[2] - g.K * math.tanh(e) - g.K * math.tanh(e / 0.1))


# Measured worst errors over 3..6 s (Z1, Z2, Z3): FT-ESO (2.4e-5, 2.6e-3, 0.085),
# LESO wo = 12 (5.7e-4, 0.021, 0.25); the bounds are twice those.
@pytest.mark.parametrize(
    "observer, bounds",
    [
        (FixedTimeESO(FixedTimeESOGains(B0=1.0)), (5e-5, 5e-3, 0.17)),
        (LinearESO(LinearESOGains(wo=12.0)), (1.2e-3, 0.042, 0.5)),
    ],
)
def test_eso_estimates_rate_and_total_disturbance_of_a_known_signal(observer, bounds):
    # y = sin t with u = 1 fed at gain 1: y'' = -sin t = Z3 + u, so Z3 must approach -sin t - 1.
    dt = 1e-3
    observer.reset(0.0, 1.0, 0.0)
    errors = []
    for k in range(6000):
        t = k * dt
        observer.update(math.sin(t), 1.0, dt)
        if t > 3.0:
            tn = t + dt
            z1, z2, z3 = observer.estimate
            errors.append((z1 - math.sin(tn), z2 - math.cos(tn), z3 - (-math.sin(tn) - 1.0)))
    worst = np.abs(np.array(errors)).max(axis=0)
    assert np.all(worst < bounds)


def test_state_roundtrip_and_bad_gains():
    eso = FixedTimeESO()
    eso.reset(1.0, 2.0, 3.0)
    eso.update(1.1, 0.5, 1e-3)
    saved = eso.get_state()
    other = FixedTimeESO()
    other.set_state(saved)
    assert other.update(0.9, 0.1, 1e-3) == eso.update(0.9, 0.1, 1e-3)
    with pytest.raises(ValueError, match="A < 1 < B"):
        FixedTimeESO(FixedTimeESOGains(A=1.1))
    with pytest.raises(ValueError, match="wo"):
        LinearESO(LinearESOGains(wo=0.0))
    with pytest.raises(ValueError, match="substeps"):
        LinearESO(substeps=0)
