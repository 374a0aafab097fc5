"""Scenarios as data: reference trajectory, disturbances, actuator faults, initial state and timing.

A scenario is a JSON file that a user can read, write and edit (schema below). The paper's three
scenarios (section 4: no fault, constant fault eq. 39-40, time-varying fault eq. 41-42) ship as data
files in ``quav_ftc/data/scenarios`` and are loaded with :func:`paper_scenario`.

The simulator's protocol is ``duration``, ``sample_time``, ``initial_state`` (12,) and the methods
``reference(t) -> (4, 3)`` (rows X, Y, Z, psi; columns value, first, second derivative, all analytic),
``effectiveness(t) -> (6,)`` and ``disturbance(t) -> (6,)`` in the channel order of
:data:`quav_ftc.core.params.CHANNELS`. Each quantity has exactly one, vectorised, implementation
(``reference_trace``, ``effectiveness_trace``, ``disturbance_trace`` over a time array); the
per-sample methods read a table that this implementation fills once on the sample grid
``k * sample_time``, so a 50 s run at 1 ms costs one table fill instead of 50,000 evaluations.
A time off the grid is evaluated directly (same implementation, same values).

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
                 "profiles": {"X": {"type": "step", "value": 0.5}}}
    }

Reference ``helix`` (eq. 38): X_d = radius cos(w t), Y_d = radius sin(w t), Z_d = z0 + climb_rate t,
psi_d = psi_deg, with w = angular_rate.

Disturbance terms (eq. 37), summed per channel and applied only for ``start <= t <= end``:
``sign_sin`` a sgn(sin(w t)), ``sin`` a sin(w t), ``cos`` a cos(w t), ``constant`` a
(keys ``amplitude`` and, except for ``constant``, ``frequency``).

Fault profiles (eq. 39-42): every rho is 1 before its onset (``faults.onset``, or a profile's own
``onset``); from the onset on:

- ``step``: ``value``;
- ``ramp``: linear from 1 at the onset to ``value`` at onset + ``duration``, then ``value``;
- ``sine``: ``base + amplitude sin(frequency (t - t0))`` with t0 = 0 when ``time`` is
  ``"absolute"`` (the default: eq. 42 writes sin(t)) or t0 = onset when ``time`` is ``"since_onset"``;
- ``intermittent``: ``value`` for the first ``duty`` fraction of every ``period`` counted from the
  onset, 1 for the rest of it (an actuator that cuts in and out).

``faults.losses`` (optional) lists total-loss intervals, ``{"channel": "X", "start": 5, "end": 6}``:
rho of that channel is 0 for ``start <= t <= end``, whatever its profile says.

Channels without a profile stay healthy. A profile whose range leaves [0, 1] is reported with a
:class:`ScenarioWarning` at load time and clipped to [0, 1] when evaluated (the plant rejects rho
outside [0, 1]). Window and onset comparisons allow :data:`TIME_TOLERANCE` so that sampled times
``k * dt`` that land a rounding error short of a boundary still count as on it.
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from quav_ftc.core.params import ATTITUDE_CHANNELS, CHANNELS, POSITION_CHANNELS

SCENARIO_VERSION = 1
FAULT_CASES = ("none", "constant", "time_varying")
REFERENCE_TYPES = ("helix",)
DISTURBANCE_TERM_TYPES = ("sign_sin", "sin", "cos", "constant")
FAULT_PROFILE_TYPES = ("step", "ramp", "sine", "intermittent")
SINE_TIME_ORIGINS = ("absolute", "since_onset")
#: Slack [s] on window edges and fault onsets (sampled times are k * dt with rounding errors).
TIME_TOLERANCE = 1e-9
#: Times within this of a sample instant k * sample_time are served from the precomputed table.
_GRID_MATCH = 1e-9
SCENARIO_DIR = Path(__file__).resolve().parent.parent / "data" / "scenarios"


class ScenarioWarning(UserWarning):
    """A scenario that loads but will not act as written (e.g. an effectiveness profile clipped to [0, 1])."""


# --------------------------------------------------------------------------------------------
# The scenario's parts (file units: degrees, rad/s, s)


@dataclass(frozen=True)
class InitialState:
    """Initial position [m], attitude [deg], velocity [m/s] and angular rate [deg/s].

    Each is a 3-tuple in channel order: (X, Y, Z) and (theta, phi, psi).
    """

    position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    attitude_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angular_rate_deg_s: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def as_state(self) -> np.ndarray:
        """The 12-state vector in SI units (angles in rad), order of ``result.STATE_NAMES``."""
        return np.array(
            list(self.position_m)
            + [math.radians(a) for a in self.attitude_deg]
            + list(self.velocity_m_s)
            + [math.radians(w) for w in self.angular_rate_deg_s]
        )


@dataclass(frozen=True)
class HelixReference:
    """The helical reference of eq. (38); ``psi_deg`` is the constant yaw reference."""

    radius: float = 0.5
    angular_rate: float = 0.5
    climb_rate: float = 0.1
    z0: float = 2.0
    psi_deg: float = 60.0

    def trace(self, t: np.ndarray) -> np.ndarray:
        """Reference values and analytic first and second derivatives, shape (N, 4, 3)."""
        r, w = self.radius, self.angular_rate
        cos_wt, sin_wt = np.cos(w * t), np.sin(w * t)
        out = np.zeros((t.size, 4, 3))
        out[:, 0] = np.stack([r * cos_wt, -r * w * sin_wt, -r * w * w * cos_wt], axis=1)
        out[:, 1] = np.stack([r * sin_wt, r * w * cos_wt, -r * w * w * sin_wt], axis=1)
        out[:, 2, 0] = self.z0 + self.climb_rate * t
        out[:, 2, 1] = self.climb_rate
        out[:, 3, 0] = math.radians(self.psi_deg)
        return out


@dataclass(frozen=True)
class DisturbanceTerm:
    """One additive term of a channel's disturbance (eq. 37)."""

    type: str
    amplitude: float
    frequency: float = 0.0

    def trace(self, t: np.ndarray) -> np.ndarray:
        if self.type == "constant":
            return np.full(t.shape, self.amplitude)
        phase = self.frequency * t
        if self.type == "sign_sin":
            return self.amplitude * np.sign(np.sin(phase))
        if self.type == "sin":
            return self.amplitude * np.sin(phase)
        return self.amplitude * np.cos(phase)


