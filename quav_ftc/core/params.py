"""Parameters of the paper's plant and controllers (Table 1; docs/core.md says how its entries are read).

Every gain and exponent is per channel; the defaults are Table 1's values, which the paper
gives identically for all six channels.
"""

from __future__ import annotations

from dataclasses import dataclass, replace


@dataclass(frozen=True)
class PlantParameters:
    """Rigid-body parameters of eq. (1), (5), (7).

    Attributes
    ----------
    J1, J2, J3 : float
        Moments of inertia about the body x, y, z axes [kg m^2].
    KF : float
        Air-resistance (drag) coefficient [N s/m].
    M : float
        Mass [kg].
    G : float
        Gravitational acceleration [m/s^2].
    """

    J1: float = 0.0552
    J2: float = 0.0552
    J3: float = 0.11
    KF: float = 0.012
    M: float = 2.0
    G: float = 9.8


@dataclass(frozen=True)
class FixedTimeESOGains:
    """Gains of the fixed-time ESO of eq. (11) for one channel.

    The exponents follow the paper: A1 = A, A2 = 2A - 1, A3 = 3A - 2 and likewise for B.
    """

    M1: float = 36.0
    M2: float = 432.0
    M3: float = 1728.0
    N1: float = 36.0
    N2: float = 432.0
    N3: float = 1728.0
    A: float = 0.9
    B: float = 1.2
    K: float = 0.5
    B0: float = 0.09
    #: Width eps of the smooth sign substitute: ``K tanh(E1 / eps)`` replaces ``K sgn(E1)``;
    #: the paper's simulations use ``tanh(E1)``, i.e. eps = 1.
    tanh_width: float = 1.0
    #: Sign with which the K term enters Z3' (the paper prints ``+K sgn(E1)``; -1 gives the
    #: usual robustifying form).
    robust_sign: float = 1.0

    def time_scaled(self, c: float) -> "FixedTimeESOGains":
        """Gains of the same observer running ``c`` times slower (``c > 1``) or faster.

        With ``Mi, Ni -> Mi / c^i, Ni / c^i`` and ``K -> K / c^3`` the error dynamics of
        eq. (12) map exactly onto the original ones under ``t -> c t`` (E1 unchanged,
        E2 / c, E3 / c^2); B0 and the exponents are unchanged.
        """
        return replace(
            self, M1=self.M1 / c, M2=self.M2 / c**2, M3=self.M3 / c**3,
            N1=self.N1 / c, N2=self.N2 / c**2, N3=self.N3 / c**3, K=self.K / c**3,
        )

    @property
    def exponents_A(self) -> tuple[float, float, float]:
        return (self.A, 2.0 * self.A - 1.0, 3.0 * self.A - 2.0)

    @property
    def exponents_B(self) -> tuple[float, float, float]:
        return (self.B, 2.0 * self.B - 1.0, 3.0 * self.B - 2.0)


@dataclass(frozen=True)
class FixedTimeFeedbackGains:
    """Gains of the fixed-time continuous feedback of eq. (15) for one channel.

    ``l1p`` and ``l1pp`` stand for the paper's lambda'_1 and lambda''_1 (likewise for 2).
    """

    eta: float = 0.8
    l1: float = 3000.0
    l1p: float = 3000.0
    l1pp: float = 500.0
    l2: float = 2500.0
    l2p: float = 125.0
    l2pp: float = 100.0

    def time_scaled(self, c: float, input_gain: float = 1.0) -> "FixedTimeFeedbackGains":
        """Gains of the same closed loop ``xi'' = g U`` running ``c`` times slower (``c > 1``).

        ``xi~(t) = xi(t / c)`` solves ``xi~'' = g~ U~`` when ``l1, l1', l1'' -> / c^2``,
        ``l2 -> l2 c^(h2 - 2)``, ``l2' -> l2' / c``, ``l2'' -> l2'' c^(h2' - 2)``; ``input_gain``
        is the ratio g / g~ of the loop gains the law sees before and after (1: unchanged).
        """
        k = input_gain
        return replace(
            self, l1=k * self.l1 / c**2, l1p=k * self.l1p / c**2, l1pp=k * self.l1pp / c**2,
            l2=k * self.l2 * c ** (self.h2 - 2.0), l2p=k * self.l2p / c, l2pp=k * self.l2pp * c ** (self.h2p - 2.0),
        )

    @property
    def h1(self) -> float:
        return self.eta / (2.0 - self.eta)

    @property
    def h2(self) -> float:
        return self.eta

    @property
    def h1p(self) -> float:
        return (4.0 - 3.0 * self.eta) / (2.0 - self.eta)

    @property
    def h2p(self) -> float:
        return (4.0 - 3.0 * self.eta) / (3.0 - 2.0 * self.eta)


@dataclass(frozen=True)
class LinearESOGains:
    """Linear ESO of eq. (10) for one channel, bandwidth-parameterised (Gao 2003).

    beta = (3 wo, 3 wo^2, wo^3) places the observer's three poles at -wo; ``b0`` is the input
    gain the observer assumes.
    """

    wo: float = 12.0
    b0: float = 1.0

    @property
    def betas(self) -> tuple[float, float, float]:
        return (3.0 * self.wo, 3.0 * self.wo**2, self.wo**3)


@dataclass(frozen=True)
class ADRCLawGains:
    """ADRC law of eq. (10), ``u = (K1 (v1 - Z1) + K2 (v2 - Z2) - Z3) / b0``, for one channel.

    Bandwidth parameterisation: K1 = wc^2, K2 = 2 wc (closed loop (s + wc)^2). ``R`` and ``h0``
    are the speed factor and filter factor of Han's tracking differentiator (fhan).
    """

    wc: float = 4.0
    b0: float = 1.0
    R: float = 100.0
    h0: float = 0.01

    @property
    def K1(self) -> float:
        return self.wc**2

    @property
    def K2(self) -> float:
        return 2.0 * self.wc
