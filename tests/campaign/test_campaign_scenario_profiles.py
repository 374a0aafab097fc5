"""The two fault forms campaigns add to the scenario format: the intermittent profile and
total-loss intervals (quav_ftc/core/scenario.py)."""

import json

import numpy as np
import pytest

from quav_ftc.core.scenario import FaultProfile, Faults, Scenario, TotalLoss
from quav_ftc.core.scenario_file import load_scenario, save_scenario, scenario_from_dict


def _faults(profiles=None, losses=()):
    return Scenario(duration=10.0, sample_time=0.01,
                    faults=Faults(onset=2.0, profiles=profiles or {}, losses=losses))


def test_intermittent_profile_alternates_from_the_onset():
    profile = FaultProfile(type="intermittent", value=0.3, period=1.0, duty=0.25)
    s = _faults({"Y": profile})
    rho_y = lambda t: s.effectiveness(t)[1]
    assert rho_y(1.99) == 1.0          # before the onset
    assert rho_y(2.0) == 0.3           # the cycle starts faulty
    assert rho_y(2.24) == 0.3
    assert rho_y(2.25) == 1.0          # duty 0.25 of a 1 s period is over
    assert rho_y(2.99) == 1.0
    assert rho_y(3.0) == 0.3           # next period (k * dt rounding must not shift it)
    assert rho_y(7.1) == 0.3
    assert rho_y(7.6) == 1.0
    assert np.all(s.effectiveness(5.1)[[0, 2, 3, 4, 5]] == 1.0)


def test_total_loss_interval_overrides_the_profile_and_ends():
    s = _faults({"X": FaultProfile(type="step", value=0.6)},
                (TotalLoss(channel="X", start=4.0, end=5.0), TotalLoss(channel="psi", start=1.0, end=1.5)))
    assert s.effectiveness(3.99)[0] == 0.6
    assert s.effectiveness(4.0)[0] == 0.0
    assert s.effectiveness(5.0)[0] == 0.0
    assert s.effectiveness(5.01)[0] == 0.6
    assert s.effectiveness(1.2)[5] == 0.0
    assert s.effectiveness(1.51)[5] == 1.0
    assert s.fault_onset == 1.0        # the earliest fault of any kind


def test_round_trip_keeps_both_forms(tmp_path):
    s = _faults({"Z": FaultProfile(type="intermittent", value=0.5, period=0.4, duty=0.75)},
                (TotalLoss(channel="theta", start=3.0, end=3.5),))
    back = load_scenario(save_scenario(s, tmp_path / "s.json"))
    assert back.faults == s.faults
    t = np.linspace(0, 10, 1001)
    assert np.array_equal(back.effectiveness_trace(t), s.effectiveness_trace(t))


def test_files_without_losses_are_written_as_before(tmp_path):
    data = json.loads(save_scenario(_faults(), tmp_path / "s.json").read_text())
    assert set(data["faults"]) == {"onset", "profiles"}


@pytest.mark.parametrize("faults, message", [
    ({"profiles": {"X": {"type": "intermittent", "value": 0.5, "period": 0, "duty": 0.5}}},
     "faults.profiles.X.period: must be positive"),
    ({"profiles": {"X": {"type": "intermittent", "value": 0.5, "period": 1, "duty": 1.5}}},
     "faults.profiles.X.duty: must be in (0, 1]"),
    ({"profiles": {"X": {"type": "intermittent", "value": 0.5, "period": 1}}},
     "faults.profiles.X: missing key 'duty'"),
    ({"losses": {"channel": "X"}}, "faults.losses: expected a list"),
    ({"losses": [{"channel": "W", "start": 1, "end": 2}]}, "faults.losses[0].channel: unknown channel 'W'"),
    ({"losses": [{"channel": "X", "start": 2, "end": 1}]}, "faults.losses[0].end: must not be before start"),
    ({"losses": [{"channel": "X", "start": 1}]}, "faults.losses[0]: missing key 'end'"),
])
def test_bad_intermittent_and_loss_entries_name_the_element(faults, message):
    with pytest.raises(ValueError, match=r"^c\.json: " + message.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]")):
        scenario_from_dict({"version": 1, "faults": faults}, "c.json")
