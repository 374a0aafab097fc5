"""Per-run cost of one rotor-plant sample: the scalar RotorPlant against the batched kernel for N runs.

Side by side in one process, every cell once in each repeat: the scalar
:meth:`~quav_ftc.core.rotors.RotorPlant.advance_fast_with_accelerations` (one call per run, as the
reference simulator makes it) and :meth:`~quav_ftc.core.batch_rotors.BatchRotorPlant.advance` for
N = 1, 10, 100, 1000 runs (one call per sample for all runs); the same with
``held_thrust`` before it (the two plant calls the simulator makes per sample). Inputs: near-hover
states, commands of which some saturate, a quarter of the rotors faulty (loss of effectiveness, stuck,
float). Prints a markdown table of medians over ``--repeats`` of the per-run cost [us] and the
speed-up over the scalar (scalar per-run cost / batched per-run cost). The machine is shared: read
the ratios.

    python3 benchmarks/batch_rotors_step.py                 # about half a minute
    python3 benchmarks/batch_rotors_step.py --repeats 9 --substeps 2
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from quav_ftc.core.batch_rotors import BatchRotorPlant
from quav_ftc.core.rotors import RotorPlant

SIZES = (1, 10, 100, 1000)
DT = 0.001


def _inputs(runs: int, seed: int = 0):
    """(x (12, runs), u (7, runs), rotor inputs (8, runs), F (6, runs)) near hover, some rotors faulty."""
    rng = np.random.default_rng(seed)
    x = np.concatenate([rng.normal(0.0, 1.0, (3, runs)), rng.normal(0.0, 0.1, (3, runs)),
                        rng.normal(0.0, 0.5, (6, runs))])
    u = np.concatenate([rng.uniform(10.0, 40.0, (1, runs)), np.zeros((3, runs)), rng.normal(0.0, 60.0, (3, runs))])
    ri = np.array([[1.0] * 4 + [-1.0] * 4] * runs).T.copy()
    faulty = rng.random((4, runs)) < 0.25
    ri[:4][faulty] = rng.uniform(0.0, 1.0, faulty.sum())
    stuck = faulty & (rng.random((4, runs)) < 0.5)
    ri[4:][stuck] = rng.uniform(0.0, 5.0, stuck.sum())
    return x, u, ri, rng.normal(0.0, 0.5, (6, runs))


def _per_call(function, budget: float) -> float:
    """Seconds per call of ``function``, from as many calls as fit in about ``budget`` seconds."""
    total, batch, elapsed = 0, 1, 0.0
    started = time.perf_counter()
    while elapsed < budget:
        for _ in range(batch):
            function()
        total += batch
        batch *= 2
        elapsed = time.perf_counter() - started
    return elapsed / total


def _scalar_sample(columns, held: bool, substeps: int):
    plant = RotorPlant()
    x, u, ri, F = columns

    def sample():
        if held:
            plant.held_thrust(u, ri)
        plant.advance_fast_with_accelerations(x, u, ri, F, DT, substeps)
        plant.reset()  # the same motor state in every call

    return sample


def _batched_sample(runs: int, held: bool, substeps: int):
    x, u, ri, F = _inputs(runs)
    batch = BatchRotorPlant.from_plants([RotorPlant() for _ in range(runs)])
    motor0 = batch.motor.copy()

    def sample():
        if held:
            batch.held_thrust(u, ri)
        batch.advance(x, u, ri, F, DT, substeps)
        batch.motor[:] = motor0

    return sample


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="repeats per cell; medians are reported")
    parser.add_argument("--substeps", type=int, default=1, choices=(1, 2, 4), help="RK4 substeps per sample")
    parser.add_argument("--budget", type=float, default=0.2, help="seconds per measurement")
    args = parser.parse_args(argv)
    if not 1 <= args.repeats <= 100:
        parser.error("--repeats must be in 1..100")
    if not 0.01 <= args.budget <= 10.0:
        parser.error("--budget must be in 0.01..10 s")
    x, u, ri, F = _inputs(1)
    columns = (x[:, 0].tolist(), u[:, 0].tolist(), ri[:, 0].tolist(), F[:, 0].tolist())
    labels = {False: "advance", True: "held_thrust + advance"}
    samples = {}
    for held in labels:
        samples[held, "scalar"] = _scalar_sample(columns, held, args.substeps)
        samples.update({(held, n): _batched_sample(n, held, args.substeps) for n in SIZES})
    for sample in samples.values():
        sample()  # compiled (or loaded from numba's cache) before timing
    # Every cell once per repeat, in turn, so that a change of the machine's load hits them alike.
    times = {key: [] for key in samples}
    for _ in range(args.repeats):
        for (held, n), sample in samples.items():
            times[held, n].append(_per_call(sample, args.budget) / (1 if n == "scalar" else n))
    rows = []
    for held, label in labels.items():
        scalar = statistics.median(times[held, "scalar"])
        rows.append(f"| {label} | scalar | {scalar * 1e6:.2f} | 1.0 |")
        for n in SIZES:
            cost = statistics.median(times[held, n])
            rows.append(f"| {label} | batched N = {n} | {cost * 1e6:.3f} | {scalar / cost:.1f} |")
    print(f"Per-run cost of one rotor-plant sample (dt = {DT} s, substeps = {args.substeps}; "
          f"medians of {args.repeats} repeats)\n")
    print("| calls | plant | per run [us] | speed-up vs scalar |")
    print("|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
