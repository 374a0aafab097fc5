"""What fixed-time theory says about the convergence time of eq. (11), and what it cannot say for Table 1.

The paper's Lemma 1 states fixed-time convergence of eq. (11) for *some* ``0 < A < 1 < B`` and
"proper" gains and defers the proof to its reference [42]; it gives no bound. The ESO's structure
(exponents ``i A - (i - 1)`` and ``i B - (i - 1)``) is that of the fixed-time observers built on
homogeneity in the bi-limit (Andrieu, Praly & Astolfi, SIAM J. Control Optim. 47(4) 2008; Menard,
Moulay & Perruquetti, Automatica 81 2017; Basin, Yu & Shtessel, IET CTA 11(8) 2017). Their theorems
are existence results: fixed-time convergence holds when the linear companion matrices of
``(M1, M2, M3)`` and ``(N1, N2, N3)`` are Hurwitz and ``A``, ``B`` lie within an ``epsilon`` of 1 that
the proofs do not quantify, and the settling-time bound they imply depends on constants of a
homogeneous Lyapunov function that is not constructed. So no bound on eq. (11)'s convergence time
can be computed for Table 1's gains from them; :func:`theorem_conditions` checks what can be checked.

What can be computed:

- the explicit bounds of the *scalar* fixed-time system ``x' = -alpha [[x]]^p - beta [[x]]^q``,
  ``p < 1 < q``: Polyakov's (IEEE TAC 57(8) 2012, Lemma 1) ``1/(alpha (1 - p)) + 1/(beta (q - 1))``
  (:func:`polyakov_bound`) and the least uniform bound, the settling time from infinity
  (Aldana-Lopez et al., Int. J. Robust Nonlinear Control 29, 2019),
  ``Gamma(m_p) Gamma(m_q) (alpha/beta)^m_p / (alpha (q - p))`` with ``m_p = (1 - p)/(q - p)``,
  ``m_q = (q - 1)/(q - p)`` (:func:`least_scalar_bound`). With eq. (11)'s first row
  ``(M1, N1, A, B)`` they are the time scale of an observer of order one, a yardstick for the
  measured times and not a bound on the third-order ESO;
- the shape the bi-limit homogeneity predicts (:func:`tail_exponent`): far from the origin the
  ``N`` part of eq. (11) dominates; it is homogeneous of degree ``B - 1`` with weights
  ``(1, B, 2B - 1)`` on ``(E1, E2, E3)``, so an initial error ``e0`` on estimate ``i`` takes a time
  ``T(e0) -> T_inf - C e0^-((B - 1)/r_i)`` to come down to a fixed neighbourhood: the time
  saturates, and ``dT / d log10(e0)`` shrinks by ``10^-((B-1)/r_i)`` per decade. A linear ESO's
  time grows without bound, by about ``ln(10)/wo`` per decade (:func:`linear_eso_convergence_time`
  is its exact discrete answer).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import quad
from scipy.special import gamma

from quav_ftc.core.observers import LinearESO
from quav_ftc.core.params import FixedTimeESOGains


def _check_scalar(alpha: float, beta: float, p: float, q: float) -> None:
    if not (alpha > 0.0 and beta > 0.0 and 0.0 <= p < 1.0 < q and math.isfinite(q) and math.isfinite(alpha)
            and math.isfinite(beta)):
        raise ValueError(f"the scalar fixed-time system needs alpha, beta > 0 and 0 <= p < 1 < q, "
                         f"got alpha={alpha!r}, beta={beta!r}, p={p!r}, q={q!r}")


def polyakov_bound(alpha: float, beta: float, p: float, q: float) -> float:
    """Polyakov's bound ``1/(alpha (1 - p)) + 1/(beta (q - 1))`` on the settling time of
    ``x' = -alpha [[x]]^p - beta [[x]]^q``."""
    _check_scalar(alpha, beta, p, q)
    return 1.0 / (alpha * (1.0 - p)) + 1.0 / (beta * (q - 1.0))


def least_scalar_bound(alpha: float, beta: float, p: float, q: float) -> float:
    """The least uniform settling-time bound of ``x' = -alpha [[x]]^p - beta [[x]]^q`` (from ``x0 = inf``).

    ``integral_0^inf dx / (alpha x^p + beta x^q) = Gamma(m_p) Gamma(m_q) (alpha/beta)^m_p / (alpha (q - p))``.
    """
    _check_scalar(alpha, beta, p, q)
    mp, mq = (1.0 - p) / (q - p), (q - 1.0) / (q - p)
    return float(gamma(mp) * gamma(mq) * (alpha / beta) ** mp / (alpha * (q - p)))


