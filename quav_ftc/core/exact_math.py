"""Whether numpy's transcendental functions are the ``math`` module's, bit for bit, in this process.

The scalar simulator computes ``|x|^a``, ``tanh`` and ``atan`` with Python floats, i.e. the C
library's ``pow``, ``tanh`` and ``atan``; the batched one (:mod:`.batch_simulator`) with numpy,
which on a CPU with AVX-512 dispatches them to its own SIMD routines, different in the last bit
for a few percent of the arguments. The closed loop amplifies such differences at times (cc2's
yaw near a fault event: 1e-7 relative after 30 s), so the batched runs equal the scalar ones bit
for bit only where numpy's routines are the C library's: numpy restricted to its baseline CPU
features, which :func:`baseline_numpy_environment` asks for in a process about to be started
(the campaign's local Dask workers). :func:`libm_exact` tells whether this process has them.
"""

from __future__ import annotations

import functools
import math

import numpy as np

#: The numpy environment variable that limits its runtime dispatch to the named CPU features.
ENABLE_FEATURES = "NPY_ENABLE_CPU_FEATURES"


def baseline_numpy_environment() -> dict:
    """``{ENABLE_FEATURES: <this numpy's baseline features>}`` for a process to be started, or {} when this
    numpy does not say which features are its baseline."""
    try:
        from numpy._core._multiarray_umath import __cpu_baseline__  # optional: numpy's private build info
    except ImportError:
        return {}
    return {ENABLE_FEATURES: " ".join(__cpu_baseline__)} if __cpu_baseline__ else {}


@functools.cache
def libm_exact() -> bool:
    """numpy's power, tanh, arctan, sin and cos equal the ``math`` module's on a fixed probe of 4096
    arguments spanning 1e-8 to 1e4 (the SIMD routines differ on a few percent of them)."""
    x = np.geomspace(1e-8, 1e4, 4096) * (1.0 + 1e-3 * np.sin(np.arange(4096)))
    values = x.tolist()
    pairs = ((np.power(x, 0.8), [v**0.8 for v in values]), (np.power(x, 1.2), [v**1.2 for v in values]),
             (np.tanh(x), [math.tanh(v) for v in values]), (np.arctan(x), [math.atan(v) for v in values]),
             (np.sin(x), [math.sin(v) for v in values]), (np.cos(x), [math.cos(v) for v in values]))
    return all(np.array_equal(a, np.array(b)) for a, b in pairs)
