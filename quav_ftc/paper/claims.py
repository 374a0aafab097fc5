"""The paper's claims (section 4) checked against the measured metrics, claim by claim.

Each claim gets a stated, numeric criterion on ``metrics.json`` values and a verdict:
``supported`` (every case and channel the claim speaks of meets it), ``partly`` (some do) or
``not supported`` (none do). The thresholds are ours - the paper states none - and are written
next to every verdict. Channels are the ones the paper plots: X, Y, Z, psi.

Written by ``quav-ftc reproduce`` as ``claims.md``; docs/reproduce.md quotes the default run.
"""

from __future__ import annotations

import math

from quav_ftc.core.metrics import MetricSettings, format_metric
from quav_ftc.core.vocabulary import REFERENCE_CHANNELS

#: The channels that start off their references (X 0 vs 0.5 m, psi 59 vs 60 deg).
OFFSET_CHANNELS = ("X", "psi")
FAULTY_CASES = ("constant", "time_varying")
#: Overshoot that counts as "a little overshoot": this fraction of the initial offset.
NOTICEABLE_OVERSHOOT = 0.02
#: "Not sensitive": max |e| under the disturbance / after the fault below this fraction of the band.
INSENSITIVE_FRACTION = 0.1
RECOVERY_LIMIT_S = 2.0
#: "Large chattering" of ADRC next to cc2: its chattering index at least this many times cc2's.
LARGE_CHATTERING_RATIO = 2.0


def _in_units(channel: str, value):
    """Metric value in m or deg for the evidence text."""
    if value is None:
        return "-"
    if channel in ("theta", "phi", "psi"):
        return f"{format_metric(math.degrees(value))} deg"
    return f"{format_metric(value)} m"


def _verdict(passed: list[bool]) -> str:
    if passed and all(passed):
        return "supported"
    if any(passed):
        return "partly"
    return "not supported"


def _all_track(metrics, runs, settings):
    lines, passed = [], []
    for case, per_controller in metrics.items():
        for controller, per_channel in per_controller.items():
            status = runs[f"{case}/{controller}"]["status"]
            ok = status == "ok" and all(
                per_channel[c]["rmse"] is not None and per_channel[c]["rmse"] <= settings.band(c) for c in REFERENCE_CHANNELS
            )
            passed.append(ok)
            worst = ", ".join(f"{c} {_in_units(c, per_channel[c]['rmse'])}" for c in REFERENCE_CHANNELS)
            lines.append(f"{case}/{controller}: {status}; RMSE {worst}")
    criterion = (f"every run finishes and its RMSE (t >= {settings.transient_end:g} s) is within the band "
                 f"({settings.position_band_m:g} m, {settings.attitude_band_deg:g} deg) in X, Y, Z, psi")
    return criterion, passed, lines


def _adrc_overshoot(metrics, initial_errors, settings):
    lines, passed = [], []
    for channel in ("X", "psi"):
        offset = abs(initial_errors[channel])
        values = {c: metrics["constant"][c][channel]["overshoot"] for c in ("adrc", "cc2")}
        if offset == 0 or any(v is None for v in values.values()):
            passed.append(False)
            lines.append(f"{channel}: overshoot undefined (initial offset {_in_units(channel, offset)})")
            continue
        adrc, cc2 = (values[c] / offset for c in ("adrc", "cc2"))
        passed.append(adrc > NOTICEABLE_OVERSHOOT and cc2 <= NOTICEABLE_OVERSHOOT)
        lines.append(f"{channel} (initial offset {_in_units(channel, offset)}): overshoot adrc "
                     f"{_in_units(channel, values['adrc'])} ({100 * adrc:.3g} %), cc2 "
                     f"{_in_units(channel, values['cc2'])} ({100 * cc2:.3g} %)")
    criterion = (f"constant fault: ADRC overshoots the initial offset by more than {100 * NOTICEABLE_OVERSHOOT:g} % "
                 f"in X and psi, cc2 by at most that")
    return criterion, passed, lines


def _adrc_chatters(metrics):
    lines, passed = [], []
    tv, const = metrics["time_varying"], metrics["constant"]
    for channel in REFERENCE_CHANNELS:
        a, c = tv["adrc"][channel]["chattering_index_post_fault"], tv["cc2"][channel]["chattering_index_post_fault"]
        a_const = const["adrc"][channel]["chattering_index_post_fault"]
        if None in (a, c):
            passed.append(False)
            continue
        passed.append(a >= LARGE_CHATTERING_RATIO * c)
        lines.append(f"{channel}: total variation of U per second after the fault, adrc {format_metric(a)} "
                     f"(constant fault: {format_metric(a_const)}), cc1 "
                     f"{format_metric(tv['cc1'][channel]['chattering_index_post_fault'])}, cc2 {format_metric(c)}")
    criterion = (f"time-varying fault: ADRC's chattering index after the fault is at least {LARGE_CHATTERING_RATIO:g} "
                 "times cc2's in each channel")
    return criterion, passed, lines


def _cc2_lowest(metrics, metric: str, what: str, show, channels=REFERENCE_CHANNELS):
    """Is cc2's ``metric`` the lowest (or tied) of the controllers, per fault case and channel?"""
    lines, passed = [], []
    for case, per_controller in metrics.items():
        for channel in channels:
            values = {c: per_controller[c][channel][metric] for c in per_controller}
            known = {c: v for c, v in values.items() if v is not None}
            passed.append("cc2" in known and known["cc2"] <= min(known.values()))
            lines.append(f"{case} {channel}: {what} " + ", ".join(f"{c} {show(channel, v)}" for c, v in values.items()))
    return passed, lines


