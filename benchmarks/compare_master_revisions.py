"""The step loop of our master against the one of an earlier commit, in one process, on the same FMUs.

``quav_ftc/cosim/master.py`` of ``--base`` (a git revision; default HEAD, i.e. the committed master
against the working tree's) is loaded beside the current one; both run the same archive in turns,
``--rounds`` times, and each round's records must be equal bit for bit. Reported: the median over
the rounds of the ratio current / base of the step loop's CPU time (``time.process_time``, which the
load of other processes on this shared machine disturbs less than the wall time) and of its wall
time. The base's master must run with the current ``quav_ftc.cosim`` modules (true while their
interface to it is kept).

Rerun: ``python3 benchmarks/compare_master_revisions.py [--base REV] [--ssp ARCHIVE] [--stop-time 3]
[--rounds 11]`` (default archive: a freshly built FMI 2.0 one, linked).
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from quav_ftc.cosim import master as current  # noqa: E402
from quav_ftc.system.archive import default_ssp  # noqa: E402


def load_base(revision: str, scratch: Path):
    """The module ``quav_ftc/cosim/master.py`` of ``revision``, loaded as ``base_master``."""
    source = subprocess.run(["git", "-C", str(REPO), "show", f"{revision}:quav_ftc/cosim/master.py"],
                            capture_output=True, text=True, check=True).stdout
    path = scratch / "base_master.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("base_master", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["base_master"] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def timed_run(module, ssp, stop: float, step: float):
    """``(cpu s, wall s, record)`` of one run's step loop."""
    with module.CoSimulation(ssp) as cosim:
        started = time.process_time()
        run = cosim.run(stop_time=stop, step_size=step)
        return time.process_time() - started, run.meta["wall_time_s"], run.values


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", default="HEAD", help="git revision of the master to compare with (default HEAD)")
    parser.add_argument("--ssp", type=Path, help="the archive (default: build an FMI 2.0 one)")
    parser.add_argument("--stop-time", type=float, default=3.0)
    parser.add_argument("--step", type=float, default=1e-3)
    parser.add_argument("--rounds", type=int, default=11)
    args = parser.parse_args(argv)
    if not 1 <= args.rounds <= 1000:
        parser.error("--rounds must be in [1, 1000]")
    ssp = args.ssp or default_ssp()
    with tempfile.TemporaryDirectory(prefix="master_revisions_") as scratch:
        base = load_base(args.base, Path(scratch))
        cpu, wall = [], []
        for _ in range(args.rounds):
            old, new = timed_run(base, ssp, args.stop_time, args.step), timed_run(current, ssp, args.stop_time,
                                                                                   args.step)
            if not np.array_equal(old[2], new[2]):
                raise SystemExit("the two masters' records differ")
            cpu.append(new[0] / old[0])
            wall.append(new[1] / old[1])
    print(f"{ssp}: {args.stop_time} s at {args.step} s, {args.rounds} rounds, records equal bit for bit")
    print(f"current / {args.base}: CPU {statistics.median(cpu):.3f} (rounds {min(cpu):.3f}-{max(cpu):.3f}), "
          f"wall {statistics.median(wall):.3f} (rounds {min(wall):.3f}-{max(wall):.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
