"""The channel linearisation report behind ``quav-ftc analyze`` (analysis.json, analysis.md, plots).

Rerun: ``quav-ftc analyze --out results/analysis`` (about 25 s of CPU time; wall time grows with
the machine's load).
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from quav_ftc.analysis.crosscheck import crosscheck
from quav_ftc.analysis.designs import DesignSettings, Reading, build_designs
from quav_ftc.analysis.fixed_time import equivalent_design, equivalent_feedback_gains, equivalent_observer_gains
from quav_ftc.analysis.loop import analyse_loop, channel_plant
from quav_ftc.analysis.nonlinear import OperatingPoint, eps_study
from quav_ftc.analysis.plots import write_plots
from quav_ftc.core.vocabulary import CHANNELS

SCHEMA = "quav-ftc-analysis/1"
#: Error amplitudes of the describing-function sweep.
AMPLITUDES = np.logspace(-5, 0, 16)
#: Frequencies of the sweep's disk margins: coarser than the table's (python-control's
#: disk_margins costs about 30 us per frequency); its disk margins are within 0.5 % of the table grid's.
SWEEP_OMEGA = np.logspace(-3, 5, 400)
#: Finite-difference steps of the eps study.
EPS_VALUES = np.logspace(-12, -1, 12)
#: The columns of the pinned/markdown table, in order.
TABLE_COLUMNS = ("channel", "design", "b0", "slowest_pole", "fastest_pole", "gain_margin",
                 "phase_margin_deg", "disk_margin", "bandwidth_rad_s", "wo_eq", "wc_eq",
                 "rise_time_s", "overshoot_pct", "sampled_spectral_radius")


def analyse(settings: DesignSettings = DesignSettings(), *, with_drag: bool = True,
            amplitudes=AMPLITUDES, eps_values=EPS_VALUES, loops: dict | None = None,
            traces: dict | None = None, time_domain: bool = True) -> dict:
    """Every number of the report, JSON-ready (see docs/analysis.md for the fields).

    Parameters
    ----------
    loops, traces : dict, optional
        If given, filled with ``{channel: {design name: loop gain L}}`` and with the time-domain
        traces of :func:`~quav_ftc.analysis.crosscheck.crosscheck`, for the plots.
    time_domain : bool
        Run the simulator cross-check (part 4).
    """
    channels = {}
    # Channels with the same plant and gains (X, Y, Z; theta, phi with J1 = J2) give the same
    # numbers: compute each distinct channel once.
    computed = {}
    for channel in CHANNELS:
        plant = channel_plant(channel, with_drag=with_drag)
        readings = settings.channel_readings(channel)
        key = (plant, tuple(readings), settings.baseline_design(channel))
        if key not in computed:
            computed[key] = _analyse_channel(settings, channel, plant, readings, amplitudes)
        entries, sweep, channel_loops = computed[key]
        if loops is not None:
            loops[channel] = channel_loops
        channels[channel] = {"plant": {"b": plant.b, "drag": plant.drag},
                             "designs": entries, "equivalent_vs_amplitude": sweep}
    point = settings.operating_point
    zero_error = OperatingPoint(tracking_error=point.tracking_error, rate_error=0.0,
                                observer_error=0.0, reference=point.reference)
    first = settings.channel_readings("X")[0]
    plant_x = channel_plant("X", with_drag=with_drag)
    return {
        "schema": SCHEMA,
        "settings": {
            "plant": "y'' = b u - a y' + f, b = 1 (paper coupling, no fault), a = drag KF/M or KF/J"
                     + ("" if with_drag else " (drag dropped: a = 0)"),
            "law": "U0 = eq. (15) on x1 = Z1 - r, x2 = Z2 (set point), continuous time",
            "readings": {r.name: {"closure": r.closure, "eso": asdict(r.eso), "law": asdict(r.law)}
                         for r in settings.channel_readings("X")},
            "baseline": settings.baseline, "with_drag": with_drag,
            "match_amplitude": settings.match_amplitude,
            "operating_point": asdict(point), "eps": settings.eps,
        },
        "channels": channels,
        "eps_study": {"channel": "X", "reading": first.name,
                      "nonzero_error": eps_study(plant_x, point, eps_values, first.eso, first.law,
                                                 first.closure),
                      "zero_error": eps_study(plant_x, zero_error, eps_values, first.eso, first.law,
                                              first.closure)},
        "time_domain": crosscheck(settings, traces=traces) if time_domain else None,
    }


def _analyse_channel(settings: DesignSettings, channel: str, plant, readings, amplitudes):
    """Designs' figures, the amplitude sweep and the loop gains of one channel."""
    entries, channel_loops = {}, {}
    for design in build_designs(settings, channel):
        entry = {"description": design.description, "b0": design.b0}
        analysis = analyse_loop(plant, design.controller())
        channel_loops[design.name] = analysis.loop
        entry.update(analysis.summary())
        if design.linear is not None:
            entry["gains"] = {k: getattr(design.linear, k) for k in ("l1", "l2", "l3", "kp", "kd")}
            wo, wc = design.linear.equivalent_bandwidths()
            entry["equivalent_bandwidths"] = {"wo": wo, "wc": wc}
            entry["controller_tf"] = _coefficients(design.linear.controller_tf())
            entry["prefilter_tf"] = _coefficients(design.linear.prefilter_tf())
        entries[design.name] = entry
    return entries, amplitude_sweep(plant, readings, amplitudes), channel_loops


