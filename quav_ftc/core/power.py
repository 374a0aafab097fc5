"""The signed power ``[[x]]^a = |x|^a sgn(x)`` of the paper's Notation 1."""

from __future__ import annotations

import math

import numpy as np


def power(x, a: float):
    """Signed power ``|x|^a sgn(x)``.

    Parameters
    ----------
    x : float or array_like
        Argument. A Python float takes the fast scalar path (math module); anything else is
        treated as an array.
    a : float
        Exponent. ``a = 0`` gives ``sgn(x)`` (with ``sgn(0) = 0``), ``a = 1`` gives ``x``.

    Returns
    -------
    float or numpy.ndarray
        ``|x|^a sgn(x)``, same shape as ``x``; 0 at ``x = 0`` for every ``a >= 0``.
    """
    if isinstance(x, (float, int)):
        if x == 0.0:
            return 0.0
        return math.copysign(abs(x) ** a, x)
    x = np.asarray(x, dtype=float)
    return np.sign(x) * np.abs(x) ** a
