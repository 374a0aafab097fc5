"""The compiler of the batched simulator's kernels: numba's ``njit``, as :func:`kernel`.

Why compiled kernels: a batch of runs advanced by numpy array expressions costs about a millisecond
of per-call overhead per sample whatever the batch size (some 300 small array operations per
sample; docs/campaign.md), so the lockstep loop stays slow however many runs it holds. A kernel
compiled once loops over the runs itself, with the scalar core's arithmetic written per element in
the scalar core's order.

Why numba and not numpy's own functions: numba calls the C library's ``pow``, ``tanh``, ``atan``,
``sin`` and ``cos``, the functions Python's floats and the :mod:`math` module use, so a kernel's
element equals the scalar core bit for bit on any CPU; numpy dispatches them to its own SIMD
routines on CPUs with AVX-512, different in the last bit for a few percent of the arguments
(tests/core/test_jit.py probes both). ``fastmath`` stays off: no reassociation, no fused multiply-add
contraction, IEEE semantics for NaN and infinities. ``cache=True`` keeps the compiled code on disk
next to the module (or in numba's user cache directory when the package directory is read-only), so
a campaign's worker compiles a kernel once per installation, not once per process.
"""

from __future__ import annotations

import numba


def kernel(function=None, *, inline: bool = False):
    """``function`` compiled by numba in nopython mode (module docstring): no fastmath, cached, GIL released.

    ``inline=True`` (as ``@kernel(inline=True)``) inlines the function into its callers at numba's IR level:
    for the small per-element functions, whose array arguments would otherwise cost reference counting
    on every call.
    """
    options = dict(cache=True, fastmath=False, nogil=True, error_model="numpy", inline="always" if inline else "never")
    return numba.njit(**options)(function) if function is not None else numba.njit(**options)