def _coefficients(tf) -> dict:
    """``{"num": [...], "den": [...]}`` of a SISO transfer function, highest power first."""
    return {"num": [float(c) for c in tf.num[0][0]], "den": [float(c) for c in tf.den[0][0]]}


def amplitude_sweep(plant, readings: list[Reading], amplitudes) -> dict:
    """Describing-function gains, equivalent bandwidths, poles and margins against the error amplitude.

    The gains and bandwidths are those of eq. (11)/(15) themselves (of the first reading, in
    ``input_gain`` form: the closure only rescales ``kp``, ``kd`` and ``b0``); the loop figures
    are per reading.
    """
    amplitudes = np.asarray(amplitudes, dtype=float)
    l = equivalent_observer_gains(readings[0].eso, amplitudes)
    k = equivalent_feedback_gains(readings[0].law, amplitudes)
    sweep = {"amplitude": amplitudes.tolist(),
             "l1": l[0].tolist(), "l2": l[1].tolist(), "l3": l[2].tolist(),
             "kp": k[0].tolist(), "kd": k[1].tolist(),
             "wo_eq": (3.0 * l[2] / l[1]).tolist(), "wc_eq": (2.0 * k[0] / k[1]).tolist()}
    for r in readings:
        rows = [analyse_loop(plant, equivalent_design(r.eso, r.law, float(x), r.closure),
                             SWEEP_OMEGA, with_step=False).summary() for x in amplitudes]
        sweep[r.name] = {
            key: [row[key] for row in rows]
            for key in ("stable", "gain_margin", "phase_margin_deg", "disk_margin", "bandwidth_rad_s",
                        "crossover_rad_s", "poles")}
    return sweep


def table_rows(result: dict) -> list[dict]:
    """One row per channel and design with :data:`TABLE_COLUMNS` (the pinned regression table)."""
    rows = []
    for channel, data in result["channels"].items():
        for name, d in data["designs"].items():
            poles = [complex(*p) for p in d["poles"]]
            slowest = max(poles, key=lambda p: p.real)
            fastest = min(poles, key=lambda p: p.real)
            eq = d.get("equivalent_bandwidths", {})
            # Conjugate pairs: report the upper one, whichever the eigen-solver listed first.
            rows.append({"channel": channel, "design": name, "b0": d["b0"],
                         "slowest_pole": [slowest.real, abs(slowest.imag)],
                         "fastest_pole": [fastest.real, abs(fastest.imag)],
                         "gain_margin": d["gain_margin"], "phase_margin_deg": d["phase_margin_deg"],
                         "disk_margin": d["disk_margin"], "bandwidth_rad_s": d["bandwidth_rad_s"],
                         "wo_eq": eq.get("wo"), "wc_eq": eq.get("wc"),
                         "rise_time_s": d["step"].get("rise_time_s"),
                         "overshoot_pct": d["step"].get("overshoot_pct"),
                         "sampled_spectral_radius": d["sampled_spectral_radius"]})
    return rows


def _fmt(value, digits: int = 4) -> str:
    if value is None:
        return "-"
    if isinstance(value, list):
        re_, im = value
        return f"{re_:.{digits}g}" + (f" ± {abs(im):.{digits}g}j" if abs(im) > 1e-9 * max(1.0, abs(re_)) else "")
    return f"{value:.{digits}g}"


def markdown_table(rows: list[dict], channels=None) -> str:
    """The table as GitHub markdown (optionally only some channels)."""
    header = ("| channel | design | B0 | slowest pole | fastest pole | GM | PM [deg] | disk margin | "
              "BW [rad/s] | wo_eq | wc_eq | rise [s] | overshoot [%] | rho(1 ms) |")
    lines = [header, "|" + "---|" * len(TABLE_COLUMNS)]
    for r in rows:
        if channels is not None and r["channel"] not in channels:
            continue
        lines.append("| " + " | ".join([r["channel"], r["design"], _fmt(r["b0"])]
                                       + [_fmt(r[c]) for c in TABLE_COLUMNS[3:]]) + " |")
    return "\n".join(lines) + "\n"


