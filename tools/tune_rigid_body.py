"""A better tuning for the ``rigid_body`` coupling (issue 15, part 6): measure, search, validate.

1. How much less accurate X and Y are on ``rigid_body`` than on ``paper`` with the shipped presets
   (adrc, cc1, cc2; constant and time-varying fault; 50 s; RMSE over t >= 5 s).
2. Per controller, :func:`quav_ftc.analysis.tuning.tune` on both paper fault cases (the cost is the
   worse of the two).
3. The tuned gains on the cases the search saw and on two it did not: no fault, and a held-out
   helix (radius 1 m at 0.8 rad/s, time-varying fault); every channel's RMSE before and after.

Writes ``tuning.json``, ``tuning.md``, ``pinned.json`` (the tuned presets' RMSE on a short run, which
tests/analysis/test_tuning.py reproduces from the .ssv files) and, per controller,
``rigid_body_tuned_<controller>.Controller.ssv`` (the tuned preset's every Controller FMU parameter,
on the ``rigid_body`` item, for ``quav-ftc build --parameter-set``) to ``--out`` (default
``results/tuning``). Rerun::

    python3 tools/tune_rigid_body.py                      # about 8 min of CPU time
    python3 tools/tune_rigid_body.py --controllers cc2 --evaluations 30

and, after a deliberate change, refresh the shipped sets (quav_ftc/data/parameter_sets; pinned.json in tests/analysis/data/tuning: adrc and cc1 from
the default run, cc2 from ``--controllers cc2 --evaluations 40 --tune-on-held-out``; docs/analysis.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from quav_ftc.analysis.tuning import (
    REPORTED,
    RIGID_BODY_SCALES,
    TIME_SCALES,
    preset_from_ssv,
    rmse_row,
    scaled_preset,
    tune,
)
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.cosim.ssp_files import ssv_text
from quav_ftc.fmus.parameters import controller_parameter_values

CASES = ("constant", "time_varying")
#: The held-out helix of the validation (the paper's: radius 0.5 m, 0.5 rad/s).
HELD_OUT_HELIX = {"radius": 1.0, "angular_rate": 0.8}
#: With --tune-on-held-out that helix joins the search and this one is held out instead.
SECOND_HELD_OUT_HELIX = {"radius": 1.5, "angular_rate": 0.6}
#: The short run whose RMSE the tests reproduce from the shipped .ssv files.
PIN_CASE, PIN_DURATION = "constant", 8.0
CONTROLLERS = ("adrc", "cc1", "cc2")


def ssv_values(preset) -> dict:
    """Every Controller FMU parameter of ``preset``, on top of the ``rigid_body`` preset item (its choices)."""
    return {**controller_parameter_values(preset), "preset": controller_parameter_values("rigid_body")["preset"]}


def pin_runs(out: Path, controllers) -> dict:
    """``{controller: {"ssv", "case", "duration_s", "rmse": {channel: value}}}`` from the .ssv files in ``out``."""
    scenario = dataclasses.replace(paper_scenario(PIN_CASE), duration=PIN_DURATION)
    pinned = {}
    for controller in controllers:
        ssv = f"rigid_body_tuned_{controller}.Controller.ssv"
        pinned[controller] = {"ssv": ssv, "case": PIN_CASE, "duration_s": PIN_DURATION,
                              "rmse": rmse_row(scenario, preset_from_ssv(out / ssv), controller)}
    return pinned


def _fmt(value) -> str:
    return "-" if value is None else f"{value:.3g}"


def markdown(report: dict) -> str:
    base = report["base"]
    lines = [f"# {base} tuning", "", f"## Shipped presets: X/Y RMSE [m], {base} against paper", "",
             f"| controller | case | X paper | X {base} | ratio | Y paper | Y {base} | ratio |",
             "|---|---|---|---|---|---|---|---|"]
    for row in report["shipped"]:
        p, r = row["paper"], row["base"]
        lines.append(f"| {row['controller']} | {row['case']} | {_fmt(p['X'])} | {_fmt(r['X'])} | "
                     f"{r['X'] / p['X']:.3g} | {_fmt(p['Y'])} | {_fmt(r['Y'])} | {r['Y'] / p['Y']:.3g} |")
    lines += ["", "## Search", "", "| controller | evaluations | scales before (" + ", ".join(TIME_SCALES)
              + ") | scales after | cost before [m] | cost after [m] | optimiser |", "|---|---|---|---|---|---|---|"]
    for controller, entry in report["tuned"].items():
        before, after = (", ".join(f"{s:.3g}" for s in entry[k]["scales"]) for k in ("baseline", "best"))
        costs = f"{entry['baseline']['cost']:.4g} | {entry['best']['cost']:.4g}"
        lines.append(f"| {controller} | {entry['evaluations']} | {before} | {after} | {costs} | {entry['message']} |")
    lines += ["", f"## RMSE per channel before / after (m, rad), {report['duration_s']:g} s, t >= 5 s", "",
              "| controller | case | status | " + " | ".join(f"{c} before | {c} after" for c in REPORTED) + " |",
              "|---|---|---|" + "---|---|" * len(REPORTED)]
    for controller, entry in report["tuned"].items():
        for case in entry["validation"]:
            before, after = entry["validation"][case]["before"], entry["validation"][case]["after"]
            status = after["status"] if after["status"] != "ok" else "ok"
            lines.append(f"| {controller} | {case} | {status} | "
                         + " | ".join(f"{_fmt(before.get(c))} | {_fmt(after.get(c))}" for c in REPORTED) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/tuning"))
    parser.add_argument("--controllers", nargs="+", choices=CONTROLLERS, default=list(CONTROLLERS))
    parser.add_argument("--evaluations", type=int, default=60, help="runs per search (default 60)")
    parser.add_argument("--duration", type=float, default=50.0)
    parser.add_argument("--base", choices=("rigid_body", "rotors"), default="rigid_body",
                        help="the preset tuned (rotors: the rotor-level plant; it has no Plant FMU, so no .ssv)")
    parser.add_argument("--tune-on-held-out", action="store_true",
                        help=f"also search on the held-out helix {HELD_OUT_HELIX}; validate on {SECOND_HELD_OUT_HELIX}")
    args = parser.parse_args()
    scenarios = {case: dataclasses.replace(paper_scenario(case), duration=args.duration) for case in CASES}
    tv = scenarios["time_varying"]
    validation_scenarios = {
        "none": dataclasses.replace(paper_scenario("none"), duration=args.duration), **scenarios,
        "held_out_helix_time_varying": dataclasses.replace(
            tv, name="held_out_helix", reference_spec=dataclasses.replace(tv.reference_spec, **HELD_OUT_HELIX))}
    searched = list(scenarios.values())
    if args.tune_on_held_out:
        searched.append(validation_scenarios["held_out_helix_time_varying"])
        validation_scenarios["second_held_out_helix_time_varying"] = dataclasses.replace(
            tv, name="second_held_out_helix",
            reference_spec=dataclasses.replace(tv.reference_spec, **SECOND_HELD_OUT_HELIX))
    shipped = [{"controller": c, "case": case, "paper": rmse_row(s, "paper", c),
                "base": rmse_row(s, args.base, c)} for c in args.controllers for case, s in scenarios.items()]
    tuned = {}
    args.out.mkdir(parents=True, exist_ok=True)
    for controller in args.controllers:
        search = tune(controller, searched, max_evaluations=args.evaluations, base=args.base)
        best = scaled_preset(search["best"].scales, name=f"{args.base}_tuned_{controller}", base=args.base)
        validation = {case: {"before": rmse_row(s, scaled_preset(RIGID_BODY_SCALES, base=args.base), controller),
                             "after": rmse_row(s, best, controller)} for case, s in validation_scenarios.items()}
        tuned[controller] = {"baseline": dataclasses.asdict(search["baseline"]),
                             "best": dataclasses.asdict(search["best"]), "evaluations": len(search["evaluations"]),
                             "chatter_limit": search["chatter_limit"],
                             "message": search["message"], "validation": validation,
                             "history": [dataclasses.asdict(e) for e in search["evaluations"]]}
        if args.base == "rigid_body":
            text = ssv_text(best.name, ssv_values(best), best.description)
            (args.out / f"{best.name}.Controller.ssv").write_text(text)
        print(controller, search["best"], flush=True)
    report = {"schema": "quav-ftc-tuning/1", "base": args.base, "duration_s": args.duration, "time_scales": TIME_SCALES,
              "shipped": shipped, "tuned": tuned}
    (args.out / "tuning.json").write_text(json.dumps(report, indent=1))
    if args.base == "rigid_body":
        (args.out / "pinned.json").write_text(json.dumps(pin_runs(args.out, args.controllers), indent=1))
    (args.out / "tuning.md").write_text(markdown(report))
    print(markdown(report))


if __name__ == "__main__":
    main()
