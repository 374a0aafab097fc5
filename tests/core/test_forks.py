"""Forks: the rule that decides which runs share a prefix and up to which sample, and forked runs equal the
unforked ones bit for bit (core batched backend)."""

import dataclasses
import math

import numpy as np
import pytest

from quav_ftc.campaign.rows import scale_input_gains
from quav_ftc.core.batch_simulator import simulate_batch
from quav_ftc.core.forks import fork_groups, shared_samples, shared_until
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario import DisturbanceTerm, FaultProfile, Faults, TotalLoss
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.simulator import _scenario_series

RESULT_ARRAYS = ("t", "state", "reference", "control", "effectiveness", "disturbance", "eso", "total_disturbance")


def base(duration=1.0):
    sc = paper_scenario("none")
    return dataclasses.replace(sc, duration=duration,
                               disturbances=dataclasses.replace(sc.disturbances, start=0.2, end=0.5))


def faulted(onset, level=0.5, profile="step", channel="Z", loss=None):
    kinds = {"step": FaultProfile(type="step", value=level),
             "sine": FaultProfile(type="sine", base=level, amplitude=0.2, frequency=8.0, time="since_onset"),
             "intermittent": FaultProfile(type="intermittent", value=level, period=0.1, duty=0.5)}
    losses = () if loss is None else (TotalLoss(channel="theta", start=loss, end=loss + 0.05),)
    return dataclasses.replace(base(), faults=Faults(onset=onset, profiles={channel: kinds[profile]}, losses=losses))


def test_the_rule_for_faults_disturbances_and_everything_else():
    a, b = faulted(0.6), faulted(0.7, level=0.3)
    assert shared_until(a, b) == 0.6
    assert shared_until(a, faulted(0.8, loss=0.65)) == 0.6
    assert shared_until(faulted(0.9), faulted(0.9, loss=0.4)) == 0.4
    assert shared_until(a, dataclasses.replace(a, name="other", description="x")) == math.inf
    scaled = dataclasses.replace(a, disturbances=dataclasses.replace(
        a.disturbances, channels={"X": (DisturbanceTerm(type="sin", amplitude=2.0, frequency=1.0),)}))
    assert shared_until(a, scaled) == 0.2
    assert shared_until(a, dataclasses.replace(a, reference_spec=dataclasses.replace(a.reference_spec, z0=1.0))) == 0
    assert shared_until(a, dataclasses.replace(a, duration=2.0)) == 0


@pytest.mark.parametrize("pair", [(0.6, 0.7), (0.5, 0.5), (0.3 + 1e-10, 0.4)])
def test_the_rule_is_conservative_on_the_sampled_signals(pair):
    a, b = faulted(pair[0], profile="sine"), faulted(pair[1], profile="intermittent", channel="X", loss=pair[0])
    t = np.arange(a.sample_count) * a.sample_time
    k = shared_samples(shared_until(a, b), t)
    sa, sb = _scenario_series(a, t), _scenario_series(b, t)
    assert 0 < k and all(np.array_equal(x[:k], y[:k]) for x, y in zip(sa, sb))
    # and no sample of the prefix is given away: the signals differ right after it
    assert any(not np.array_equal(x[:k + 2], y[:k + 2]) for x, y in zip(sa, sb))


def test_runs_are_grouped_by_controller_preset_and_initial_state():
    paper = get_preset("paper")
    x0 = base().initial_state
    runs = [(faulted(0.6), paper, "cc2", x0), (faulted(0.7), paper, "cc2", x0), (faulted(0.6), paper, "cc1", x0),
            (faulted(0.6), scale_input_gains(paper, 1.2), "cc2", x0), (faulted(0.65), paper, "cc2", x0 + 0.1),
            (faulted(0.8), paper, "cc1", x0)]
    t = np.arange(1001) * 1e-3
    groups, k = fork_groups(runs, t)
    assert groups == [[0, 1], [2, 5], [3], [4]]
    assert k == 600 and t[k - 1] < 0.6 <= t[k]


def forked_campaign():
    """Runs that share their first 0.78 s in four groups (two controllers, two B0 mismatches), with faults of
    every form after it, runs diverging after the fork and a group that diverges before it."""
    paper = get_preset("paper")
    runs = []
    for controller in ("cc2", "adrc"):
        for i, onset in enumerate((0.78, 0.8, 0.85, 0.9)):
            profile = ("step", "sine", "intermittent", "step")[i]
            runs.append((faulted(onset, level=0.2 + 0.2 * i, profile=profile, loss=0.95 if i == 3 else None),
                         paper, controller))
    runs += [(faulted(0.78, level=0.0, channel="theta"), scale_input_gains(paper, 0.06), "adrc"),
             (faulted(0.8, level=0.9), scale_input_gains(paper, 0.06), "adrc"),
             (faulted(0.8), scale_input_gains(paper, 0.05), "adrc"),
             (faulted(0.82, level=0.7), scale_input_gains(paper, 0.05), "adrc")]
    return runs


def test_forked_runs_equal_the_unforked_runs_bit_for_bit():
    runs = forked_campaign()
    forked, unforked = simulate_batch(runs, fork=True), simulate_batch(runs, fork=False)
    assert forked[0].meta["forked_at_sample"] == 780 and unforked[0].meta["forked_at_sample"] == 0
    assert {r.status for r in unforked} == {"ok", "diverged"}
    for a, b in zip(forked, unforked):
        assert a.status == b.status and a.message == b.message
        for name in RESULT_ARRAYS:
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    # the last two (B0 twenty times too small) diverge before the fork, together
    assert forked[-1].t[-1] < 0.78 and forked[-1].message == forked[-2].message
    assert any(r.status == "diverged" and r.t[-1] > 0.78 for r in forked)


def test_identical_runs_share_the_whole_run_and_a_divergence_reaches_every_one():
    paper = get_preset("paper")
    diverging = scale_input_gains(paper, 0.05)
    runs = [(faulted(0.8), diverging, "adrc")] * 3 + [(faulted(0.8), paper, "cc2")] * 2
    forked, unforked = simulate_batch(runs, fork=True), simulate_batch(runs, fork=False)
    assert forked[0].meta["forked_at_sample"] == 1001
    for a, b in zip(forked, unforked):
        assert (a.status, a.message) == (b.status, b.message)
        for name in RESULT_ARRAYS:
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert [r.status for r in forked] == ["diverged"] * 3 + ["ok"] * 2
