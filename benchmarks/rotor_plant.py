"""The paper's controllers on the rotor-level plant, the two saturation policies, and the plant's cost.

Prints three markdown tables (the numbers of docs/faults.md):

1. adrc, cc1, cc2 on the paper's three scenarios (50 s at 1 ms, eq. 37 disturbances during 10-20 s,
   the channel faults from 25 s, which the rotors coupling does not use) on the presets ``rigid_body``,
   ``rotors`` (rigid_body tuning) and ``rotors_paper`` (Table 1's tuning): status, RMSE of X, Y, Z after
   5 s, the share of samples with a rotor at 0 or T_max;
2. cc2 on the no-fault scenario cut to 10 s (before the disturbances) under ``clip`` and
   ``attitude_priority``, with and without the motor lag;
3. wall time of a 10 s run on ``rigid_body`` and ``rotors`` (medians of ``--repeats`` alternating runs
   in this process; the machine is shared, read the ratio).

    python3 benchmarks/rotor_plant.py                # about 2 minutes
    python3 benchmarks/rotor_plant.py --repeats 5 --skip-scenarios
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np

from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.simulator import simulate
from quav_ftc.core.vocabulary import CONTROLLERS, FAULT_CASES


def _rmse(result, after: float = 5.0):
    keep = result.t > after
    error = result.state[keep, :3] - result.reference[keep, :3]
    return np.sqrt(np.mean(error**2, axis=0))


def _saturated_share(result, top: float) -> float:
    if result.rotor_thrust is None:
        return float("nan")
    at_limit = (result.rotor_thrust <= 1e-9) | (result.rotor_thrust >= top - 1e-9)
    return float(np.mean(at_limit.any(axis=1)))


def scenarios_table() -> str:
    lines = ["| scenario | preset | controller | status | RMSE X [m] | RMSE Y [m] | RMSE Z [m] "
             "| samples with a rotor at a limit |", "|---|---|---|---|---|---|---|---|"]
    for case in FAULT_CASES:
        for preset in ("rigid_body", "rotors", "rotors_paper"):
            top = get_preset(preset).rotors.max_thrust
            for controller in CONTROLLERS:
                r = simulate(paper_scenario(case), preset, controller)
                x, y, z = _rmse(r)
                status = r.status if r.status == "ok" else f"{r.status} ({r.message})"
                lines.append(f"| {case} | {preset} | {controller} | {status} | {x:.3g} | {y:.3g} | {z:.3g} | "
                             f"{_saturated_share(r, top):.1%} |")
    return "\n".join(lines)


def saturation_table() -> str:
    scenario = dataclasses.replace(paper_scenario("none"), duration=10.0)
    base = get_preset("rotors")
    lines = ["| saturation | motor lag | RMSE X [m] | RMSE Y [m] | RMSE Z [m] |", "|---|---|---|---|---|"]
    for saturation in ("clip", "attitude_priority"):
        for lag in (base.rotors.motor_time_constant, 0.0):
            preset = dataclasses.replace(base, rotors=dataclasses.replace(base.rotors, saturation=saturation,
                                                                          motor_time_constant=lag))
            x, y, z = _rmse(simulate(scenario, preset, "cc2"))
            lines.append(f"| {saturation} | {lag:g} s | {x:.3g} | {y:.3g} | {z:.3g} |")
    return "\n".join(lines)


def cost_table(repeats: int) -> str:
    scenario = dataclasses.replace(paper_scenario("none"), duration=10.0)
    times = {"rigid_body": [], "rotors": []}
    for _ in range(repeats):
        for preset in times:
            started = time.perf_counter()
            simulate(scenario, preset, "adrc")
            times[preset].append(time.perf_counter() - started)
    rigid, rotors = statistics.median(times["rigid_body"]), statistics.median(times["rotors"])
    return ("| preset | median wall time of a 10 s adrc run [s] |\n|---|---|\n"
            f"| rigid_body | {rigid:.3f} |\n| rotors | {rotors:.3f} ({rotors / rigid:.2f}x) |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--skip-scenarios", action="store_true", help="skip table 1 (the slow part)")
    args = parser.parse_args()
    if not args.skip_scenarios:
        print(scenarios_table(), end="\n\n")
    print(saturation_table(), end="\n\n")
    print(cost_table(max(1, args.repeats)))


if __name__ == "__main__":
    main()
