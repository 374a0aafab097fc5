"""Two properties of this machine that bound a batched campaign (docs/campaign.md, Batched campaigns):

1. How much a second process adds to compiled arithmetic: the same numba loop of ``pow`` calls (the batched
   kernels' main cost) alone, then in two processes at once; the ratio of throughputs is what a second campaign
   worker can add to the batches' kernels.
2. What first touching memory costs: a 2 GB array written once per 4 KB page right after a 2 GB array was freed,
   and again after a pause (a virtual machine whose balloon driver reports freed pages returns them to the host
   within seconds; faulting them back in is then slow).

    python3 benchmarks/machine_limits.py            # about a minute
    python3 benchmarks/machine_limits.py --repeats 5
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

import numpy as np

from quav_ftc.core.jit import kernel

LOOP = 100_000_000
PAGE = 4096


@kernel
def _pow_loop(n, a):
    s = 0.0
    for i in range(n):
        s += (0.37 + i * 1e-9) ** a
    return s


def loop_seconds() -> float:
    """Wall seconds of :data:`LOOP` ``pow`` calls in this process (compiled beforehand)."""
    _pow_loop(10, 0.8)
    started = time.perf_counter()
    _pow_loop(LOOP, 0.8)
    return time.perf_counter() - started


def _child_seconds(count: int) -> list[float]:
    """:func:`loop_seconds` in ``count`` processes started together."""
    children = [subprocess.Popen([sys.executable, __file__, "--child"], stdout=subprocess.PIPE, text=True)
                for _ in range(count)]
    return [float(child.communicate()[0]) for child in children]


def first_touch_seconds(pause: float, size: int = 2_000_000_000) -> float:
    """Seconds to write one double per page of a fresh ``size``-byte array, ``pause`` s after freeing another."""
    freed = np.empty(size // 8)
    freed[:: PAGE // 8] = 1.0
    del freed
    time.sleep(pause)
    started = time.perf_counter()
    fresh = np.empty(size // 8)
    fresh[:: PAGE // 8] = 1.0
    elapsed = time.perf_counter() - started
    del fresh
    return elapsed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="repeats (default 3)")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        print(loop_seconds())
        return 0
    if not args.repeats > 0:
        raise SystemExit("--repeats must be positive")
    _pow_loop(10, 0.8)  # compiled (or loaded from the cache) before the children start
    alone, together = [], []
    for _ in range(args.repeats):
        alone += _child_seconds(1)
        together += _child_seconds(2)
    one, two = statistics.median(alone), statistics.median(together)
    print(f"compiled pow loop ({LOOP:.0e} calls): alone {one:.2f} s, two processes at once {two:.2f} s each; "
          f"the second process adds {2 * one / two:.2f}x")
    pages = 2_000_000_000 // PAGE
    for pause in (0.0, 10.0):
        seconds = statistics.median(first_touch_seconds(pause) for _ in range(args.repeats))
        print(f"first touch of 2 GB {pause:g} s after freeing 2 GB: {seconds:.2f} s ({seconds / pages * 1e6:.2f} us "
              "per 4 KB page)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