@dataclass(frozen=True)
class Disturbances:
    """Per-channel sums of :class:`DisturbanceTerm`, active for ``start <= t <= end``."""

    start: float = 10.0
    end: float = 20.0
    #: channel name -> its terms; channels not listed are undisturbed.
    channels: dict = field(default_factory=dict)

    def trace(self, t: np.ndarray) -> np.ndarray:
        """Disturbance F_i per channel, shape (N, 6)."""
        out = np.zeros((t.size, len(CHANNELS)))
        active = (t >= self.start - TIME_TOLERANCE) & (t <= self.end + TIME_TOLERANCE)
        for channel, terms in self.channels.items():
            column = out[:, CHANNELS.index(channel)]
            for term in terms:
                column += term.trace(t)
        out[~active] = 0.0
        return out


@dataclass(frozen=True)
class FaultProfile:
    """One channel's effectiveness rho(t) from its onset on (see the module docstring)."""

    type: str
    value: float = 1.0
    duration: float = 0.0
    base: float = 1.0
    amplitude: float = 0.0
    frequency: float = 1.0
    time: str = "absolute"
    #: Overrides the scenario's fault onset for this channel when not None.
    onset: float | None = None
    #: ``intermittent``: cycle length [s] and the fraction of it with the fault present.
    period: float = 1.0
    duty: float = 0.5

    def unclipped_trace(self, t: np.ndarray, onset: float) -> np.ndarray:
        """rho(t) for t at or after ``onset``, before clipping to [0, 1]."""
        if self.type == "step":
            return np.full(t.shape, self.value)
        if self.type == "ramp":
            if self.duration > 0:
                fraction = np.clip((t - onset) / self.duration, 0.0, 1.0)
            else:
                fraction = np.ones(t.shape)
            return 1.0 + (self.value - 1.0) * fraction
        if self.type == "intermittent":
            phase = np.mod(t - onset + TIME_TOLERANCE, self.period)
            return np.where(phase < self.duty * self.period, self.value, 1.0)
        origin = onset if self.time == "since_onset" else 0.0
        return self.base + self.amplitude * np.sin(self.frequency * (t - origin))

    def value_range(self) -> tuple[float, float]:
        """The smallest and largest rho the profile asks for (ramp includes the healthy start 1)."""
        if self.type == "step":
            return self.value, self.value
        if self.type in ("ramp", "intermittent"):
            return min(1.0, self.value), max(1.0, self.value)
        return self.base - abs(self.amplitude), self.base + abs(self.amplitude)


