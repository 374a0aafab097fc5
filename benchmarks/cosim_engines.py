"""The same .ssp in FMPy's simulate_ssp, ecos and libcosim: how far each is from our master, and when.

Runs the archive's default set (cc2, paper constant-fault scenario) with our master under
Gauss-Seidel and Jacobi, then with each engine of :mod:`quav_ftc.system.engines`, and prints the
max |difference| over the 12 plant states against both of our runs, over the whole run and after
1 s and 5 s (when simulate_ssp's missing initialisation has worn off), plus each engine's row
count and last time label.

Run::

    python3 benchmarks/cosim_engines.py                 # 50 s (a few minutes: simulate_ssp is slow)
    python3 benchmarks/cosim_engines.py --duration 10
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=50.0)
    parser.add_argument("--step", type=float, default=1e-3)
    parser.add_argument("--ssp", type=Path, default=None, help="an archive of quav-ftc build (default: build one)")
    args = parser.parse_args(argv)

    from quav_ftc.cosim.master import CoSimulation
    from quav_ftc.system import engines
    from quav_ftc.system.archive import default_ssp

    ssp = args.ssp or default_ssp()
    ours = {}
    for algorithm in ("gauss-seidel", "jacobi"):
        with CoSimulation(ssp, algorithm=algorithm) as cosim:
            ours[algorithm] = cosim.run(stop_time=args.duration, step_size=args.step)
    runners = {"fmpy simulate_ssp": engines.run_fmpy_simulate_ssp, "ecos (ecospy)": engines.run_ecospy,
               "libcosim (libcosimpy)": engines.run_libcosim}
    windows = (0.0, 1.0, 5.0)
    print(f"Default set of the .ssp (cc2, constant fault), {args.duration:g} s at {args.step:g} s; "
          "max |engine - ours| over the 12 plant states, for t >= 0 / 1 / 5 s.\n")
    print("| engine | rows | last time label | vs our Gauss-Seidel | vs our Jacobi |")
    print("|---|---|---|---|---|")
    gs_vs_jacobi = [engines.difference(_as_engine(engines, ours["jacobi"]), ours["gauss-seidel"], w) for w in windows]
    print(f"| our Jacobi master | {ours['jacobi'].t.size} | {float(ours['jacobi'].t[-1])!r} | "
          + " / ".join(f"{d:.3g}" for d in gs_vs_jacobi) + " | 0 |")
    for name, runner in runners.items():
        try:
            result = runner(ssp, args.duration, args.step)
        except ImportError as exc:
            print(f"| {name} | not installed ({exc}) | | | |")
            continue
        cells = [" / ".join(f"{engines.difference(result, ours[a], w):.3g}" for w in windows)
                 for a in ("gauss-seidel", "jacobi")]
        print(f"| {name} | {result.t.size} | {float(result.labels[-1])!r} | {cells[0]} | {cells[1]} |")
    # where the delay itself shows most: per state, after 5 s
    import numpy as np

    from quav_ftc.core.vocabulary import STATE_NAMES

    delay = np.abs(engines.plant_states(ours["jacobi"]) - engines.plant_states(ours["gauss-seidel"]))
    late = ours["jacobi"].t >= 5.0
    worst = int(np.argmax(delay[late].max(axis=1)))
    print("\nour Jacobi vs our Gauss-Seidel, max per state for t >= 5 s (largest at t = "
          f"{ours['jacobi'].t[late][worst]:.3f} s): "
          + ", ".join(f"{name} {value:.2g}" for name, value in zip(STATE_NAMES, delay[late].max(axis=0))))
    return 0


def _as_engine(engines, run):
    return engines.EngineStates("ours", run.t, engines.plant_states(run), run.t)


if __name__ == "__main__":
    sys.exit(main())
