"""Speed of the co-simulation: core reference simulator vs our FMPy master vs FMPy's simulate_ssp.

One paper scenario (default: cc2, constant fault, 50 s at 1 ms), the three side by side in each
round (interleaved, so machine noise hits all three alike); medians over the rounds and ratios.
Each time is the whole call a user makes: the reference's ``simulate``, our
``CoSimulation(...)`` + ``run`` (instantiation, initialisation, step loop), ``simulate_ssp``.
Our step loop alone is reported too, and the master's own share of it: on a toy loop of three
trivial Python-slave FMUs (tests/cosim/slaves), our step loop against the bare
``fmi2SetReal``/``fmi2DoStep``/``fmi2GetReal`` calls of the same FMUs with no exchange and no
recording (``--overhead-steps``).

Run::

    python3 benchmarks/cosim_speed.py                # 3 rounds, 50 s scenario (about 5 minutes)
    python3 benchmarks/cosim_speed.py --quick        # 1 round, 5 s scenario
    python3 benchmarks/cosim_speed.py --controller adrc --rounds 5
    python3 benchmarks/cosim_speed.py --baseline-ssp OLD.ssp   # + our master on another archive, same rounds

``--baseline-ssp`` times our master on a second archive (e.g. built from an earlier ``fmu_src/``
with the same core and wrapper) within the same rounds, so a change of the FMUs is measured side
by side under the same load.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--duration", type=float, default=50.0, help="scenario length [s]")
    parser.add_argument("--controller", default="cc2", choices=("adrc", "cc1", "cc2"))
    parser.add_argument("--quick", action="store_true", help="1 round of a 5 s scenario")
    parser.add_argument("--ssp", type=Path, default=None, help="an archive of quav-ftc build (default: build one)")
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    parser.add_argument("--baseline-ssp", type=Path, default=None,
                        help="also time our master on this archive in every round (side-by-side comparison)")
    parser.add_argument("--overhead-steps", type=int, default=20000, help="steps of the toy-loop overhead measurement")
    args = parser.parse_args(argv)
    if args.quick:
        args.rounds, args.duration = 1, 5.0

    from fmpy.ssp.simulation import simulate_ssp

    from quav_ftc.core.scenario_file import paper_scenario
    from quav_ftc.core.simulator import simulate
    from quav_ftc.cosim.master import CoSimulation
    from quav_ftc.system.archive import default_ssp
    from quav_ftc.system.engines import fmpy_parameter_set

    ssp = args.ssp or default_ssp()
    scenario = dataclasses.replace(paper_scenario("constant"), duration=args.duration)
    fmpy_parameters = fmpy_parameter_set(ssp)
    sets = [args.controller]
    times = {"reference simulator": [], "our FMPy master": [], "our step loop only": [], "fmpy simulate_ssp": []}
    if args.baseline_ssp:
        times.update({"baseline archive: our FMPy master": [], "baseline archive: our step loop only": []})
    for round_ in range(args.rounds):
        started = time.perf_counter()
        reference = simulate(scenario, "paper", args.controller)
        times["reference simulator"].append(time.perf_counter() - started)

        started = time.perf_counter()
        with CoSimulation(ssp, sets) as cosim:
            run = cosim.run(stop_time=args.duration)
        times["our FMPy master"].append(time.perf_counter() - started)
        times["our step loop only"].append(run.meta["wall_time_s"])

        if args.baseline_ssp:
            started = time.perf_counter()
            with CoSimulation(args.baseline_ssp, sets) as cosim:
                baseline = cosim.run(stop_time=args.duration)
            times["baseline archive: our FMPy master"].append(time.perf_counter() - started)
            times["baseline archive: our step loop only"].append(baseline.meta["wall_time_s"])

        if args.controller == "cc2":  # simulate_ssp runs the set the SSD binds, whose controller is cc2
            started = time.perf_counter()
            simulate_ssp(str(ssp), stop_time=args.duration, step_size=1e-3, parameter_set=fmpy_parameters)
            times["fmpy simulate_ssp"].append(time.perf_counter() - started)
        print(f"round {round_ + 1}/{args.rounds}: " + ", ".join(f"{k} {v[-1]:.2f} s" for k, v in times.items() if v),
              file=sys.stderr)
        assert reference.status == run.status == "ok"

    medians = {name: statistics.median(values) for name, values in times.items() if values}
    base = medians["reference simulator"]
    steps = int(round(args.duration / 1e-3))
    print(f"\n{args.controller}, paper constant-fault scenario, {args.duration:g} s at 1 ms ({steps} steps), "
          f"medians of {args.rounds} round(s):\n")
    print("| run | median wall [s] | per step [us] | ratio to reference simulator |")
    print("|---|---|---|---|")
    for name, value in medians.items():
        print(f"| {name} | {value:.2f} | {1e6 * value / steps:.0f} | {value / base:.2f} |")
    # the load of a shared machine moves between rounds: the ratio within each round is the robust number
    print("\nmedian over the rounds of the ratio within each round (to the reference simulator): " + ", ".join(
        f"{name} {statistics.median(v / r for v, r in zip(values, times['reference simulator'])):.2f}"
        for name, values in times.items() if values and name != "reference simulator"))
    if args.baseline_ssp:
        within = [ours / baseline for ours, baseline in
                  zip(times["our step loop only"], times["baseline archive: our step loop only"])]
        print(f"\nour step loop / baseline archive's, median of the per-round ratios: {statistics.median(within):.3f} "
              f"(rounds: {', '.join(f'{r:.3f}' for r in within)})")
    if "fmpy simulate_ssp" in medians:
        print(f"\nour master / simulate_ssp: {medians['our FMPy master'] / medians['fmpy simulate_ssp']:.2f}")
    inside = time_inside_fmus(ssp, sets, min(args.duration, 10.0))
    print("\ntime inside each FMU's fmi2DoStep in our master (us/step, "
          f"{min(args.duration, 10.0):g} s run): " + ", ".join(f"{k} {v:.0f}" for k, v in inside.items()))
    overhead = master_overhead(args.overhead_steps, args.rounds)
    print(f"\nmaster's own cost on three trivial FMUs ({args.overhead_steps} steps, medians): step loop "
          f"{overhead['loop_us']:.1f} us/step, bare FMI calls {overhead['bare_us']:.1f} us/step, "
          f"difference {overhead['loop_us'] - overhead['bare_us']:.1f} us/step")
    if args.json:
        args.json.write_text(json.dumps({"controller": args.controller, "duration": args.duration, "rounds": args.rounds,
                                         "times": times, "medians": medians, "toy_overhead_us": overhead},
                                        indent=1) + "\n")
    return 0


def time_inside_fmus(ssp, sets, duration: float) -> dict:
    """us/step spent inside each component's fmi2DoStep, and the whole step loop, in one run."""
    from quav_ftc.cosim.master import CoSimulation

    spent = {}
    with CoSimulation(ssp, sets) as cosim:
        for name, component in cosim.components.items():
            spent[name] = 0.0

            def timed(*arguments, do_step=component.do_step, name=name, clock=time.perf_counter):
                started = clock()
                status = do_step(*arguments)  # fmi2DoStep's or fmi3DoStep's arguments
                spent[name] += clock() - started
                return status

            component.do_step = timed
        run = cosim.run(stop_time=duration)
    steps = run.meta["steps"]
    return {**{name: 1e6 * value / steps for name, value in spent.items()},
            "whole step loop": 1e6 * run.meta["wall_time_s"] / steps}