def scalar_settling_time(x0: float, band: float, alpha: float, beta: float, p: float, q: float) -> float:
    """Time the scalar system takes from ``|x0|`` down to ``band`` (0 if ``|x0| <= band``), by quadrature."""
    _check_scalar(alpha, beta, p, q)
    x0 = abs(float(x0))
    if not (band >= 0.0 and math.isfinite(x0)):
        raise ValueError(f"need a finite x0 and a band >= 0, got x0={x0!r}, band={band!r}")
    if x0 <= band:
        return 0.0
    # Below 1 directly (the singularity x^-p at 0 is integrable), above 1 in s = ln x, where the
    # integrand x / (alpha x^p + beta x^q) decays like x^(1-q) and quad sees its whole support.
    low = high = 0.0
    if band < 1.0:
        low = quad(lambda x: 1.0 / (alpha * x**p + beta * x**q), band, min(x0, 1.0), limit=200)[0]
    if x0 > 1.0:
        high = quad(lambda s: 1.0 / (alpha * math.exp((p - 1.0) * s) + beta * math.exp((q - 1.0) * s)),
                    math.log(max(band, 1.0)), math.log(x0), limit=200)[0]
    return float(low + high)


def first_row_bounds(eso: FixedTimeESOGains = FixedTimeESOGains()) -> dict:
    """Both scalar bounds for eq. (11)'s first row ``Z1' = ... - M1 [[E1]]^A - N1 [[E1]]^B`` (module docstring)."""
    args = (eso.M1, eso.N1, eso.A, eso.B)
    return {"polyakov_s": polyakov_bound(*args), "least_s": least_scalar_bound(*args)}


def _hurwitz_cubic(c1: float, c2: float, c3: float) -> bool:
    """``s^3 + c1 s^2 + c2 s + c3`` is Hurwitz iff all coefficients are positive and ``c1 c2 > c3``."""
    return c1 > 0.0 and c2 > 0.0 and c3 > 0.0 and c1 * c2 > c3


def theorem_conditions(eso: FixedTimeESOGains = FixedTimeESOGains()) -> dict:
    """The checkable conditions of the bi-limit fixed-time observer theorems, for one channel's gains.

    Returns a dict of booleans (``exponents_ordered``: ``0 < A < 1 < B``; ``exponents_positive``:
    ``3A - 2 > 0``, every power continuous; ``M_hurwitz``, ``N_hurwitz``: the companion
    polynomials; ``robust_term_vanishes``: ``K = 0``, since the theorems have no ``K sgn(E1)``
    term and eq. (11)'s ``+K`` enters with the destabilising sign) and ``epsilon_quantified``:
    always ``False`` (the closeness of A, B to 1 the proofs need is not given, so no bound follows).
    """
    return {
        "exponents_ordered": 0.0 < eso.A < 1.0 < eso.B,
        "exponents_positive": min(eso.exponents_A) > 0.0,
        "M_hurwitz": _hurwitz_cubic(eso.M1, eso.M2, eso.M3),
        "N_hurwitz": _hurwitz_cubic(eso.N1, eso.N2, eso.N3),
        "robust_term_vanishes": eso.K == 0.0,
        "epsilon_quantified": False,
    }


def tail_exponent(eso: FixedTimeESOGains, component_index: int) -> float:
    """``(B - 1) / r_i`` with weights ``r = (1, B, 2B - 1)``: the predicted ``T_inf - T(e0) ~ e0^-exponent``."""
    weights = (1.0, eso.B, 2.0 * eso.B - 1.0)
    return (eso.B - 1.0) / weights[component_index]


def linear_eso_convergence_time(observer: LinearESO, initial_error, bands, dt: float, samples: int) -> float | None:
    """Exact convergence time of the sampled linear ESO's error ``E_k = Ad^k E_0`` (no signal).

    With a zero channel the forward-Euler error obeys ``E_{k+1} = Ad E_k`` (``Ad`` of
    :meth:`~quav_ftc.core.observers.LinearESO.discrete_matrices`). Returns ``k dt`` for the first
    ``k`` after the last sample (of ``samples``) where some ``|E_i| > bands[i]``, ``0.0`` if none
    is, ``None`` if the last one is.
    """
    ad, _ = observer.discrete_matrices(dt)
    e = np.asarray(initial_error, dtype=float)
    bands = np.asarray(bands, dtype=float)
    last_outside = -1
    for k in range(int(samples)):
        if np.any(np.abs(e) > bands):
            last_outside = k
        e = ad @ e
    if last_outside == samples - 1:
        return None
    return (last_outside + 1) * dt
