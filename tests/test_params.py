"""Table 1 parameters and the exponent relations of eq. (11) and (15)."""

import pytest

from quav_ftc.core.params import FixedTimeESOGains, FixedTimeFeedbackGains, PlantParameters


def test_table1_plant_values():
    p = PlantParameters()
    assert (p.J1, p.J2, p.J3, p.KF, p.M, p.G) == (0.0552, 0.0552, 0.11, 0.012, 2.0, 9.8)


def test_eso_exponent_relations():
    g = FixedTimeESOGains()
    assert g.exponents_A == pytest.approx((0.9, 0.8, 0.7))
    assert g.exponents_B == pytest.approx((1.2, 1.4, 1.6))


def test_feedback_exponent_relations():
    g = FixedTimeFeedbackGains()
    assert g.h1 == pytest.approx(0.8 / 1.2)
    assert g.h2 == pytest.approx(0.8)
    assert g.h1p == pytest.approx(1.6 / 1.2)
    assert g.h2p == pytest.approx(1.6 / 1.4)
