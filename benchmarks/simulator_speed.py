"""Wall time of the reference simulator: one full paper scenario (default 50 s at 1 ms).

Runs ``simulate`` for each controller (and, with ``--presets``, each preset) several times, each
run in a fresh interpreter, and prints the median wall time, simulated seconds per wall second,
the ratio to the fastest configuration and the median process CPU time (closer to the unloaded
wall time on a shared machine), plus a breakdown of one cc2 sample (plant RK4 step, one ESO
update, one implicit and one explicit eq. (15) evaluation) measured with timeit. The machine is
shared: read medians, not single runs.

``--baseline DIR`` times the code in DIR (e.g. a ``git worktree`` of an older commit) in the
same invocation, alternating its runs with this checkout's, and prints both medians and their
ratio, so both see the same load.

    python3 benchmarks/simulator_speed.py                 # 50 s, 3 repeats, paper preset
    python3 benchmarks/simulator_speed.py --repeats 5 --presets paper rigid_body paper_explicit
    git worktree add /tmp/quav-old <commit> && python3 benchmarks/simulator_speed.py --repeats 5 --baseline /tmp/quav-old
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import subprocess
import sys
import tempfile
import timeit
from pathlib import Path

import numpy as np

from quav_ftc.core import laws
from quav_ftc.core.laws import FixedTimeFeedback
from quav_ftc.core.observers import FixedTimeESO
from quav_ftc.core.params import FixedTimeFeedbackGains
from quav_ftc.core.plant import Plant
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.simulator import simulate

REPOSITORY = Path(__file__).resolve().parents[1]

#: The result arrays compared between the current code and ``--baseline``.
RESULT_ARRAYS = ("state", "control", "reference", "eso", "total_disturbance")

#: One timed run in a fresh interpreter: argv = preset, controller, duration and optionally an
#: .npz path for the result arrays; prints one JSON line. A 0.1 s run first, so imports and
#: first-call costs stay out of the timing.
_ONE_RUN = """
import dataclasses, json, sys, time
import numpy as np
import quav_ftc
try:
    from quav_ftc.core.scenario_file import paper_scenario
except ImportError:   # a --baseline from before the layout of issue 10
    from quav_ftc.core.scenario import paper_scenario
from quav_ftc.core.simulator import simulate
preset, controller, duration = sys.argv[1], sys.argv[2], float(sys.argv[3])
scenario = dataclasses.replace(paper_scenario("constant"), duration=duration)
simulate(dataclasses.replace(scenario, duration=0.1), preset, controller)
started, cpu_started = time.perf_counter(), time.process_time()
result = simulate(scenario, preset, controller)
wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
if len(sys.argv) > 4:
    np.savez(sys.argv[4], **{name: getattr(result, name) for name in %r})
print(json.dumps({"wall": wall, "cpu": cpu, "status": result.status, "message": result.message,
                  "package": quav_ftc.__file__}))