def markdown_report(result: dict) -> str:
    """analysis.md: settings, the table, the eps study."""
    s = result["settings"]
    readings = "; ".join(f"`{name}`: B0 = {r['eso']['B0']:g}, closure {r['closure']}"
                         for name, r in s["readings"].items())
    lines = ["# Channel linearisation: fixed-time design vs linear ADRC", "",
             f"Plant: {s['plant']}. Law: {s['law']}. Readings: {readings}.",
             f"Describing-function amplitude for `ft_describing` and `ladrc_matched`: X = {s['match_amplitude']:g}. "
             f"`ft_tangent`: control.linearize at {s['operating_point']} with eps = {s['eps']:g}.",
             "GM is python-control's (the crossover closest to 1 in log scale; < 1 is a gain-reduction "
             "margin); disk margin is the balanced (skew 0) alpha; BW is the -3 dB bandwidth of Y/R; "
             "wo_eq = 3 l3/l2 and wc_eq = 2 kp/kd are the LADRC bandwidths with the same integrated errors; "
             "rho(1 ms) is the spectral radius of the loop sampled at 1 ms (plant ZOH, controller forward "
             "Euler = the core's explicit discretisation): > 1 is unstable.",
             "", markdown_table(table_rows(result)), "",
             f"## Finite-difference step of control.linearize (channel X, reading {result['eps_study']['reading']})",
             ""]
    study = result["eps_study"]
    for key, title in (("nonzero_error", "non-zero errors"), ("zero_error", "E1 = 0 and x2 = 0")):
        st = study[key]
        lines += [f"### {title}: {st['operating_point']}", "",
                  "| eps | l1 | l2 | l3 | kp | kd | max rel. error vs exact | slowest closed-loop pole |",
                  "|---|---|---|---|---|---|---|---|"]
        errors = st["max_relative_gain_error"] or [None] * len(st["eps"])
        for eps, g, err, poles in zip(st["eps"], st["gains"], errors, st["closed_loop_poles"]):
            slowest = max(poles, key=lambda p: p[0])
            lines.append(f"| {eps:.0e} | " + " | ".join(_fmt(g[k]) for k in ("l1", "l2", "l3", "kp", "kd"))
                         + f" | {_fmt(err, 2)} | {_fmt(slowest)} |")
        if st["exact"] is not None:
            g = st["exact"]["gains"]
            lines.append("| exact | " + " | ".join(_fmt(g[k]) for k in ("l1", "l2", "l3", "kp", "kd"))
                         + " | 0 | " + _fmt(max(st["exact"]["closed_loop_poles"], key=lambda p: p[0])) + " |")
        lines.append("")
    if result.get("time_domain"):
        lines += time_domain_markdown(result["time_domain"])
    return "\n".join(lines)


def time_domain_markdown(check: dict) -> list[str]:
    """The simulator cross-check as a markdown section."""
    sc = check["scenario"]
    lines = [f"## Linear predictions against the core simulator (channel {check['channel']})", "",
             f"Reference step at t = 0, disturbance step of {check['disturbance_per_step']:g} x the step "
             f"at t = {sc['disturbance_time']:g} s, {sc['duration']:g} s at {sc['sample_time']:g} s. "
             "step error: max |y_sim - y_lin| before the disturbance / step; disturbance error: "
             "max |y_sim - y_lin| after it / predicted peak deviation.", "",
             "| controller | preset | step | prediction | step error | disturbance error | "
             "predicted peak | simulated peak |", "|---|---|---|---|---|---|---|---|"]
    for run in check["runs"]:
        if not run["predictions"]:
            lines.append(f"| {run['controller']} | {run['preset']} | {run['step']:g} | - | "
                         f"{run['status']} | | | |")
        for label, a in run["predictions"].items():
            lines.append(f"| {run['controller']} | {run['preset']} | {run['step']:g} | {label} | "
                         f"{_fmt(a['step_error'], 3)} | {_fmt(a['disturbance_error'], 3)} | "
                         f"{_fmt(a['predicted_disturbance_peak'], 3)} | {_fmt(a['simulated_disturbance_peak'], 3)} |")
    return lines + [""]


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.bool_):
        return bool(value)
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")


def write_report(result: dict, out: Path, loops: dict | None = None,
                 traces: dict | None = None) -> list[Path]:
    """Write analysis.json, analysis_table.json, analysis.md and, given the loops (and traces)
    of :func:`analyse`, the PNG plots."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, payload in (("analysis.json", result), ("analysis_table.json", table_rows(result))):
        path = out / name
        path.write_text(json.dumps(payload, indent=1, default=_json_default, allow_nan=False) + "\n")
        written.append(path)
    path = out / "analysis.md"
    path.write_text(markdown_report(result))
    written.append(path)
    if loops is not None:
        written += write_plots(result, loops, out, traces)
    return written


