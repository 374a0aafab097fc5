"""The measurements behind docs/core.md (not timings): closure/discretisation comparison and preset stability.

    python3 benchmarks/core_measurements.py discretisation   # cc2 at 1 ms, literal vs implicit, side by side
    python3 benchmarks/core_measurements.py presets          # adrc/cc1/cc2 x fault cases on paper and rigid_body
    python3 benchmarks/core_measurements.py attitude         # cc2: TD vs zero attitude-reference derivatives
    python3 benchmarks/core_measurements.py tv-profile       # paper cc2: where in time the input varies

Both run the full paper scenarios (50 s, 1 ms; ``--duration`` shortens them) and print markdown
tables. Metrics, per channel, over t >= ``--skip`` s (default 2 s, after the initial transient):
tracking RMSE, max |U| of the channel's applied input and its total variation per second
(sum |U_k+1 - U_k| / time, the chattering index of the metrics module).
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.simulator import simulate

CHANNEL_COLUMNS = {"X": (0, 1), "Y": (1, 2), "Z": (2, 3), "theta": (3, 4), "phi": (4, 5), "psi": (5, 6)}


def summarise(result, skip: float) -> dict:
    late = result.t >= skip
    out = {"status": result.status if result.status == "ok" else f"{result.status} ({result.message})"}
    if late.sum() < 2:
        return out
    span = result.t[late][-1] - result.t[late][0]
    for channel, (state_col, control_col) in CHANNEL_COLUMNS.items():
        error = result.state[late, state_col] - result.reference[late, state_col]
        u = result.control[late, control_col]
        out[channel] = (float(np.sqrt(np.mean(error**2))), float(np.abs(u).max()), float(np.abs(np.diff(u)).sum() / span))
    return out


def print_table(rows, channels) -> None:
    header = "| run | status | " + " | ".join(f"{c} rmse | {c} max\\|U\\| | {c} TV/s" for c in channels) + " |"
    print(header)
    print("|" + "---|" * (2 + 3 * len(channels)))
    for label, summary in rows:
        cells = []
        for c in channels:
            if c in summary:
                rmse, umax, tv = summary[c]
                cells += [f"{rmse:.2e}", f"{umax:.3g}", f"{tv:.3g}"]
            else:
                cells += ["-", "-", "-"]
        print(f"| {label} | {summary['status']} | " + " | ".join(cells) + " |")


def discretisation(args) -> None:
    presets = [
        "paper", "paper_explicit",
        "paper_unit_b0", "paper_unit_b0_explicit",
        "paper_input_gain", "paper_input_gain_explicit",
    ]
    for case in args.cases:
        scenario = dataclasses.replace(paper_scenario(case), duration=args.duration)
        rows = [(f"{p} cc2", summarise(simulate(scenario, p, "cc2"), args.skip)) for p in presets]
        print(f"\n### cc2, fault case {case}, {args.duration:g} s at 1 ms, metrics over t >= {args.skip:g} s\n")
        print_table(rows, ("X", "Z", "theta", "psi"))


def attitude(args) -> None:
    paper = get_preset("paper")
    variants = [("paper cc2 (TD attitude reference)", paper),
                ("paper cc2 (zero derivatives)", dataclasses.replace(paper, attitude_reference="zero"))]
    for case in args.cases:
        scenario = dataclasses.replace(paper_scenario(case), duration=args.duration)
        rows = [(label, summarise(simulate(scenario, preset, "cc2"), args.skip)) for label, preset in variants]
        print(f"\n### attitude reference derivatives, fault case {case}, {args.duration:g} s, t >= {args.skip:g} s\n")
        print_table(rows, ("X", "theta", "phi"))


def tv_profile(args) -> None:
    for case in args.cases:
        scenario = dataclasses.replace(paper_scenario(case), duration=args.duration)
        result = simulate(scenario, "paper", "cc2")
        print(f"\n### paper cc2, fault case {case}: total variation of the applied input per second\n")
        seconds = int(result.t[-1])
        for channel in ("X", "theta"):
            u = result.control[:, CHANNEL_COLUMNS[channel][1]]
            steps = np.abs(np.diff(u))
            per_second = [steps[int(round(k / result.meta["sample_time"])):int(round((k + 1) / result.meta["sample_time"]))].sum()
                          for k in range(seconds)]
            print(f"{channel}: " + " ".join(f"{v:.3g}" for v in per_second))
            late = result.t >= args.skip
            k = int(np.argmax(np.abs(u[late])))
            print(f"{channel}: max |U| over t >= {args.skip:g} s is {abs(u[late][k]):.3g} at t = {result.t[late][k]:.3f} s")


def presets(args) -> None:
    for preset in ("paper", "rigid_body"):
        rows = []
        for case in args.cases:
            scenario = dataclasses.replace(paper_scenario(case), duration=args.duration)
            for controller in ("adrc", "cc1", "cc2"):
                rows.append((f"{controller} {case}", summarise(simulate(scenario, preset, controller), args.skip)))
        print(f"\n### preset {preset}, {args.duration:g} s at 1 ms, metrics over t >= {args.skip:g} s\n")
        print_table(rows, ("X", "Y", "Z", "psi"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("discretisation", "presets", "attitude", "tv-profile"))
    parser.add_argument("--duration", type=float, default=50.0)
    parser.add_argument("--skip", type=float, default=2.0)
    parser.add_argument("--cases", nargs="+", default=None)
    args = parser.parse_args()
    if args.cases is None:
        args.cases = ["constant", "time_varying"] if args.what == "presets" else ["time_varying"]
    {"discretisation": discretisation, "presets": presets, "attitude": attitude, "tv-profile": tv_profile}[args.what](args)


if __name__ == "__main__":
    main()
