"""Random mutations of valid scenario and campaign files (Hypothesis): each is either accepted or
refused with one ValueError naming the file, never another exception, a hang or a traceback."""

from __future__ import annotations

import copy
import json
import math
import warnings

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quav_ftc.campaign.runner import EXAMPLE_CAMPAIGN
from quav_ftc.campaign.spec import parse_campaign
from quav_ftc.core.scenario_file import ScenarioWarning, paper_scenario, scenario_from_dict

SCENARIO = paper_scenario("time_varying").to_dict()
CAMPAIGN = json.loads(EXAMPLE_CAMPAIGN.read_text())
#: Values a user (or a broken tool) may put anywhere.
ODD_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-10**30, 10**30),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0, 1e-300, 1e308, -1e308, 1e7]),
    st.text(max_size=8), st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=3), st.integers(),
                                                                               max_size=2))
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _paths(document, prefix=()):
    """Every (path, value) in a nested JSON document."""
    yield prefix, document
    if isinstance(document, dict):
        for key, value in document.items():
            yield from _paths(value, prefix + (key,))
    elif isinstance(document, list):
        for index, value in enumerate(document):
            yield from _paths(value, prefix + (index,))


@st.composite
def mutated(draw, document):
    """``document`` with one to three elements replaced, deleted or given an unknown sibling."""
    result = copy.deepcopy(document)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p, _ in _paths(result) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = result
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "replace" or not isinstance(parent, dict):
            parent[path[-1]] = draw(ODD_VALUES)
        elif action == "delete":
            del parent[path[-1]]
        else:
            parent[draw(st.text(min_size=1, max_size=6))] = draw(ODD_VALUES)
    return result


def _accepted_or_one_line(build):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        try:
            build()
        except ValueError as exc:
            text = str(exc)
            assert text.startswith("fuzz.json") and "\n" not in text and "Traceback" not in text, text
            return False
    return True


@FUZZ
@given(mutated(SCENARIO))
def test_a_mutated_scenario_is_read_or_refused_in_one_line(document):
    def build():
        scenario = scenario_from_dict(document, "fuzz.json")
        assert math.isfinite(scenario.duration) and scenario.sample_time > 0

    _accepted_or_one_line(build)


@FUZZ
@given(mutated(CAMPAIGN))
def test_a_mutated_campaign_is_read_or_refused_in_one_line(document):
    def build():
        spec = parse_campaign(document, source="fuzz.json", base_dir=str(EXAMPLE_CAMPAIGN.parent))
        assert spec.samples >= 0

    _accepted_or_one_line(build)
