"""Resident-memory growth of a Python host over many instantiate/free cycles of one pyfmu_build FMU.

Each cycle: FMPy FMU2Slave load, fmi2Instantiate, setup, 10 steps, fmi2Terminate, fmi2FreeInstance,
unload (dlclose). Reports the RSS after a warm-up of WARMUP cycles and after CYCLES more.

With ``--tracemalloc`` it also reports how much of the growth is Python objects (tracemalloc makes
the cycles slower and adds its own memory to the RSS figure).

Rerun: ``python3 benchmarks/fmu_wrapper/memory_cycles.py [--cycles 1000] [--warmup 100] [--tracemalloc]``
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import tempfile
import tracemalloc
import zipfile
from pathlib import Path

from fmpy_driver import close, open_initialised

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from pyfmu_build import build_fmu  # noqa: E402


def rss_bytes() -> int:
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def cycle(unzipped: Path, count: int) -> None:
    for _ in range(count):
        slave, _ = open_initialised(unzipped, "cycle")
        for n in range(10):
            slave.doStep(n * 1e-3, 1e-3)
        close(slave)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=1000)
    parser.add_argument("--warmup", type=int, default=100)
    parser.add_argument("--tracemalloc", action="store_true", help="also measure the Python-level growth")
    parser.add_argument("--slave", type=Path, default=REPO / "tests" / "pyfmu_build" / "slaves" / "oscillators.py")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="pyfmu_memory_") as scratch:
        fmu = build_fmu(args.slave, scratch)
        unzipped = Path(scratch) / "unzipped"
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(unzipped)
        cycle(unzipped, args.warmup)
        gc.collect()
        if args.tracemalloc:
            tracemalloc.start()
            start_snapshot = tracemalloc.take_snapshot()
        before = rss_bytes()
        cycle(unzipped, args.cycles)
        gc.collect()
        after = rss_bytes()
        traced = None
        if args.tracemalloc:
            traced = tracemalloc.get_traced_memory()[0]
            largest = tracemalloc.take_snapshot().compare_to(start_snapshot, "filename")[:4]
    print(f"{fmu.name}: RSS {before / 2**20:.1f} MiB after {args.warmup} warm-up cycles, "
          f"{after / 2**20:.1f} MiB after {args.cycles} more: growth {(after - before) / 2**10:.0f} KiB "
          f"({(after - before) / args.cycles:.0f} bytes per cycle)")
    if traced is not None:
        print(f"Python objects allocated during the cycles and still alive: {traced / 2**10:.0f} KiB "
              f"({traced / args.cycles:.0f} bytes per cycle); largest sources:")
        for difference in largest:
            print(f"  {difference.traceback[0].filename}: {difference.size_diff / 2**10:+.1f} KiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
