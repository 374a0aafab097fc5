"""Scenario files: reading, checking and writing the JSON form of a :class:`~quav_ftc.core.scenario.Scenario`.

A scenario is a JSON file that a user can read, write and edit. :func:`load_scenario` checks every
element against the schema below and names the file and the element in every error; the paper's
three scenarios (section 4: no fault, constant fault eq. 39-40, time-varying fault eq. 41-42) ship
as data files in ``quav_ftc/data/scenarios`` and are loaded with :func:`paper_scenario`. What each
element means is :mod:`quav_ftc.core.scenario`.

File schema (version 1), every angle in degrees, every frequency in rad/s, every time in s::

    {
      "version": 1,
      "name": "paper_constant",
      "description": "free text",
      "duration": 50.0,
      "sample_time": 0.001,
      "initial_state": {
        "position_m": {"X": 0, "Y": 0, "Z": 2},
        "attitude_deg": {"theta": -3, "phi": -3, "psi": 59},
        "velocity_m_s": {},              # missing entries are 0
        "angular_rate_deg_s": {}
      },
      "reference": {"type": "helix", "radius": 0.5, "angular_rate": 0.5,
                    "climb_rate": 0.1, "z0": 2.0, "psi_deg": 60.0},
      "disturbances": {"start": 10.0, "end": 20.0,
                       "channels": {"X": [{"type": "sign_sin", "amplitude": 0.5, "frequency": 0.9}]}},
      "faults": {"onset": 25.0,
                 "profiles": {"X": {"type": "step", "value": 0.5}}},
      "rotor_faults": [                  # optional: per-rotor faults of the rotors coupling
        {"rotor": 1, "type": "effectiveness", "onset": 5, "profile": {"type": "step", "value": 0.5}},
        {"rotor": 2, "type": "stuck", "onset": 5, "end": 8, "thrust": 3.0}
      ],
      "sensors": {"seed": 1,             # optional: sensor faults and noise (SI units of the state)
                  "faults": [{"state": "Z", "type": "noise", "value": 0.001}]},
      "wind": {"seed": 1, "w20": 7.7}    # optional: Dryden turbulence (quav_ftc.core.wind)
    }

``rotor_faults`` (quav_ftc.core.rotor_faults): ``rotor`` 1..4, ``type`` effectiveness (with a
``profile`` as under ``faults.profiles``), stuck (with ``thrust`` [N]), float or loss; ``onset``,
``end`` (optional). ``sensors.faults`` (quav_ftc.core.sensors): ``state`` one of the 12 state names,
``type`` bias, drift, noise, frozen or delay, ``value``, ``start``, ``end`` (optional). ``wind``: the
fields of quav_ftc.core.wind.DrydenWind (every one optional).
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

from quav_ftc.core.json_files import read_json
from quav_ftc.core.rotor_faults import ROTOR_FAULT_TYPES, RotorFault, RotorFaults
from quav_ftc.core.scenario import (
    PROFILE_KEYS,
    SCENARIO_VERSION,
    Disturbances,
    DisturbanceTerm,
    FaultProfile,
    Faults,
    HelixReference,
    InitialState,
    Scenario,
    TotalLoss,
)
from quav_ftc.core.sensors import SENSOR_FAULT_TYPES, SensorFault, Sensors
from quav_ftc.core.vocabulary import (
    ATTITUDE_CHANNELS,
    CHANNELS,
    FAULT_CASES,
    FAULT_PROFILES,
    POSITION_CHANNELS,
    SINE_TIME_ORIGINS,
    STATE_NAMES,
)
from quav_ftc.core.wind import DrydenWind

REFERENCE_TYPES = ("helix",)


DISTURBANCE_TERM_TYPES = ("sign_sin", "sin", "cos", "constant")


SCENARIO_DIR = Path(__file__).resolve().parent.parent / "data" / "scenarios"


class ScenarioWarning(UserWarning):
    """A scenario that loads but will not act as written (e.g. an effectiveness profile clipped to [0, 1])."""


class _Element:
    """A JSON value with its dotted path, for error messages that name the file and the element."""

    def __init__(self, value, source: str, path: str = ""):
        self.value, self.source, self.path = value, source, path

    def fail(self, message: str):
        where = f"{self.source}: {self.path}" if self.path else self.source
        raise ValueError(f"{where}: {message}")

    def child(self, key: str) -> "_Element":
        return _Element(self.value[key], self.source, f"{self.path}.{key}" if self.path else key)

    def object(self, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> "_Element":
        if not isinstance(self.value, dict):
            self.fail(f"expected an object, got {type(self.value).__name__}")
        unknown = sorted(set(self.value) - set(allowed))
        if unknown:
            self.fail(f"unknown key {unknown[0]!r} (expected one of {', '.join(allowed)})")
        missing = [key for key in required if key not in self.value]
        if missing:
            self.fail(f"missing key {missing[0]!r}")
        return self

    def number(self, key: str, default: float | None = None) -> float:
        if key not in self.value:
            if default is None:
                self.fail(f"missing key {key!r}")
            return float(default)
        element = self.child(key)
        value = element.value
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            element.fail(f"expected a finite number, got {value!r}")
        return float(value)

    def choice(self, key: str, options: tuple[str, ...], what: str, default: str | None = None) -> str:
        if key not in self.value and default is not None:
            return default
        if key not in self.value:
            self.fail(f"missing key {key!r}")
        element = self.child(key)
        if element.value not in options:
            element.fail(f"unknown {what} {element.value!r} (expected {', '.join(options)})")
        return element.value

    def text(self, key: str, default: str) -> str:
        if key not in self.value:
            return default
        element = self.child(key)
        if not isinstance(element.value, str):
            element.fail(f"expected a string, got {element.value!r}")
        return element.value


def scenario_from_dict(data, source: str = "<scenario>") -> Scenario:
    """Build and check a :class:`Scenario` from its JSON form.

    Parameters
    ----------
    data : dict
        The parsed file (schema in the module docstring).
    source : str
        Name used in error messages, normally the file path.

    Raises
    ------
    ValueError
        Naming ``source`` and the offending element, e.g.
        ``"s.json: faults.profiles.theta.type: unknown profile 'stp' (expected step, ramp, sine, intermittent)"``.
    """
    root = _Element(data, source).object(
        ("version", "name", "description", "duration", "sample_time", "initial_state", "reference",
         "disturbances", "faults", "rotor_faults", "sensors", "wind"),
        required=("version",),
    )
    version = root.child("version")
    if version.value != SCENARIO_VERSION:
        version.fail(f"unsupported scenario version {version.value!r} (this program reads {SCENARIO_VERSION})")
    duration = root.number("duration", 50.0)
    sample_time = root.number("sample_time", 0.001)
    if duration <= 0:
        root.child("duration").fail(f"must be positive, got {duration}")
    if not 0 < sample_time <= duration:
        root.child("sample_time").fail(f"must be in (0, duration], got {sample_time}")
    scenario = Scenario(
        name=root.text("name", Path(source).stem),
        description=root.text("description", ""),
        duration=duration,
        sample_time=sample_time,
        initial=_read_initial_state(root.child("initial_state")) if "initial_state" in data else InitialState(),
        reference_spec=_read_reference(root.child("reference")) if "reference" in data else HelixReference(),
        disturbances=(
            _read_disturbances(root.child("disturbances")) if "disturbances" in data else Disturbances()
        ),
        faults=_read_faults(root.child("faults")) if "faults" in data else Faults(profiles={}),
        rotor_faults=_read_rotor_faults(root.child("rotor_faults")) if "rotor_faults" in data else RotorFaults(),
        sensors=_read_sensors(root.child("sensors")) if "sensors" in data else Sensors(),
        wind=_read_wind(root.child("wind")) if "wind" in data else None,
    )
    _warn_about_clipping(scenario, source)
    return scenario


def _read_initial_state(element: _Element) -> InitialState:
    groups = {
        "position_m": POSITION_CHANNELS,
        "attitude_deg": ATTITUDE_CHANNELS,
        "velocity_m_s": POSITION_CHANNELS,
        "angular_rate_deg_s": ATTITUDE_CHANNELS,
    }
    element.object(tuple(groups))
    values = {}
    for group, channels in groups.items():
        if group in element.value:
            child = element.child(group).object(channels)
            values[group] = tuple(child.number(channel, 0.0) for channel in channels)
    return InitialState(**values)


def _read_reference(element: _Element) -> HelixReference:
    keys = tuple(HelixReference.__dataclass_fields__)
    element.object(("type",) + keys, required=("type",))
    element.choice("type", REFERENCE_TYPES, "reference type")
    defaults = HelixReference()
    return HelixReference(**{key: element.number(key, getattr(defaults, key)) for key in keys})


def _read_channel_map(element: _Element) -> dict:
    element.object(CHANNELS)
    return {channel: element.child(channel) for channel in CHANNELS if channel in element.value}


def _read_disturbances(element: _Element) -> Disturbances:
    element.object(("start", "end", "channels"))
    start, end = element.number("start", 10.0), element.number("end", 20.0)
    if end < start:
        element.child("end").fail(f"must not be before start ({start}), got {end}")
    channels = {}
    if "channels" in element.value:
        for channel, terms in _read_channel_map(element.child("channels")).items():
            if not isinstance(terms.value, list):
                terms.fail("expected a list of terms")
            channels[channel] = tuple(
                _read_term(_Element(term, terms.source, f"{terms.path}[{i}]")) for i, term in enumerate(terms.value)
            )
    return Disturbances(start=start, end=end, channels=channels)


def _read_term(element: _Element) -> DisturbanceTerm:
    element.object(("type", "amplitude", "frequency"), required=("type", "amplitude"))
    kind = element.choice("type", DISTURBANCE_TERM_TYPES, "disturbance term")
    if kind == "constant":
        if "frequency" in element.value:
            element.child("frequency").fail("a constant term has no frequency")
        return DisturbanceTerm(kind, element.number("amplitude"))
    return DisturbanceTerm(kind, element.number("amplitude"), element.number("frequency"))


def _read_faults(element: _Element) -> Faults:
    element.object(("onset", "profiles", "losses"))
    onset = element.number("onset", 25.0)
    profiles = {}
    if "profiles" in element.value:
        for channel, profile in _read_channel_map(element.child("profiles")).items():
            profiles[channel] = _read_profile(profile)
    losses = ()
    if "losses" in element.value:
        listed = element.child("losses")
        if not isinstance(listed.value, list):
            listed.fail("expected a list of {channel, start, end} intervals")
        losses = tuple(_read_loss(_Element(item, listed.source, f"{listed.path}[{i}]"))
                       for i, item in enumerate(listed.value))
    return Faults(onset=onset, profiles=profiles, losses=losses)


def _read_loss(element: _Element) -> TotalLoss:
    element.object(("channel", "start", "end"), required=("channel", "start", "end"))
    channel = element.choice("channel", CHANNELS, "channel")
    start, end = element.number("start"), element.number("end")
    if end < start:
        element.child("end").fail(f"must not be before start ({start}), got {end}")
    return TotalLoss(channel=channel, start=start, end=end)


def _read_profile(element: _Element) -> FaultProfile:
    if not isinstance(element.value, dict):
        element.fail(f"expected an object, got {type(element.value).__name__}")
    if "type" not in element.value:
        element.fail("missing key 'type'")
    kind = element.choice("type", FAULT_PROFILES, "profile")
    keys = PROFILE_KEYS[kind]
    required = tuple(key for key in keys if key != "time")
    element.object(("type", "onset") + keys, required=required)
    values = {key: element.number(key) for key in required}
    if kind == "ramp" and values["duration"] < 0:
        element.child("duration").fail(f"must not be negative, got {values['duration']}")
    if kind == "sine":
        values["time"] = element.choice("time", SINE_TIME_ORIGINS, "sine time origin", default="absolute")
    if kind == "intermittent":
        if values["period"] <= 0:
            element.child("period").fail(f"must be positive, got {values['period']}")
        if not 0 < values["duty"] <= 1:
            element.child("duty").fail(f"must be in (0, 1], got {values['duty']}")
    if "onset" in element.value:
        values["onset"] = element.number("onset")
    return FaultProfile(type=kind, **values)


def _items(element: _Element, what: str) -> list:
    """The elements of a JSON list, each with its path."""
    if not isinstance(element.value, list):
        element.fail(f"expected a list of {what}")
    return [_Element(item, element.source, f"{element.path}[{i}]") for i, item in enumerate(element.value)]


def _integer(element: _Element, key: str, low: int, high: int) -> int:
    child = element.child(key)
    value = child.value
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        child.fail(f"expected an integer in [{low}, {high}], got {value!r}")
    return value


def _optional_end(element: _Element, start: float) -> float:
    if "end" not in element.value:
        return math.inf
    end = element.number("end")
    if end < start:
        element.child("end").fail(f"must not be before the start ({start}), got {end}")
    return end


def _read_rotor_faults(element: _Element) -> RotorFaults:
    faults = []
    for item in _items(element, "rotor faults"):
        item.object(("rotor", "type", "onset", "end", "profile", "thrust"), required=("rotor", "type", "onset"))
        rotor = _integer(item, "rotor", 1, 4)
        kind = item.choice("type", ROTOR_FAULT_TYPES, "rotor fault type")
        onset = item.number("onset")
        end = _optional_end(item, onset)
        allowed = {"effectiveness": "profile", "stuck": "thrust"}.get(kind)
        for key in ("profile", "thrust"):
            if key in item.value and key != allowed:
                item.child(key).fail(f"a {kind} fault has no {key}")
        profile, thrust = None, 0.0
        if kind == "effectiveness":
            if "profile" not in item.value:
                item.fail("missing key 'profile'")
            if isinstance(item.value["profile"], dict) and "onset" in item.value["profile"]:
                item.child("profile").child("onset").fail("a rotor fault's profile starts at the fault's onset")
            profile = _read_profile(item.child("profile"))
        if kind == "stuck":
            thrust = item.number("thrust")
            if thrust < 0:
                item.child("thrust").fail(f"must not be negative, got {thrust}")
        faults.append(RotorFault(rotor=rotor, type=kind, onset=onset, end=end, profile=profile, thrust=thrust))
    return RotorFaults(faults=tuple(faults))


def _read_sensors(element: _Element) -> Sensors:
    element.object(("seed", "faults"))
    seed = _integer(element, "seed", 0, 2**63 - 1) if "seed" in element.value else 0
    faults = []
    if "faults" in element.value:
        for item in _items(element.child("faults"), "sensor faults"):
            item.object(("state", "type", "value", "start", "end"), required=("state", "type"))
            state = item.choice("state", STATE_NAMES, "state")
            kind = item.choice("type", SENSOR_FAULT_TYPES, "sensor fault type")
            if kind != "frozen" and "value" not in item.value:
                item.fail("missing key 'value'")
            start = item.number("start", 0.0)
            try:
                faults.append(SensorFault(state=state, type=kind, value=item.number("value", 0.0), start=start,
                                          end=_optional_end(item, start)))
            except ValueError as exc:
                item.child("value").fail(str(exc).removeprefix("sensor fault: "))
    return Sensors(seed=seed, faults=tuple(faults))


def _read_wind(element: _Element) -> DrydenWind:
    keys = tuple(DrydenWind.__dataclass_fields__)
    element.object(keys)
    defaults = DrydenWind()
    values = {key: element.number(key, getattr(defaults, key)) for key in keys
              if key not in ("seed", "mean_m_s", "end")}
    values["seed"] = _integer(element, "seed", 0, 2**63 - 1) if "seed" in element.value else 0
    values["end"] = _optional_end(element, values["start"])
    if "mean_m_s" in element.value:
        mean = element.child("mean_m_s")
        if not isinstance(mean.value, list) or len(mean.value) != 3:
            mean.fail("expected a list of 3 numbers (X, Y, Z) [m/s]")
        values["mean_m_s"] = tuple(_Element({"v": v}, mean.source, f"{mean.path}[{i}]").number("v")
                                   for i, v in enumerate(mean.value))
    try:
        return DrydenWind(**values)
    except ValueError as exc:
        element.fail(str(exc).removeprefix("wind: "))


def _warn_about_clipping(scenario: Scenario, source: str) -> None:
    for channel, profile in scenario.faults.profiles.items():
        low, high = profile.value_range()
        if low < 0.0 or high > 1.0:
            warnings.warn(
                f"{source}: faults.profiles.{channel}: asks for rho in [{low:g}, {high:g}]; "
                "it is clipped to [0, 1]",
                ScenarioWarning,
                stacklevel=3,
            )


def load_scenario(path) -> Scenario:
    """Read a scenario file.

    Raises
    ------
    ValueError
        If the file is missing, is not JSON, or breaks the schema; the message names the file and
        the element.
    """
    path = Path(path)
    return scenario_from_dict(read_json(path, "scenario file"), str(path))


def save_scenario(scenario: Scenario, path) -> Path:
    """Write ``scenario`` as a version-1 JSON file that :func:`load_scenario` reads back equal."""
    path = Path(path)
    path.write_text(json.dumps(scenario.to_dict(), indent=2) + "\n", encoding="utf-8")
    return path


def paper_scenario(fault_case: str) -> Scenario:
    """The paper's section-4 scenario for ``fault_case`` in :data:`FAULT_CASES`, from the shipped files.

    The paper does not state the duration; the shipped files use 50 s (the fault at 25 s then has
    25 s to act).
    """
    if fault_case not in FAULT_CASES:
        raise ValueError(f"unknown fault case {fault_case!r} (expected {', '.join(FAULT_CASES)})")
    return load_scenario(SCENARIO_DIR / f"paper_{fault_case}.json")
