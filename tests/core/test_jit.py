"""The kernels' compiler (quav_ftc.core.jit): a kernel's transcendental functions are the C library's, which
Python floats use (so the batched simulator can equal the scalar one bit for bit), and a change in any kernel
module drops every cached kernel (numba checks only the module a kernel is defined in)."""

import math

import numpy as np

from quav_ftc.core.jit import drop_stale_caches, kernel


@kernel
def _functions(x, out):
    for i in range(x.size):
        v = x[i]
        out[0, i] = v**0.8
        out[1, i] = v**1.2
        out[2, i] = math.tanh(v)
        out[3, i] = math.atan(v)
        out[4, i] = math.sin(v)
        out[5, i] = math.cos(v)
        out[6, i] = math.sqrt(v)


def test_a_kernel_computes_what_python_floats_compute_bit_for_bit():
    x = np.geomspace(1e-8, 1e4, 20000) * (1.0 + 1e-3 * np.sin(np.arange(20000)))
    out = np.empty((7, x.size))
    _functions(x, out)
    values = x.tolist()
    expected = [[v**0.8 for v in values], [v**1.2 for v in values], [math.tanh(v) for v in values],
                [math.atan(v) for v in values], [math.sin(v) for v in values], [math.cos(v) for v in values],
                [math.sqrt(v) for v in values]]
    for row, reference in zip(out, expected):
        np.testing.assert_array_equal(row, reference)


def test_a_changed_kernel_module_drops_every_cached_kernel(tmp_path):
    for name in ("batch_a.py", "batch_b.py", "jit.py"):
        (tmp_path / name).write_text(f"# {name}\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()

    def cached():
        for name in ("batch_a.f-1.py311.nbi", "batch_b.g-2.py311.nbc"):
            (cache / name).write_bytes(b"compiled")
        (cache / "other.nbi").write_bytes(b"not a kernel module's")

    cached()
    assert drop_stale_caches(tmp_path)  # no digest yet: whatever is cached may be stale
    assert sorted(p.name for p in cache.iterdir()) == ["other.nbi", "quav_ftc_kernels.sha256"]
    cached()
    assert not drop_stale_caches(tmp_path)  # sources unchanged: the cache stays
    assert len(list(cache.glob("batch_*"))) == 2
    (tmp_path / "batch_a.py").write_text("# batch_a.py, changed\n")
    assert drop_stale_caches(tmp_path)
    assert not list(cache.glob("batch_*")) and (cache / "other.nbi").exists()
