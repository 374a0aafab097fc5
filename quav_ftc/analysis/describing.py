"""Describing functions of the nonlinearities in the fixed-time ESO (eq. 11) and law (eq. 15).

For a sine ``X sin(wt)`` through the odd power ``[[x]]^a = |x|^a sgn(x)`` the first harmonic
has gain (Gelb and Vander Velde 1968)::

    N_a(X) = 2 X^(a-1) Gamma(a/2 + 1) / (sqrt(pi) Gamma(a/2 + 3/2))

which is real (no phase shift) and equals 1 at ``a = 1``. For ``a < 1`` it grows without
bound as ``X -> 0``: at small errors the fixed-time terms act as high linear gains.
"""

from __future__ import annotations

import control
import numpy as np
from scipy.special import gammaln


def power_describing_function(exponent: float, amplitude) -> np.ndarray:
    """``N_a(X)`` of ``[[x]]^a`` for sine amplitude(s) ``X > 0``.

    Parameters
    ----------
    exponent : float
        ``a > -1`` (the integral defining N diverges otherwise).
    amplitude : float or array_like
        Sine amplitude(s) ``X``, all > 0.

    Returns
    -------
    ndarray
        The gain(s), shaped like ``amplitude``.
    """
    if not exponent > -1.0:
        raise ValueError(f"describing function of [[x]]^a needs a > -1, got a={exponent!r}")
    x = np.asarray(amplitude, dtype=float)
    if np.any(~(x > 0.0)):
        raise ValueError(f"amplitudes must be > 0, got {amplitude!r}")
    log_const = np.log(2.0) + gammaln(exponent / 2.0 + 1.0) - 0.5 * np.log(np.pi) \
        - gammaln(exponent / 2.0 + 1.5)
    return np.exp(log_const + (exponent - 1.0) * np.log(x))


def numerical_describing_function(function, amplitude) -> np.ndarray:
    """First-harmonic gain of a static odd nonlinearity, by python-control's quadrature.

    Used for the ``K tanh(E1)`` term of eq. (11), which has no closed form, and to check
    :func:`power_describing_function`.
    """
    x = np.atleast_1d(np.asarray(amplitude, dtype=float))
    if np.any(~(x > 0.0)):
        raise ValueError(f"amplitudes must be > 0, got {amplitude!r}")
    values = control.describing_function(function, x, num_points=400, try_method=False)
    return np.real(np.asarray(values)).reshape(np.shape(amplitude))


def signed_power(exponent: float):
    """``x -> [[x]]^exponent`` as a callable, for :func:`numerical_describing_function`."""
    return lambda x: np.sign(x) * np.abs(x) ** exponent
