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

numba checks a cached kernel against its own module's timestamp only, not against the modules whose
functions it inlined: a kernel of batch_controllers.py would stay compiled with the batch_laws.py it
was built with. :func:`drop_stale_caches` (run on import) therefore keeps a digest of every kernel
module's source next to the cache and removes the cached kernels when it changes.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numba

#: The modules that define kernels (this package's ``batch_*.py``), whose caches go stale together.
_KERNEL_SOURCES = "batch_*.py"
_DIGEST_FILE = "quav_ftc_kernels.sha256"


def drop_stale_caches(package_dir: Path = Path(__file__).parent) -> bool:
    """Remove the cached kernels of ``package_dir`` when its kernel sources changed since they were cached.

    Returns whether anything was removed. Where ``__pycache__`` is not writable nothing is done: the
    sources of such an installation do not change under it.
    """
    sources = sorted(package_dir.glob(_KERNEL_SOURCES)) + [package_dir / "jit.py"]
    digest = hashlib.sha256(b"".join(path.read_bytes() for path in sources)).hexdigest()
    cache = package_dir / "__pycache__"
    marker = cache / _DIGEST_FILE
    try:
        if marker.read_text() == digest:
            return False
    except OSError:
        pass
    try:
        stale = [path for pattern in ("batch_*.nbi", "batch_*.nbc") for path in cache.glob(pattern)]
        for path in stale:
            path.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        marker.write_text(digest)
    except OSError:
        return False
    return bool(stale)


drop_stale_caches()


def kernel(function=None, *, inline: bool = False):
    """``function`` compiled by numba in nopython mode (module docstring): no fastmath, cached, GIL released.

    ``inline=True`` (as ``@kernel(inline=True)``) inlines the function into its callers at numba's IR level:
    for the small per-element functions, whose array arguments would otherwise cost reference counting
    on every call.
    """
    options = dict(cache=True, fastmath=False, nogil=True, error_model="numpy", inline="always" if inline else "never")
    return numba.njit(**options)(function) if function is not None else numba.njit(**options)
