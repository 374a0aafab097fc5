"""Scenarios as data: reference trajectory, disturbances, actuator faults, initial state and timing.

The model: :class:`Scenario` and its parts, evaluated on a time grid for the simulator. Reading and
writing scenario files (JSON, checked element by element) and the paper's shipped scenarios are
:mod:`quav_ftc.core.scenario_file`.

The simulator's protocol is ``duration``, ``sample_time``, ``initial_state`` (12,) and the methods
``reference(t) -> (4, 3)`` (rows X, Y, Z, psi; columns value, first, second derivative, all analytic),
``effectiveness(t) -> (6,)`` and ``disturbance(t) -> (6,)`` in the channel order of
:data:`quav_ftc.core.params.CHANNELS`. Each quantity has exactly one, vectorised, implementation
(``reference_trace``, ``effectiveness_trace``, ``disturbance_trace`` over a time array); the
per-sample methods read a table that this implementation fills once on the sample grid
``k * sample_time``, so a 50 s run at 1 ms costs one table fill instead of 50,000 evaluations.
A time off the grid is evaluated directly (same implementation, same values).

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
warning when the file is read (quav_ftc.core.scenario_file.ScenarioWarning) and clipped to [0, 1] when evaluated (the plant rejects rho
outside [0, 1]). Window and onset comparisons allow :data:`TIME_TOLERANCE` so that sampled times
``k * dt`` that land a rounding error short of a boundary still count as on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from quav_ftc.core.rotor_faults import RotorFaults
from quav_ftc.core.sensors import Sensors
from quav_ftc.core.vocabulary import ATTITUDE_CHANNELS, CHANNELS, POSITION_CHANNELS, REFERENCE_CHANNELS
from quav_ftc.core.wind import DrydenWind

SCENARIO_VERSION = 1
#: Slack [s] on window edges and fault onsets (sampled times are k * dt with rounding errors).
TIME_TOLERANCE = 1e-9
#: Times within this of a sample instant k * sample_time are served from the precomputed table.
_GRID_MATCH = 1e-9
#: The reference's rows (REFERENCE_CHANNELS: X, Y, Z, psi) and columns (value, first, second derivative).
_REFERENCE_ROWS, _REFERENCE_COLUMNS = len(REFERENCE_CHANNELS), 3
#: The cached properties of a Scenario, left out of its pickled state.
_CACHED = frozenset({"sample_count", "_signal_table", "_tables"})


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
    #: Per-rotor faults of the ``rotors`` coupling (:mod:`quav_ftc.core.rotor_faults`); other couplings ignore them.
    rotor_faults: RotorFaults = field(default_factory=RotorFaults)
    #: Sensor faults and noise on the measured state (:mod:`quav_ftc.core.sensors`).
    sensors: Sensors = field(default_factory=Sensors)
    #: Dryden turbulence added to the X, Y, Z disturbance (:mod:`quav_ftc.core.wind`), or None.
    wind: DrydenWind | None = None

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
        onsets += [fault.onset for fault in self.rotor_faults.faults]
        # Noise is not a fault that starts; the other sensor faults are.
        onsets += [fault.start for fault in self.sensors.faults if fault.type != "noise"]
        return min(onsets, default=math.inf)

    @cached_property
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

    def signals(self, t: float) -> np.ndarray:
        """(24,), read-only: ``reference(t)`` flattened row by row, then ``effectiveness(t)``, ``disturbance(t)``.

        The same values as the three calls (one lookup of the same table on the grid, the same direct
        evaluation off it), in one vector: for a consumer that takes every signal at each sample. On
        the grid it is a view of the table, not a copy (copy it to modify it).
        """
        k = self.grid_index(t)
        if k is not None:
            return self._signal_table[k]
        values = np.concatenate([self.reference_trace(t)[0].ravel(), self.effectiveness_trace(t)[0],
                                 self.disturbance_trace(t)[0]])
        values.flags.writeable = False
        return values

    def grid_index(self, t: float) -> int | None:
        """k when ``t`` is within 1e-9 s of the sample instant ``k * sample_time`` (0 <= k < sample_count), else None.

        The per-sample methods serve such a ``t`` from the table of sample k and evaluate any
        other time directly.
        """
        k = round(t / self.sample_time)
        if 0 <= k < self.sample_count and abs(k * self.sample_time - t) <= _GRID_MATCH:
            return k
        return None

    # ---- vectorised traces (the one implementation) -------------------------------------

    def reference_trace(self, t) -> np.ndarray:
        """Reference over a time array, shape (N, 4, 3)."""
        return self.reference_spec.trace(_as_time_array(t))

    def effectiveness_trace(self, t) -> np.ndarray:
        """Effectiveness over a time array, shape (N, 6)."""
        return self.faults.trace(_as_time_array(t))

    def disturbance_trace(self, t) -> np.ndarray:
        """Disturbance over a time array, shape (N, 6): eq. (37)'s terms, plus the wind's X, Y, Z part if any."""
        t = _as_time_array(t)
        out = self.disturbances.trace(t)
        if self.wind is not None:
            out[:, :3] += self.wind.acceleration_trace(t, self.sample_time, self.duration)
        return out

    def rotor_trace(self, t) -> np.ndarray:
        """The 8 rotor inputs (eta_1..4, stuck_1..4) over a time array, shape (N, 8)."""
        return self.rotor_faults.trace(_as_time_array(t))

    # ---- the per-sample fast path ------------------------------------------------------

    @cached_property
    def _signal_table(self) -> np.ndarray:
        """Every signal on the sample grid, one row per sample instant (``signals`` order), filled once."""
        grid = self.times()
        table = np.concatenate([self.reference_trace(grid).reshape(grid.size, -1), self.effectiveness_trace(grid),
                                self.disturbance_trace(grid)], axis=1)
        table.flags.writeable = False  # signals() hands out views of its rows
        return table

    @cached_property
    def _tables(self) -> dict:
        """Per quantity, a view of its columns of the signal table (no copy)."""
        table = self._signal_table
        n, references = table.shape[0], _REFERENCE_ROWS * _REFERENCE_COLUMNS
        return {
            "reference": table[:, :references].reshape(n, _REFERENCE_ROWS, _REFERENCE_COLUMNS),
            "effectiveness": table[:, references:references + len(CHANNELS)],
            "disturbance": table[:, references + len(CHANNELS):],
        }

    def __getstate__(self) -> dict:
        # The cached tables are derived data (and pickling the views would copy them): a pickled or
        # deep-copied scenario recomputes them on first use.
        return {key: value for key, value in self.__dict__.items() if key not in _CACHED}

    def _sample(self, quantity: str, t: float) -> np.ndarray:
        k = self.grid_index(t)
        if k is not None:
            return self._tables[quantity][k].copy()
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
            # The optional parts, written only when present (files without them stay as they were).
            **({"rotor_faults": [_rotor_fault_to_dict(f) for f in self.rotor_faults.faults]}
               if self.rotor_faults.faults else {}),
            **({"sensors": {"seed": self.sensors.seed, "faults": [_without_infinite_end(_fields_of(f))
                                                                   for f in self.sensors.faults]}}
               if self.sensors.faults else {}),
            **({"wind": _without_infinite_end({**_fields_of(self.wind), "mean_m_s": list(self.wind.mean_m_s)})}
               if self.wind is not None else {}),
        }


def _as_time_array(t) -> np.ndarray:
    return np.atleast_1d(np.asarray(t, dtype=float))


def _fields_of(obj) -> dict:
    return {name: getattr(obj, name) for name in obj.__dataclass_fields__}


def _without_infinite_end(values: dict) -> dict:
    """``values`` without an ``end`` of inf (JSON has no inf; an omitted end means "to the end of the run")."""
    return {key: value for key, value in values.items() if not (key == "end" and value == math.inf)}


def _rotor_fault_to_dict(fault) -> dict:
    out = {"rotor": fault.rotor, "type": fault.type, "onset": fault.onset, "end": fault.end}
    if fault.type == "effectiveness":
        out["profile"] = _profile_to_dict(fault.profile)
    if fault.type == "stuck":
        out["thrust"] = fault.thrust
    return _without_infinite_end(out)


def _term_to_dict(term: DisturbanceTerm) -> dict:
    out = {"type": term.type, "amplitude": term.amplitude}
    if term.type != "constant":
        out["frequency"] = term.frequency
    return out


#: The keys of each fault-profile type besides ``type`` (the file reader checks them, to_dict writes them).
PROFILE_KEYS = {
    "step": ("value",),
    "ramp": ("value", "duration"),
    "sine": ("base", "amplitude", "frequency", "time"),
    "intermittent": ("value", "period", "duty"),
}


def _profile_to_dict(profile: FaultProfile) -> dict:
    out = {"type": profile.type}
    out.update({key: getattr(profile, key) for key in PROFILE_KEYS[profile.type]})
    if profile.onset is not None:
        out["onset"] = profile.onset
    return out


# --------------------------------------------------------------------------------------------
# Reading and checking files