@dataclass(frozen=True)
class Faults:
    """Actuator effectiveness faults: per-channel :class:`FaultProfile` from ``onset`` on."""

    onset: float = 25.0
    #: channel name -> profile; channels not listed keep rho = 1.
    profiles: dict = field(default_factory=dict)
    #: :class:`TotalLoss` intervals (rho = 0), applied over the profiles.
    losses: tuple = ()

    def trace(self, t: np.ndarray) -> np.ndarray:
        """Effectiveness rho_i per channel, clipped to [0, 1], shape (N, 6)."""
        out = np.ones((t.size, len(CHANNELS)))
        for channel, profile in self.profiles.items():
            onset = self.onset if profile.onset is None else profile.onset
            faulty = t >= onset - TIME_TOLERANCE
            column = out[:, CHANNELS.index(channel)]
            column[faulty] = np.clip(profile.unclipped_trace(t[faulty], onset), 0.0, 1.0)
        for loss in self.losses:
            lost = (t >= loss.start - TIME_TOLERANCE) & (t <= loss.end + TIME_TOLERANCE)
            out[lost, CHANNELS.index(loss.channel)] = 0.0
        return out


@dataclass(frozen=True)
class TotalLoss:
    """Total loss of one channel's actuator (rho = 0) for ``start <= t <= end``."""

    channel: str
    start: float
    end: float


# --------------------------------------------------------------------------------------------
# The scenario


