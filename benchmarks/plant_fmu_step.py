"""The Plant FMU's slave step per coupling and with the measurement block: what rotors and sensor faults cost.

Runs the QuadrotorPlant slave class in this process (no C wrapper, no master: the Python work of one
``fmi2DoStep``) for ``--steps`` communication steps of 1 ms on recorded-looking inputs (hover thrust with a
small attitude wobble), for the couplings ``paper``, ``rigid_body`` and ``rotors``, and for ``paper`` with
the sensor faults of a noisy scenario (``sensors_json``: noise on three states, a bias, a delay). Prints a
markdown table of microseconds per step, medians of ``--repeats`` alternating runs, and each case's ratio to
``paper`` (the machine is shared: read the ratios).

    python3 benchmarks/plant_fmu_step.py                 # about 20 s
    python3 benchmarks/plant_fmu_step.py --steps 2000 --repeats 3
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

from pyfmu_build.builder import load_slave_class
from quav_ftc.core.rotors import HEALTHY_ROTOR_INPUTS
from quav_ftc.core.vocabulary import CONTROL_NAMES
from quav_ftc.fmus.build import slave_path

SENSORS = {"seed": 1, "faults": [{"state": "Z", "type": "noise", "value": 3e-5},
                                 {"state": "theta", "type": "noise", "value": 5e-5},
                                 {"state": "phi", "type": "noise", "value": 5e-5},
                                 {"state": "psi", "type": "bias", "value": 0.01},
                                 {"state": "X", "type": "delay", "value": 5}]}
CASES = {"paper": ("paper", ""), "rigid_body": ("rigid_body", ""), "rotors": ("rotors", ""),
         "paper + sensors_json": ("paper", json.dumps(SENSORS))}


def _run(plant_class, coupling: str, sensors_json: str, steps: int, h: float = 1e-3) -> float:
    """Seconds per step of ``steps`` steps of one fresh slave."""
    plant = plant_class()
    plant.coupling, plant.sensors_json = coupling, sensors_json
    plant.sensor_duration = steps * h
    plant.initial_Z = 1.0
    plant.setup(0.0)
    started = time.perf_counter()
    for k in range(steps):
        u = (19.6 + 0.5 * math.sin(0.05 * k), 0.0, 0.0, 0.0, 0.2 * math.sin(0.1 * k), 0.1 * math.cos(0.07 * k), 0.0)
        for name, value in zip(CONTROL_NAMES, u):
            setattr(plant, name, value)
        plant.step(k * h, h)
    return (time.perf_counter() - started) / steps


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    if not (1 <= args.steps <= 10**6 and 1 <= args.repeats <= 100):
        parser.error("--steps must be in [1, 1e6] and --repeats in [1, 100]")
    plant_class = load_slave_class(slave_path("QuadrotorPlant"))
    assert tuple(HEALTHY_ROTOR_INPUTS) == (1.0,) * 4 + (-1.0,) * 4  # the slave's start values: healthy rotors
    times = {name: [] for name in CASES}
    for _ in range(args.repeats):
        for name, (coupling, sensors_json) in CASES.items():
            times[name].append(_run(plant_class, coupling, sensors_json, args.steps))
    base = statistics.median(times["paper"])
    print(f"| Plant slave step ({args.steps} steps of 1 ms, median of {args.repeats}) | us per step | ratio to paper |")
    print("|---|---|---|")
    for name, values in times.items():
        median = statistics.median(values)
        print(f"| {name} | {median * 1e6:.1f} | {median / base:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
