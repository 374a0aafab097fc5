"""The fixed-time claim measured: ESO convergence time against the initial estimation error (issue 15, part 5).

Writes ``eso_convergence.json``, ``eso_convergence.md`` and ``convergence_time_vs_e0.png`` to ``--out``
(default ``results/eso_convergence``); docs/analysis.md ("The fixed-time claim measured") quotes them.
What is measured and how: :mod:`quav_ftc.analysis.eso_convergence`; the theory:
:mod:`quav_ftc.analysis.fixed_time_bounds`. Rerun::

    python3 tools/eso_convergence.py                 # about 6 min of CPU time
    python3 tools/eso_convergence.py --no-plot --high 3

Settings (stated in the report): Table 1's ESO (eq. 11) against the linear ESO with the same B0 and
wo = 12; open loop on :class:`~quav_ftc.analysis.eso_convergence.KnownChannel` for 10 s at 1 ms and at
0.1 ms (10 Euler sub-steps: the continuous-time behaviour); closed loop on the ``paper`` preset,
channel X, cc1 (fixed-time ESO) against adrc (linear ESO) with the same ADRC law, the paper scenario's
helix for 10 s from a state on the reference (no disturbance before 10 s, no fault), at 1 ms and at
0.1 ms without drag (KF = 0: nothing but the sampling drives the ESO error). Every setting is timed to
the bands of the first (2 x the larger steady error of the two observers in open loop at 1 ms, plus
a floor) or to its own where those are wider, so the times compare across settings.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from quav_ftc.analysis import eso_convergence as ec
from quav_ftc.analysis.fixed_time_bounds import first_row_bounds, tail_exponent, theorem_conditions
from quav_ftc.core.params import FixedTimeESOGains, LinearESOGains
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario import InitialState
from quav_ftc.core.scenario_file import paper_scenario

DURATION = 10.0
#: The growth models are fitted over e0 >= this (below it the band, not the observer, sets the time).
FIT_FROM = 1.0


def open_loop(substeps: int):
    observers = ec.default_observers(substeps=substeps)
    channel = ec.KnownChannel()

    def run(name, e0, component):
        return ec.open_loop_errors(observers[name], channel, e0, component, duration=DURATION)
    return run, tuple(observers)


def closed_loop(sample_time: float = 1e-3, drag: bool = True):
    """cc1 against adrc on channel X of the ``paper`` preset, from a state on the helix."""
    preset = get_preset("paper")
    if not drag:
        # KF = 0: the X channel's total disturbance is then exactly 0 (no F before 10 s), so only the
        # sampling can drive the ESO error; with drag it is -KF/M times the velocity, which the wrong
        # estimate itself makes grow with e0.
        preset = dataclasses.replace(preset, plant=dataclasses.replace(preset.plant, KF=0.0))
    helix = paper_scenario("none").reference_spec
    on_reference = InitialState(position_m=(helix.radius, 0.0, helix.z0), attitude_deg=(0.0, 0.0, helix.psi_deg),
                                velocity_m_s=(0.0, helix.radius * helix.angular_rate, helix.climb_rate))
    scenario = dataclasses.replace(paper_scenario("none"), duration=DURATION, initial=on_reference,
                                   sample_time=sample_time)

    def run(name, e0, component):
        return ec.closed_loop_errors(name, preset, scenario, "X", e0, component)
    return run, ("cc1", "adrc")


def sampling_mismatch(e0: float = 1.0, duration: float = 1.0) -> dict:
    """Why the closed loop differs: max |E_closed - Ad^k E0 - E_unperturbed| of adrc's linear ESO, KF = 0.

    Without drag and disturbance the X channel's true total disturbance is 0, and a linear ESO's error
    would be exactly ``Ad^k E0`` plus the unperturbed run's, if the forward-Euler ESO matched the
    zero-order-held plant. It does not: per step the plant's position gains ``dt^2 u / 2``, which the
    ESO does not model, and in closed loop ``u`` grows with ``e0``. The deviation scales with dt.
    """
    out = {}
    for dt in (1e-3, 1e-4):
        run, _ = closed_loop(dt, drag=False)
        _, reference = run("adrc", 0.0, "output")
        _, error = run("adrc", e0, "output")
        ad, _ = ec.make_observer("linear", LinearESOGains(wo=12.0)).discrete_matrices(dt)
        n = int(round(duration / dt))
        autonomous = np.empty((n, 3))
        e = np.array([e0, 0.0, 0.0])
        for k in range(n):
            autonomous[k], e = e, ad @ e
        out[f"{dt:g}"] = np.max(np.abs(error[:n] - autonomous - reference[:n]), axis=0).tolist()
    return out


def _fmt(value) -> str:
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else f"{value:.3g}"


def markdown(report: dict) -> str:
    lines = ["# ESO convergence time against the initial estimation error", ""]
    b = report["theory"]
    lines += [f"Scalar bounds of eq. (11)'s first row (M1 = N1 = 36, A = 0.9, B = 1.2): Polyakov "
              f"{b['first_row']['polyakov_s']:.4g} s, least {b['first_row']['least_s']:.4g} s. "
              f"Theorem conditions: {b['conditions']}. Tail exponents d predicted by bi-limit homogeneity: "
              + ", ".join(f"{c} {v:.3g}" for c, v in b["tail_exponent"].items()) + ".", ""]
    lines += ["Sampling mismatch (adrc, closed loop, KF = 0, e0 = 1 on the output, first 1 s): max deviation of "
              "the ESO error from the autonomous linear error (output, rate, disturbance): "
              + "; ".join(f"dt = {dt} s: " + ", ".join(f"{v:.3g}" for v in dev)
                          for dt, dev in report["sampling_mismatch"].items()) + ".", ""]
    e0 = report["e0"]
    for setting, data in report["settings"].items():
        for component, entry in data.items():
            names = list(entry["times_s"])
            lines += [f"## {setting}, initial error on the {component} estimate", "",
                      "bands (output, rate, disturbance): " + ", ".join(f"{v:.3g}" for v in entry["bands"])
                      + " (this setting's own steady bands: " + ", ".join(f"{v:.3g}" for v in entry["own_steady_bands"])
                      + ")"
                      + "; at e0 = 0: " + ", ".join(f"{n} {_fmt(entry['baseline_s'][n])} s" for n in names), "",
                      "| e0 | " + " | ".join(f"T {n} [s]" for n in names) + " |",
                      "|---|" + "---|" * len(names)]
            for k, value in enumerate(e0):
                lines.append(f"| {value:.3g} | " + " | ".join(_fmt(entry["times_s"][n][k]) for n in names) + " |")
            lines += ["", "| decades | " + " | ".join(f"dT/dlog10 e0 {n} [s]" for n in names) + " |",
                      "|---|" + "---|" * len(names)]
            for span, slopes in entry["slopes_per_decade"].items():
                lines.append(f"| {span} | " + " | ".join(_fmt(slopes[n]) for n in names) + " |")
            lines += ["", f"| fit over e0 >= {FIT_FROM:g} | T = a + b log10 e0: b [s], rms [s] | "
                      "T = T_inf - C e0^-d: T_inf [s], d, rms [s] |", "|---|---|---|"]
            for name, fit in entry["fits"].items():
                lg, sat = fit["logarithmic"], fit["saturating"]
                log_text = "-" if lg is None else f"{lg['b']:.3g}, {lg['rms_s']:.2g}"
                sat_text = "-" if sat is None else f"{sat['T_inf']:.3g}, {sat['d']:.2g}, {sat['rms_s']:.2g}"
                lines.append(f"| {name} | {log_text} | {sat_text} |")
            lines.append("")
    return "\n".join(lines) + "\n"


def mean_slopes(e0, times: dict, spans) -> dict:
    """Average ``dT/dlog10(e0)`` over each ``(low, high)`` decade span (``None`` if an end is missing)."""
    out = {}
    logs = np.log10(e0)
    for low, high in spans:
        i, j = int(np.argmin(np.abs(logs - low))), int(np.argmin(np.abs(logs - high)))
        out[f"1e{low}..1e{high}"] = {n: (None if v[i] is None or v[j] is None else (v[j] - v[i]) / (high - low))
                                     for n, v in times.items()}
    return out


def plot(report: dict, path: Path) -> None:
    settings = report["settings"]
    figure = Figure(figsize=(4 * len(settings), 7))
    axes = figure.subplots(2, len(settings), squeeze=False, sharex=True)
    for column, (setting, data) in enumerate(settings.items()):
        for row, (component, entry) in enumerate(data.items()):
            ax = axes[row][column]
            for name, times in entry["times_s"].items():
                y = [np.nan if v is None else v for v in times]
                ax.semilogx(report["e0"], y, "o-", ms=3, label=name)
            ax.set_title(f"{setting}: e0 on {component}", fontsize=9)
            ax.grid(True, which="both", alpha=0.3)
            ax.set_xlabel("initial estimation error e0")
            ax.set_ylabel("convergence time [s]")
            ax.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=90)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/eso_convergence"))
    parser.add_argument("--low", type=int, default=-3, help="smallest e0 exponent (default -3)")
    parser.add_argument("--high", type=int, default=6, help="largest e0 exponent (default 6)")
    parser.add_argument("--band-factor", type=float, default=2.0, help="band = factor x steady error + floor")
    parser.add_argument("--no-plot", action="store_true")
    args = parser.parse_args()
    e0 = ec.initial_errors(args.low, args.high)
    spans = [(lo, lo + 3) for lo in range(args.low, args.high - 2, 3)]
    runs = {"open loop, 1 ms": open_loop(1), "open loop, 0.1 ms": open_loop(10), "closed loop X, paper": closed_loop(),
            "closed loop X, paper, 0.1 ms, KF = 0": closed_loop(1e-4, drag=False)}
    settings = {}
    bands = None  # the first setting's own bands serve every setting: one accuracy for all
    for setting, (run, names) in runs.items():
        settings[setting] = ec.sweep(run, names, e0, band_factor=args.band_factor, bands=bands)
        bands = bands or {c: entry["bands"] for c, entry in settings[setting].items()}
        for entry in settings[setting].values():
            entry["slopes_per_decade"] = mean_slopes(e0, entry["times_s"], spans)
            entry["fits"] = {name: ec.fit_growth_models(e0, times, FIT_FROM)
                             for name, times in entry["times_s"].items()}
    eso = FixedTimeESOGains()
    report = {
        "schema": "quav-ftc-eso-convergence/1",
        "e0": e0.tolist(),
        "band_factor": args.band_factor,
        "duration_s": DURATION,
        "theory": {"first_row": first_row_bounds(eso), "conditions": theorem_conditions(eso),
                   "tail_exponent": {c: tail_exponent(eso, i) for i, c in enumerate(ec.COMPONENTS)}},
        "settings": settings,
        "sampling_mismatch": sampling_mismatch(),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "eso_convergence.json").write_text(json.dumps(report, indent=1))
    (args.out / "eso_convergence.md").write_text(markdown(report))
    if not args.no_plot:
        plot(report, args.out / "convergence_time_vs_e0.png")
    print(markdown(report))


if __name__ == "__main__":
    main()