@dataclass(frozen=True)
class Scenario:
    """A complete simulation scenario; see the module docstring for the file format.

    Use :func:`dataclasses.replace` to derive variants (e.g. a shorter ``duration``).
    """

    name: str = "scenario"
    description: str = ""
    duration: float = 50.0
    sample_time: float = 0.001
    initial: InitialState = field(default_factory=InitialState)
    reference_spec: HelixReference = field(default_factory=HelixReference)
    disturbances: Disturbances = field(default_factory=Disturbances)
    faults: Faults = field(default_factory=Faults)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"scenario {self.name!r}: duration must be positive, got {self.duration}")
        if not (math.isfinite(self.sample_time) and 0 < self.sample_time <= self.duration):
            raise ValueError(
                f"scenario {self.name!r}: sample_time must be in (0, duration], got {self.sample_time}"
            )

    # ---- the simulator protocol ---------------------------------------------------------

    @property
    def initial_state(self) -> np.ndarray:
        """The initial 12-state in SI units (a fresh array on every access)."""
        return self.initial.as_state()

    @property
    def fault_onset(self) -> float:
        """The earliest onset of any effectiveness fault, or ``inf`` when there is none."""
        onsets = [self.faults.onset if p.onset is None else p.onset for p in self.faults.profiles.values()]
        onsets += [loss.start for loss in self.faults.losses]
        return min(onsets, default=math.inf)

    @property
    def sample_count(self) -> int:
        """Number of sample instants 0, dt, ..., duration (inclusive)."""
        return int(round(self.duration / self.sample_time)) + 1

    def times(self) -> np.ndarray:
        """The sample instants ``k * sample_time``, k = 0 .. sample_count - 1."""
        return np.arange(self.sample_count) * self.sample_time

    def reference(self, t: float) -> np.ndarray:
        """(4, 3): rows X, Y, Z, psi; columns value, first and second time derivative."""
        return self._sample("reference", t)

    def effectiveness(self, t: float) -> np.ndarray:
        """(6,): rho_i in channel order, clipped to [0, 1]."""
        return self._sample("effectiveness", t)

    def disturbance(self, t: float) -> np.ndarray:
        """(6,): F_i in channel order."""
        return self._sample("disturbance", t)

    # ---- vectorised traces (the one implementation) -------------------------------------

    def reference_trace(self, t) -> np.ndarray:
        """Reference over a time array, shape (N, 4, 3)."""
        return self.reference_spec.trace(_as_time_array(t))

    def effectiveness_trace(self, t) -> np.ndarray:
        """Effectiveness over a time array, shape (N, 6)."""
        return self.faults.trace(_as_time_array(t))

    def disturbance_trace(self, t) -> np.ndarray:
        """Disturbance over a time array, shape (N, 6)."""
        return self.disturbances.trace(_as_time_array(t))

    # ---- the per-sample fast path ------------------------------------------------------

    @cached_property
    def _tables(self) -> dict:
        grid = self.times()
        return {
            "reference": self.reference_trace(grid),
            "effectiveness": self.effectiveness_trace(grid),
            "disturbance": self.disturbance_trace(grid),
        }

    def _sample(self, quantity: str, t: float) -> np.ndarray:
        table = self._tables[quantity]
        k = round(t / self.sample_time)
        if 0 <= k < table.shape[0] and abs(k * self.sample_time - t) <= _GRID_MATCH:
            return table[k].copy()
        return getattr(self, f"{quantity}_trace")(t)[0]

    # ---- files --------------------------------------------------------------------------

    def to_dict(self) -> dict:
        """The JSON-ready form written by :func:`save_scenario`."""
        return {
            "version": SCENARIO_VERSION,
            "name": self.name,
            "description": self.description,
            "duration": self.duration,
            "sample_time": self.sample_time,
            "initial_state": {
                "position_m": dict(zip(POSITION_CHANNELS, self.initial.position_m)),
                "attitude_deg": dict(zip(ATTITUDE_CHANNELS, self.initial.attitude_deg)),
                "velocity_m_s": dict(zip(POSITION_CHANNELS, self.initial.velocity_m_s)),
                "angular_rate_deg_s": dict(zip(ATTITUDE_CHANNELS, self.initial.angular_rate_deg_s)),
            },
            "reference": {"type": "helix", **_fields_of(self.reference_spec)},
            "disturbances": {
                "start": self.disturbances.start,
                "end": self.disturbances.end,
                "channels": {
                    channel: [_term_to_dict(term) for term in terms]
                    for channel, terms in self.disturbances.channels.items()
                },
            },
            "faults": {
                "onset": self.faults.onset,
                "profiles": {
                    channel: _profile_to_dict(profile) for channel, profile in self.faults.profiles.items()
                },
                **({"losses": [_fields_of(loss) for loss in self.faults.losses]} if self.faults.losses else {}),
            },
        }


def _as_time_array(t) -> np.ndarray:
    return np.atleast_1d(np.asarray(t, dtype=float))


def _fields_of(obj) -> dict:
    return {name: getattr(obj, name) for name in obj.__dataclass_fields__}


def _term_to_dict(term: DisturbanceTerm) -> dict:
    out = {"type": term.type, "amplitude": term.amplitude}
    if term.type != "constant":
        out["frequency"] = term.frequency
    return out


_PROFILE_KEYS = {
    "step": ("value",),
    "ramp": ("value", "duration"),
    "sine": ("base", "amplitude", "frequency", "time"),
    "intermittent": ("value", "period", "duty"),
}


def _profile_to_dict(profile: FaultProfile) -> dict:
    out = {"type": profile.type}
    out.update({key: getattr(profile, key) for key in _PROFILE_KEYS[profile.type]})
    if profile.onset is not None:
        out["onset"] = profile.onset
    return out


# --------------------------------------------------------------------------------------------
# Reading and checking files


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
         "disturbances", "faults"),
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
    kind = element.choice("type", FAULT_PROFILE_TYPES, "profile")
    keys = _PROFILE_KEYS[kind]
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


# --------------------------------------------------------------------------------------------
# Public entry points


def load_scenario(path) -> Scenario:
    """Read a scenario file.

    Raises
    ------
    ValueError
        If the file is missing, is not JSON, or breaks the schema; the message names the file and
        the element.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{path}: cannot read scenario file ({exc.strerror or exc})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    return scenario_from_dict(data, str(path))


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