""" % (RESULT_ARRAYS,)


def time_one_run(code_root: Path, preset: str, controller: str, duration: float,
                 save_to: Path | None = None) -> tuple[float, float]:
    """Wall and process-CPU seconds of one run of the code under ``code_root`` (CPU time is less
    sensitive to a shared machine); ``save_to``: write the result arrays there (.npz)."""
    env = dict(os.environ, PYTHONPATH=str(code_root))
    extra = [str(save_to)] if save_to is not None else []
    # -P: no current directory in front of PYTHONPATH (run from a checkout, it would win).
    done = subprocess.run([sys.executable, "-P", "-c", _ONE_RUN, preset, controller, str(duration), *extra],
                          env=env, cwd=code_root, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"timing run under {code_root} failed:\n{done.stderr}")
    run = json.loads(done.stdout.strip().splitlines()[-1])
    if not Path(run["package"]).resolve().is_relative_to(code_root.resolve()):
        raise RuntimeError(f"timing run under {code_root} imported quav_ftc from {run['package']}")
    if run["status"] != "ok":
        print(f"  note: {code_root} {preset}/{controller} {run['status']}: {run['message']}")
    return run["wall"], run["cpu"]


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


def compare_results(current: Path, baseline: Path) -> str:
    """``identical`` when every array of :data:`RESULT_ARRAYS` is equal element for element, else
    the largest absolute difference per differing array."""
    with np.load(current) as a, np.load(baseline) as b:
        differing = []
        for name in RESULT_ARRAYS:
            x, y = a[name], b[name]
            if x.shape != y.shape:
                differing.append(f"{name} shape {x.shape} against {y.shape}")
            elif not np.array_equal(x, y):
                differing.append(f"{name} max |difference| {np.max(np.abs(x - y)):.3g}")
    return "identical" if not differing else "; ".join(differing)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=50.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--presets", nargs="+", default=["paper"])
    parser.add_argument("--controllers", nargs="+", default=["cc2", "cc1", "adrc"])
    parser.add_argument("--baseline", type=Path, help="another checkout (e.g. a git worktree) timed alongside")
    args = parser.parse_args()
    if args.baseline is not None and not (args.baseline / "quav_ftc" / "core" / "simulator.py").is_file():
        parser.error(f"--baseline {args.baseline}: no quav_ftc/core/simulator.py there")

    codes = {"current": REPOSITORY} | ({"baseline": args.baseline} if args.baseline is not None else {})
    print(f"scenario paper_constant, {args.duration:g} s at 1 ms, {args.repeats} repeats, medians; "
          f"code: " + ", ".join(f"{label} {root}" for label, root in codes.items()))
    print(f"load average at the start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    configs = [(preset, controller) for preset in args.presets for controller in args.controllers]
    walls = {(label, c): [] for label in codes for c in configs}
    cpus = {(label, c): [] for label in codes for c in configs}
    # Repeat-major and alternating between the codes, so a load change hits all of them alike.
    # The first repeat of each configuration also saves its results, to compare the codes.
    with tempfile.TemporaryDirectory() as scratch:
        for repeat in range(args.repeats):
            for config in configs:
                for label, root in codes.items():
                    save_to = Path(scratch, f"{label}-{config[0]}-{config[1]}.npz") if repeat == 0 else None
                    wall, cpu = time_one_run(root, *config, args.duration, save_to)
                    walls[label, config].append(wall)
                    cpus[label, config].append(cpu)
        if args.baseline is not None:
            for preset, controller in configs:
                print(f"results {preset}/{controller}, current against baseline: "
                      + compare_results(Path(scratch, f"current-{preset}-{controller}.npz"),
                                        Path(scratch, f"baseline-{preset}-{controller}.npz")))
    median = {key: statistics.median(v) for key, v in walls.items()}
    fastest = min(median[("current", c)] for c in configs)
    print(f"{'code':<9} {'preset':<24} {'controller':<6} {'median s':>9} {'min':>7} {'max':>7} {'sim s/wall s':>13} "
          f"{'ratio':>6} {'median CPU s':>13}")
    for config in configs:
        for label in codes:
            w = walls[label, config]
            print(f"{label:<9} {config[0]:<24} {config[1]:<6} {median[label, config]:9.2f} {min(w):7.2f} {max(w):7.2f} "
                  f"{args.duration / median[label, config]:13.1f} {median[label, config] / fastest:6.2f} "
                  f"{statistics.median(cpus[label, config]):13.2f}")
    if args.baseline is not None:
        print("current / baseline median wall: " + ", ".join(
            f"{p}/{c} {median['current', (p, c)] / median['baseline', (p, c)]:.2f}" for p, c in configs))
    print(f"load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    mean_it, max_it, solves = implicit_solve_statistics()
    print(f"implicit eq. (15) solve, cc2 paper time_varying 10 s: {mean_it:.2f} iterations on average, "
          f"max {max_it}, {solves} solves")
    print("per-sample costs of the current code (best of 3 timeit repeats, microseconds):")
    for name, micro in per_sample_breakdown().items():
        print(f"  {name:<34} {micro:7.2f}")


if __name__ == "__main__":
    main()