def master_overhead(steps: int, rounds: int) -> dict:
    """Median us/step of our loop and of the bare FMI calls on the toy loop (module docstring)."""
    import ctypes
    import tempfile

    from pyfmu_build import build_fmu
    from quav_ftc.cosim.master import CoSimulation

    tests = Path(__file__).resolve().parents[1] / "tests" / "cosim"
    sys.path.insert(0, str(tests))
    from toy_system import TOY_SLAVES, make_toy_ssp

    folder = Path(tempfile.mkdtemp(prefix="quav-toy-"))
    fmus = {name: build_fmu(tests / "slaves" / f"{stem}.py", folder) for name, stem in TOY_SLAVES.items()}
    ssp = make_toy_ssp(folder / "toy.ssp", fmus)
    h, loop, bare = 1e-3, [], []
    for _ in range(max(rounds, 3)):
        with CoSimulation(ssp) as cosim:
            loop.append(cosim.run(stop_time=steps * h, step_size=h).meta["wall_time_s"])
        with CoSimulation(ssp) as cosim:
            cosim.initialise()
            t_c, h_c = ctypes.c_double(), ctypes.c_double(h)  # the calls take ctypes arguments only
            # the master's prebuilt argument tuples (its _plan: component, gather, inputs, set and get arguments)
            calls = [(p[0].set_real, p[3], p[0].do_step, p[0].step_arguments(t_c, h_c), p[0].get_real, p[4])
                     for p in (cosim._plan[name] for name in cosim.order)]
            started = time.perf_counter()
            for k in range(steps):
                t_c.value = k * h
                for set_real, set_args, do_step, step_args, get_real, get_args in calls:
                    if set_args is not None:
                        set_real(*set_args)
                    do_step(*step_args)
                    get_real(*get_args)
            bare.append(time.perf_counter() - started)
    return {"loop_us": 1e6 * statistics.median(loop) / steps, "bare_us": 1e6 * statistics.median(bare) / steps}


if __name__ == "__main__":
    sys.exit(main())
