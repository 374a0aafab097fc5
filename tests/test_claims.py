"""Claim verdicts on hand-made metrics whose verdicts are known."""

import math

import pytest

from quav_ftc.core.metrics import METRIC_NAMES
from quav_ftc.core.vocabulary import CHANNELS, FAULT_CASES
from quav_ftc.paper.claims import claims_markdown, evaluate_claims

CONTROLLERS = ("adrc", "cc1", "cc2")
INITIAL_ERRORS = {"X": -0.5, "Y": 0.0, "Z": 0.0, "psi": math.radians(-1.0)}


def metrics_where(scale):
    """Every metric = scale[controller] * a base value; times in s, errors well inside the bands."""
    base = dict.fromkeys(METRIC_NAMES, 1e-3)
    base.update(recovery_time_s=0.5, recovery_time_relative_s=1.0, settling_time_s=1.0, overshoot=0.01 * 0.5)
    return {
        case: {c: {ch: {m: v * scale[c] for m, v in base.items()} for ch in CHANNELS} for c in CONTROLLERS}
        for case in FAULT_CASES
    }


def runs_all(status="ok"):
    return {f"{case}/{c}": {"status": status} for case in FAULT_CASES for c in CONTROLLERS}


def verdicts(metrics, runs=None):
    return [claim["verdict"] for claim in evaluate_claims(metrics, runs or runs_all(), INITIAL_ERRORS)]


def test_cc2_best_everywhere_supports_the_comparative_claims():
    metrics = metrics_where({"adrc": 4.0, "cc1": 2.0, "cc2": 1.0})
    result = verdicts(metrics)
    assert result[0] == "supported"  # all track
    # overshoot: adrc 4 * 1 % = 4 % of the X offset (> 2 %), cc2 1 %; psi overshoot 0.005 rad >> 1 deg offset
    assert result[1] == "partly"
    assert result[2:5] == ["supported", "supported", "supported"]  # chattering, accuracy, speed
    assert result[5] == "supported"  # cc2 recovers in 1 s
    assert result[6:] == ["supported", "supported"]  # 1e-3 m < 0.005 m; 1e-3 rad = 0.057 deg < 0.1 deg


def test_adrc_best_everywhere_refutes_them():
    metrics = metrics_where({"adrc": 1.0, "cc1": 2.0, "cc2": 4.0})
    result = verdicts(metrics)
    assert result[2:5] == ["not supported"] * 3
    # cc2's recovery: fixed band 4 * 0.5 s = 2 s (within), relative band 4 * 1.0 s (not)
    assert result[5] == "partly"


def test_a_diverged_run_fails_the_tracking_claim():
    runs = runs_all()
    runs["time_varying/cc1"]["status"] = "diverged"
    assert verdicts(metrics_where({"adrc": 4.0, "cc1": 2.0, "cc2": 1.0}), runs)[0] == "partly"


def test_missing_recovery_counts_as_not_recovered():
    metrics = metrics_where({"adrc": 4.0, "cc1": 2.0, "cc2": 1.0})
    for case in ("constant", "time_varying"):
        for channel in CHANNELS:
            metrics[case]["cc2"][channel]["recovery_time_s"] = None
    assert verdicts(metrics)[5] == "partly"  # the relative-band recovery is still there
    for case in ("constant", "time_varying"):
        for channel in CHANNELS:
            metrics[case]["cc2"][channel]["recovery_time_relative_s"] = None
    assert verdicts(metrics)[5] == "not supported"


def test_markdown_lists_every_claim_with_its_verdict():
    claims = evaluate_claims(metrics_where({"adrc": 4.0, "cc1": 2.0, "cc2": 1.0}), runs_all(), INITIAL_ERRORS)
    text = claims_markdown(claims, "paper", quick=True)
    assert text.count("\n## ") == len(claims) == 8
    for claim in claims:
        assert f"**{claim['verdict']}**" in text


@pytest.mark.parametrize("claim_index", range(8))
def test_every_claim_has_evidence(claim_index):
    claims = evaluate_claims(metrics_where({"adrc": 4.0, "cc1": 2.0, "cc2": 1.0}), runs_all(), INITIAL_ERRORS)
    assert claims[claim_index]["evidence"]
