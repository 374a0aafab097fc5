"""How closely the batched core backend follows the scalar simulator, in this process's numpy.

Runs the paper scenario (``--case``, default the time-varying fault) with every controller on the scalar
simulator and as batches (one per controller), and prints per controller the largest deviation of each
result array relative to its column's largest value, whether the arrays are equal bit for bit, and the
table metric that moved most (quav_ftc.campaign.execute.table_metrics). Run it as it is (numpy with its
SIMD routines, where it may use them) and with numpy on its baseline CPU features (bit for bit):

    python3 benchmarks/batch_agreement.py --duration 35
    NPY_ENABLE_CPU_FEATURES=X86_V2 python3 benchmarks/batch_agreement.py --duration 35
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from quav_ftc.campaign.execute import table_metrics
from quav_ftc.core.batch_simulator import simulate_batch
from quav_ftc.core.exact_math import libm_exact
from quav_ftc.core.metrics import MetricSettings
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.simulator import simulate

ARRAYS = ("state", "control", "eso", "total_disturbance", "reference")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", default="time_varying", choices=("none", "constant", "time_varying"))
    parser.add_argument("--duration", type=float, default=50.0, help="simulated seconds (default 50)")
    parser.add_argument("--preset", default="paper")
    args = parser.parse_args(argv)
    scenario = dataclasses.replace(paper_scenario(args.case), duration=args.duration)
    preset = get_preset(args.preset)
    runs = [(scenario, preset, controller) for controller in ("adrc", "cc1", "cc2")]
    print(f"{args.preset}, {args.case}, {args.duration:g} s; numpy libm-exact: {libm_exact()}")
    settings = MetricSettings()
    for (_, _, controller), batched in zip(runs, simulate_batch(runs)):
        scalar = simulate(scenario, preset, controller)
        worst = {}
        for name in ARRAYS:
            a, b = getattr(scalar, name).reshape(scalar.t.size, -1), getattr(batched, name).reshape(scalar.t.size, -1)
            worst[name] = float(np.max(np.abs(a - b) / np.maximum(np.abs(a).max(axis=0), 1e-300)))
        bitwise = all(np.array_equal(getattr(scalar, n), getattr(batched, n)) for n in ARRAYS)
        ma, mb = table_metrics(scalar, scenario, settings), table_metrics(batched, scenario, settings)
        moved = {k: abs(ma[k] - mb[k]) / abs(ma[k]) for k in ma
                 if ma[k] is not None and ma[k] != 0.0 and math.isfinite(ma[k])}
        key = max(moved, key=moved.get)
        print(f"{controller}: bit for bit {bitwise}; largest relative deviation "
              + ", ".join(f"{n} {v:.2g}" for n, v in worst.items())
              + f"; metric moved most: {key} by {moved[key]:.2g} relative ({ma[key]:.6g} -> {mb[key]:.6g})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