def _most_accurate(metrics):
    passed, lines = _cc2_lowest(metrics, "rmse", "RMSE", _in_units)
    return "cc2 has the lowest RMSE of the three in every fault case and channel", passed, lines


def _fastest(metrics):
    passed, lines = _cc2_lowest(metrics, "settling_time_s", "5 % settling time",
                                lambda _, v: f"{format_metric(v)} s", channels=OFFSET_CHANNELS)
    return ("cc2 has the shortest 5 % settling time of the initial offset (settling_time_s; a controller that "
            "never settles counts as slower) in every fault case, in X and psi (Y and Z start on their references)",
            passed, lines)


def _recovers_in_two_seconds(metrics):
    lines, passed = [], []
    for case in FAULTY_CASES:
        for controller, per_channel in metrics[case].items():
            for key in ("recovery_time_s", "recovery_time_relative_s"):
                times = {c: per_channel[c][key] for c in REFERENCE_CHANNELS}
                ok = all(v is not None and v <= RECOVERY_LIMIT_S for v in times.values())
                if controller == "cc2":
                    passed.append(ok)
                lines.append(f"{case}/{controller} {key}: " + ", ".join(f"{c} {format_metric(v)}" for c, v in times.items()))
    criterion = (f"cc2's recovery time after the fault is at most {RECOVERY_LIMIT_S:g} s in X, Y, Z, psi, both fault "
                 "cases, for the fixed band (recovery_time_s) and for the relative band (recovery_time_relative_s); "
                 "the other controllers are listed for comparison")
    return criterion, passed, lines


def _insensitive(metrics, settings, metric, cases, what):
    lines, passed = [], []
    for case in cases:
        for channel in REFERENCE_CHANNELS:
            values = {c: metrics[case][c][channel][metric] for c in metrics[case]}
            cc2 = values["cc2"]
            passed.append(cc2 is not None and cc2 <= INSENSITIVE_FRACTION * settings.band(channel))
            lines.append(f"{case} {channel}: max |e| {what}, " + ", ".join(
                f"{c} {_in_units(channel, v)}" for c, v in values.items()))
    criterion = (f"cc2's max |e| {what} stays below {INSENSITIVE_FRACTION:g} of the band "
                 f"({INSENSITIVE_FRACTION * settings.position_band_m:g} m, "
                 f"{INSENSITIVE_FRACTION * settings.attitude_band_deg:g} deg)")
    return criterion, passed, lines


def evaluate_claims(metrics: dict, runs: dict, initial_errors: dict, settings: MetricSettings = MetricSettings()):
    """The claims with criterion, verdict and evidence lines.

    Parameters
    ----------
    metrics : dict
        ``{fault_case: {controller: {channel: {metric: value}}}}`` as in metrics.json.
    runs : dict
        ``{"case/controller": {"status": ...}}`` as in runs.json.
    initial_errors : dict
        channel -> e(0) = y(0) - y_d(0) of the scenarios (the same in all three).
    settings : MetricSettings
        The bands the metrics were computed with.

    Returns
    -------
    list of dict
        Keys ``claim``, ``source``, ``criterion``, ``verdict``, ``evidence`` (list of str).
    """
    checks = [
        ("All three controllers achieve stable tracking in both fault cases (and without a fault).",
         "4.1, Figures 7-15; 4.2, Figures 16-24", _all_track(metrics, runs, settings)),
        ("ADRC shows a little overshoot in X and in yaw; Composite Controller 2 does not.",
         "4.1, Figures 8 and 11", _adrc_overshoot(metrics, initial_errors, settings)),
        ("Under the time-varying fault ADRC shows large chattering; Composite Controller 2 performs better.",
         "4.2", _adrc_chatters(metrics)),
        ("Composite Controller 2 tracks most accurately.", "4.1, 4.2, conclusion", _most_accurate(metrics)),
        ("Composite Controller 2 tracks fastest.", "4.1", _fastest(metrics)),
        ("Stable tracking is recovered within two seconds after the fault.", "4.1",
         _recovers_in_two_seconds(metrics)),
        ("Composite Controller 2 is not sensitive to the external disturbance.", "4.1 (yaw), 4.2",
         _insensitive(metrics, settings, "max_abs_error_disturbed", tuple(metrics), "during the disturbance (10-20 s)")),
        ("Composite Controller 2 is not sensitive to the (time-varying) fault.", "4.2",
         _insensitive(metrics, settings, "max_abs_error_post_fault", FAULTY_CASES, "after the fault onset")),
    ]
    return [
        {"claim": claim, "source": source, "criterion": criterion, "verdict": _verdict(passed), "evidence": lines}
        for claim, source, (criterion, passed, lines) in checks
    ]


def claims_markdown(claims: list[dict], preset: str, quick: bool) -> str:
    """The claims as a markdown list: claim, criterion, verdict, evidence."""
    lines = [f"# The paper's claims against the measurements, preset `{preset}`{' (--quick)' if quick else ''}", ""]
    for number, claim in enumerate(claims, 1):
        lines += [
            f"## {number}. {claim['claim']} ({claim['source']})",
            "",
            f"**{claim['verdict']}**. Criterion: {claim['criterion']}.",
            "",
        ]
        lines += [f"- {line}" for line in claim["evidence"]]
        lines.append("")
    return "\n".join(lines)
