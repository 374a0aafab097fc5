"""Wall time of the reference simulator: one full paper scenario (default 50 s at 1 ms).

Runs ``simulate`` for each controller (and, with ``--presets``, each preset) several times and
prints the median wall time, simulated seconds per wall second, the ratio to the fastest
configuration and the median process CPU time (closer to the unloaded wall time on a shared machine), plus a breakdown of one cc2 sample (plant RK4 step, one ESO update, one implicit
and one explicit eq. (15) evaluation) measured with timeit. The machine is shared: read medians,
not single runs.

    python3 benchmarks/simulator_speed.py                 # 50 s, 3 repeats, paper preset
    python3 benchmarks/simulator_speed.py --repeats 5 --presets paper rigid_body paper_explicit
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time
import timeit

import numpy as np

from quav_ftc.core import laws
from quav_ftc.core.laws import FixedTimeFeedback
from quav_ftc.core.observers import FixedTimeESO
from quav_ftc.core.params import FixedTimeFeedbackGains
from quav_ftc.core.plant import Plant
from quav_ftc.core.scenario import paper_scenario
from quav_ftc.core.simulator import simulate


def time_run(scenario, preset: str, controller: str, repeats: int) -> tuple[list[float], list[float]]:
    """Wall and process-CPU seconds of each repeat (CPU time is less sensitive to a shared machine)."""
    walls, cpus = [], []
    for _ in range(repeats):
        started, cpu_started = time.perf_counter(), time.process_time()
        result = simulate(scenario, preset, controller)
        walls.append(time.perf_counter() - started)
        cpus.append(time.process_time() - cpu_started)
        if result.status != "ok":
            print(f"  note: {preset}/{controller} {result.status}: {result.message}")
    return walls, cpus


def numpy_rk4_step(plant: Plant):
    """The same paper-coupling RK4 step written on small numpy arrays (the alternative not taken)."""
    p = plant.params
    kv = np.array([p.KF / p.M] * 3 + [p.KF / p.J2, p.KF / p.J1, p.KF / p.J3])
    gy = np.array([(p.J3 - p.J1) / p.J2, (p.J2 - p.J3) / p.J1, (p.J1 - p.J2) / p.J3])
    gravity = np.array([0.0, 0.0, -p.G, 0.0, 0.0, 0.0])

    def accel(x, drive):
        w = x[9:12]
        gyro = gy * np.array([w[1] * w[2], w[0] * w[2], w[0] * w[1]])
        return drive - kv * x[6:] + np.concatenate([np.zeros(3), gyro])

    def step(x, u, rho, F, h):
        drive = rho * u[1:] + F + gravity
        k1 = np.concatenate([x[6:], accel(x, drive)])
        k2 = np.concatenate([x[6:] + 0.5 * h * k1[6:], accel(x + 0.5 * h * k1, drive)])
        k3 = np.concatenate([x[6:] + 0.5 * h * k2[6:], accel(x + 0.5 * h * k2, drive)])
        k4 = np.concatenate([x[6:] + h * k3[6:], accel(x + h * k3, drive)])
        return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    return step


def per_sample_breakdown(number: int = 20000) -> dict:
    plant = Plant()
    x = (0.1, 0.2, 2.0, 0.01, -0.02, 1.0, 0.1, 0.2, 0.1, 0.01, 0.02, 0.0)
    u, rho, F = [19.6, 0.1, 0.2, 9.8, 0.01, 0.02, 0.0], [1.0] * 6, [0.0] * 6
    eso = FixedTimeESO()
    implicit = FixedTimeFeedback(FixedTimeFeedbackGains().time_scaled(1.0, input_gain=0.09), "implicit")
    explicit = FixedTimeFeedback(FixedTimeFeedbackGains().time_scaled(1.0, input_gain=0.09), "explicit")
    state = {"xi2": 1e-3}

    def implicit_step():
        # a slowly moving error, as in closed loop, so the warm start is representative
        state["xi2"] *= 0.999
        implicit.control(2e-4, state["xi2"], 1e-3)

    step_np = numpy_rk4_step(plant)
    x_np, u_np, rho_np, F_np = np.array(x), np.array(u), np.array(rho), np.array(F)
    assert np.allclose(step_np(x_np, u_np, rho_np, F_np, 1e-3), plant.advance_fast(x, u, rho, F, 1e-3, 1), rtol=1e-13)
    cases = {
        "plant RK4 step (1 substep)": lambda: plant.advance_fast(x, u, rho, F, 1e-3, 1),
        "same RK4 step on numpy arrays": lambda: step_np(x_np, u_np, rho_np, F_np, 1e-3),
        "fixed-time ESO update": lambda: eso.update(0.01, 0.2, 1e-3),
        "eq. (15) implicit (warm start)": implicit_step,
        "eq. (15) explicit": lambda: explicit.control(2e-4, 1e-3, 1e-3),
    }
    return {name: min(timeit.repeat(fn, number=number, repeat=3)) / number * 1e6 for name, fn in cases.items()}


def implicit_solve_statistics(duration: float = 10.0) -> tuple[float, int, int]:
    """Mean and max iterations of the implicit eq. (15) solve over a cc2 paper run, and the number of solves."""
    counts = []
    original = laws.implicit_fixed_time_feedback

    def counting(*args, **kwargs):
        u, iterations = original(*args, **kwargs)
        counts.append(iterations)
        return u, iterations

    laws.implicit_fixed_time_feedback = counting
    try:
        simulate(dataclasses.replace(paper_scenario("time_varying"), duration=duration), "paper", "cc2")
    finally:
        laws.implicit_fixed_time_feedback = original
    return statistics.fmean(counts), max(counts), len(counts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=50.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--presets", nargs="+", default=["paper"])
    parser.add_argument("--controllers", nargs="+", default=["cc2", "cc1", "adrc"])
    args = parser.parse_args()

    scenario = dataclasses.replace(paper_scenario("constant"), duration=args.duration)
    print(f"scenario paper_constant, {args.duration:g} s at {scenario.sample_time * 1e3:g} ms, "
          f"{args.repeats} repeats, medians")
    rows = []
    for preset in args.presets:
        for controller in args.controllers:
            walls, cpus = time_run(scenario, preset, controller, args.repeats)
            rows.append((preset, controller, statistics.median(walls), min(walls), max(walls), statistics.median(cpus)))
    fastest = min(r[2] for r in rows)
    print(f"{'preset':<24} {'controller':<6} {'median s':>9} {'min':>7} {'max':>7} {'sim s/wall s':>13} {'ratio':>6} "
          f"{'median CPU s':>13}")
    for preset, controller, med, lo, hi, cpu in rows:
        print(f"{preset:<24} {controller:<6} {med:9.2f} {lo:7.2f} {hi:7.2f} {args.duration / med:13.1f} "
              f"{med / fastest:6.2f} {cpu:13.2f}")
    print(f"load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    mean_it, max_it, solves = implicit_solve_statistics()
    print(f"implicit eq. (15) solve, cc2 paper time_varying 10 s: {mean_it:.2f} iterations on average, "
          f"max {max_it}, {solves} solves")
    print("per-sample costs (best of 3 timeit repeats, microseconds):")
    for name, micro in per_sample_breakdown().items():
        print(f"  {name:<34} {micro:7.2f}")


if __name__ == "__main__":
    main()
