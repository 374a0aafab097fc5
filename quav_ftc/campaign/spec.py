"""The campaign file: what to sweep, and its expansion into concrete run rows.

A campaign file is JSON (data, not code)::

    {
      "version": 1,
      "name": "example",
      "base_scenario": "none",          # a paper fault case, or a scenario file relative to this file
      "preset": "paper",
      "ssp": "build/quav_ftc.ssp",     # FMU system archive for backend "fmu" (optional)
      "duration_s": 4.0,                # overrides the base scenario's duration (optional)
      "sample_time_s": 0.002,           # overrides its sample time (optional)
      "samples": 10,                    # random draws; each is crossed with every grid point
      "seed": 7,
      "success": {"max_recovery_time_s": 2.0, "channels": ["X", "Y", "Z", "psi"]},
      "metrics": {"transient_end_s": 1.0, "position_band_m": 0.05, "attitude_band_deg": 1.0},
      "divergence": {"max_position_error_m": 10.0, "max_attitude_error_deg": 90.0},
      "parameters": {
        "controller": {"grid": ["adrc", "cc1", "cc2"]},
        "rho_X": {"uniform": [0.3, 1.0]},
        "fault_profile": {"choice": ["step", "ramp", "sine", "intermittent"]},
        "fault_onset_s": 1.0
      }
    }

Each entry of ``parameters`` is one of

- a bare value: the same in every run;
- ``{"grid": [v, ...]}``: every value, crossed with every other grid parameter;
- ``{"choice": [v, ...]}``: one value drawn per sample, equally likely;
- ``{"uniform": [low, high]}``: a float drawn per sample;
- ``{"normal": [mean, std]}``: a float drawn per sample (checked against the parameter's range
  when drawn).

The campaign has ``samples * (number of grid points)`` runs. Sample ``s`` draws its random values
from its own stream seeded by ``(seed, s)``, and the *same* draws are used at every grid point:
with ``controller`` on the grid, each controller meets exactly the same faults (a paired
comparison), and adding a grid value never changes the faults the others met.

Parameters not named in the file keep the defaults of :data:`PARAMETERS` (no fault, no extra
error), so a campaign names only what it sweeps.

``metrics`` sets the windows and bands of :class:`quav_ftc.core.metrics.MetricSettings`
(``transient_end_s`` = its ``transient_end``; short campaign runs want it well below the default
5 s); ``success`` says when a run counts as a success (:class:`SuccessCriterion`);
``divergence`` is the tracking-error envelope beyond which a run counts as diverged
(:class:`DivergenceBounds`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from quav_ftc.core.json_files import read_json
from quav_ftc.core.metrics import MetricSettings
from quav_ftc.core.rotor_faults import ROTOR_FAULT_TYPES
from quav_ftc.core.sensors import MAX_DELAY_SAMPLES, SENSOR_FAULT_TYPES
from quav_ftc.core.vocabulary import (
    CHANNELS,
    CONTROLLERS,
    FAULT_CASES,
    FAULT_PROFILES,
    REFERENCE_CHANNELS,
    STATE_NAMES,
)

#: "core" is the reference simulator; "fmu" is the FMU co-simulation (quav_ftc.system.run).
BACKENDS = ("core", "fmu")
FILE_VERSION = 1


@dataclass(frozen=True)
class Parameter:
    """One sweepable quantity of a run.

    Attributes
    ----------
    name : str
        Column name in the results table and key in the campaign file.
    default : float or str
        Value when the campaign does not name it.
    check : callable
        ``check(value) -> str or None``: the reason the value is not allowed, None if it is.
    doc : str
        Meaning and unit, shown in docs/campaign.md.
    """

    name: str
    default: Any
    check: Callable[[Any], str | None]
    doc: str

    @property
    def is_text(self) -> bool:
        return isinstance(self.default, str)


def _one_of(allowed: tuple[str, ...]) -> Callable[[Any], str | None]:
    def check(value: Any) -> str | None:
        if value not in allowed:
            return f"{value!r} is not one of {', '.join(allowed)}"
        return None

    return check


def _number(low: float = -np.inf, high: float = np.inf, *, low_open: bool = False,
            integer: bool = False) -> Callable[[Any], str | None]:
    def check(value: Any) -> str | None:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"{value!r} is not a number"
        # math, not numpy: a Python int beyond 64 bits is a number too (numpy refuses its type)
        if isinstance(value, float) and not math.isfinite(value) or abs(value) > 1e300:
            return f"{value!r} is not a finite number of a usable size"
        if integer and value != int(value):
            return f"{value!r} is not an integer"
        if value < low or (low_open and value == low) or value > high:
            bracket = "(" if low_open else "["
            return f"{value!r} is outside {bracket}{low}, {high}]"
        return None

    return check


def _parameters() -> tuple[Parameter, ...]:
    params = [
        Parameter("controller", "cc2", _one_of(CONTROLLERS), "controller: adrc, cc1 or cc2"),
        Parameter("backend", "core", _one_of(BACKENDS),
                  "simulation backend: core (reference simulator) or fmu (FMU co-simulation)"),
        Parameter("fault_onset_s", 0.0, _number(0.0),
                  "time the effectiveness fault starts [s] (the rotor and sensor faults' too)"),
        Parameter("fault_profile", "step", _one_of(FAULT_PROFILES),
                  "how each channel's effectiveness goes from 1 to its level: step, ramp, sine, "
                  "intermittent"),
    ]
    params += [Parameter(f"rho_{c}", 1.0, _number(0.0, 1.0),
                         f"effectiveness level of channel {c} after the onset (1 = healthy)")
               for c in CHANNELS]
    params += [
        Parameter("ramp_time_s", 1.0, _number(0.0, low_open=True),
                  "ramp profile: time from 1 to the level [s]"),
        Parameter("sine_amplitude", 0.1, _number(0.0, 1.0),
                  "sine profile: rho = level + amplitude sin(w (t - onset)), clipped to [0, 1]"),
        Parameter("sine_rate_rad_s", 1.0, _number(0.0, low_open=True),
                  "sine profile: angular rate w [rad/s]"),
        Parameter("intermittent_period_s", 1.0, _number(0.0, low_open=True),
                  "intermittent profile: the fault is present for the first duty fraction of each "
                  "period after the onset [s]"),
        Parameter("intermittent_duty", 0.5, _number(0.0, 1.0, low_open=True),
                  "intermittent profile: fraction of each period with the fault present"),
        Parameter("loss_channel", "none", _one_of(("none",) + CHANNELS),
                  "channel whose effectiveness is 0 (total loss) during the loss interval, or none"),
        Parameter("loss_start_s", 0.0, _number(0.0), "start of the total-loss interval [s]"),
        Parameter("loss_duration_s", 0.0, _number(0.0), "length of the total-loss interval [s]"),
        Parameter("disturbance_scale", 1.0, _number(0.0),
                  "factor on every disturbance amplitude of the base scenario"),
    ]
    params += [Parameter(f"initial_error_{c}", 0.0, _number(),
                         f"added to the base scenario's initial {c} "
                         + ("[m]" if c in ("X", "Y", "Z") else "[deg]"))
               for c in CHANNELS]
    params += [Parameter("b0_scale", 1.0, _number(0.0, low_open=True),
                         "B0 mismatch: the controller's input gain B0 times this factor, in every "
                         "channel")]
    params += _rotor_sensor_wind_parameters()
    return tuple(params)


#: A seed parameter's value that means "the run's sample seed" (paired across a grid, new per sample).
SAMPLE_SEED = -1


def _rotor_sensor_wind_parameters() -> list:
    """The rotor faults (``rotors`` coupling), sensor faults, noise and wind of a run (docs/faults.md)."""
    seed = _number(SAMPLE_SEED, 2**63 - 1, integer=True)
    return [
        Parameter("rotor_fault", "none", _one_of(("none",) + ROTOR_FAULT_TYPES),
                  "rotor fault from fault_onset_s on (rotors coupling): none, effectiveness, stuck, float, loss"),
        Parameter("rotor", 1, _number(1, 4, integer=True), "the faulty rotor, 1..4 (PX4 quad-X numbering)"),
        Parameter("rotor_severity", 0.5, _number(0.0, 1.0),
                  "effectiveness: eta = 1 - severity (with fault_profile); stuck: at (1 - severity) times "
                  "Table 1's hover thrust M G / 4 = 4.9 N"),
        Parameter("rotor_fault_duration_s", 0.0, _number(0.0),
                  "how long the rotor fault lasts [s]; 0 = to the end of the run"),
        Parameter("sensor_fault", "none", _one_of(("none",) + SENSOR_FAULT_TYPES),
                  "sensor fault from fault_onset_s on: none, bias, drift, noise, frozen, delay"),
        Parameter("sensor_state", "Z", _one_of(STATE_NAMES), "the measured state the sensor fault acts on"),
        Parameter("sensor_value", 0.0, _number(-1e6, 1e6),
                  "bias [SI unit], drift [unit/s], noise density [unit/sqrt(Hz)] or delay [samples, integer "
                  f"0..{MAX_DELAY_SAMPLES}] of the sensor fault"),
        Parameter("sensor_fault_duration_s", 0.0, _number(0.0),
                  "how long the sensor fault lasts [s]; 0 = to the end of the run"),
        Parameter("noise_position_density", 0.0, _number(0.0, 1e3),
                  "white measurement noise on X, Y, Z over the whole run [m/sqrt(Hz)] (0: none)"),
        Parameter("noise_attitude_density", 0.0, _number(0.0, 1e3),
                  "white measurement noise on theta, phi, psi over the whole run [rad/sqrt(Hz)] (0: none)"),
        Parameter("noise_seed", SAMPLE_SEED, seed, "seed of the measurement noise; -1: the run's sample seed"),
        Parameter("wind_w20_m_s", 0.0, _number(0.0, 100.0),
                  "Dryden turbulence intensity: wind speed 20 ft above ground [m/s] (0: no wind)"),
        Parameter("wind_drag_rate", 0.006, _number(0.0, 100.0),
                  "wind acceleration per m/s of wind [1/s] (Table 1: KF / M = 0.006)"),
        Parameter("wind_seed", SAMPLE_SEED, seed, "seed of the turbulence; -1: the run's sample seed"),
    ]


#: Every sweepable parameter, in results-table column order.
PARAMETERS: tuple[Parameter, ...] = _parameters()
PARAMETER_BY_NAME = {p.name: p for p in PARAMETERS}
DISTRIBUTIONS = ("grid", "choice", "uniform", "normal")


@dataclass(frozen=True)
class SuccessCriterion:
    """When a run counts as a success: it finished (status ok) and every listed channel recovered
    within ``max_recovery_time_s`` of the fault onset."""

    max_recovery_time_s: float = 2.0
    channels: tuple[str, ...] = REFERENCE_CHANNELS


@dataclass(frozen=True)
class DivergenceBounds:
    """A run whose tracking error leaves this envelope is recorded as diverged.

    The simulator stops only at absurd states (non-finite, or astronomically large); a vehicle
    10 m off its path has also lost the flight, and its metrics would mean nothing.

    Attributes
    ----------
    max_position_error_m : float
        Bound on |e| of X, Y, Z [m].
    max_attitude_error_deg : float
        Bound on |e| of theta, phi, psi [deg].
    """

    max_position_error_m: float = 10.0
    max_attitude_error_deg: float = 90.0


@dataclass(frozen=True)
class RunRow:
    """One concrete run of a campaign: every parameter has a value.

    Attributes
    ----------
    run_id : int
        Position in the campaign (``sample * grid_points + grid_index``); stable for a given file.
    sample : int
        Index of the random draw this run uses.
    seed : int
        Seed of that draw's random stream (reproduces its values).
    values : dict
        Parameter name -> value, every name of :data:`PARAMETERS`.
    """

    run_id: int
    sample: int
    seed: int
    values: dict

    def __getitem__(self, name: str) -> Any:
        return self.values[name]


@dataclass(frozen=True)
class CampaignSpec:
    """A parsed, checked campaign file. Build with :func:`load_campaign` or :func:`parse_campaign`."""

    name: str
    base_scenario: str
    preset: str
    samples: int
    seed: int
    parameters: dict
    duration_s: float | None = None
    sample_time_s: float | None = None
    success: SuccessCriterion = field(default_factory=SuccessCriterion)
    metric_settings: MetricSettings = field(default_factory=MetricSettings)
    divergence: DivergenceBounds = field(default_factory=DivergenceBounds)
    #: The FMU system archive for backend "fmu" (None: built into the output folder when needed).
    ssp: str | None = None
    #: Folder a relative ``base_scenario`` or ``ssp`` path is resolved against.
    base_dir: str = "."
    #: Where it came from, for error messages.
    source: str = "<campaign>"

    @property
    def grid_names(self) -> tuple[str, ...]:
        return tuple(n for n, v in self.parameters.items() if isinstance(v, dict) and "grid" in v)

    @property
    def grid_points(self) -> list[dict]:
        names = self.grid_names
        axes = [self.parameters[n]["grid"] for n in names]
        return [dict(zip(names, combo)) for combo in itertools.product(*axes)]

    @property
    def run_count(self) -> int:
        return self.samples * len(self.grid_points)

    def sample_seed(self, sample: int) -> int:
        """Seed of sample ``sample``'s random stream, derived from the campaign seed."""
        return int(np.random.SeedSequence([self.seed, sample]).generate_state(1, np.uint32)[0])

    def rows(self) -> list[RunRow]:
        """Every run of the campaign, in run-id order."""
        grid = self.grid_points
        rows = []
        for sample in range(self.samples):
            seed = self.sample_seed(sample)
            drawn = self._draw(sample, seed)
            for g, point in enumerate(grid):
                values = {p.name: p.default for p in PARAMETERS}
                values.update(drawn)
                values.update(point)
                rows.append(RunRow(sample * len(grid) + g, sample, seed, values))
        return rows

    def row(self, run_id: int) -> RunRow:
        """The run with id ``run_id`` (ValueError if the campaign has no such run)."""
        if not 0 <= run_id < self.run_count:
            raise ValueError(f"{self.source}: no run {run_id} (the campaign has runs 0.."
                             f"{self.run_count - 1})")
        return self.rows()[run_id]

    def _draw(self, sample: int, seed: int) -> dict:
        rng = np.random.default_rng(seed)
        values = {}
        # Draw in the file's parameter order so a run depends only on its file and sample index.
        for name, spec in self.parameters.items():
            if not isinstance(spec, dict):
                values[name] = spec
            elif "choice" in spec:
                values[name] = spec["choice"][int(rng.integers(len(spec["choice"])))]
            elif "uniform" in spec:
                values[name] = float(rng.uniform(*spec["uniform"]))
            elif "normal" in spec:
                value = float(rng.normal(*spec["normal"]))
                reason = PARAMETER_BY_NAME[name].check(value)
                if reason:
                    raise ValueError(f"{self.source}: parameters.{name}: sample {sample} drew "
                                     f"{reason}; narrow the distribution")
                values[name] = value
        return values

    def fingerprint(self) -> str:
        """A digest of everything that decides the runs: a resumed table must match it."""
        content = {k: v for k, v in self.to_dict().items() if k not in ("name",)}
        text = json.dumps(content, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def to_dict(self) -> dict:
        data = {"version": FILE_VERSION, "name": self.name, "base_scenario": self.base_scenario,
                "preset": self.preset, "samples": self.samples, "seed": self.seed,
                **run_settings_dict(self.metric_settings, self.divergence, self.success),
                "parameters": self.parameters}
        if self.duration_s is not None:
            data["duration_s"] = self.duration_s
        if self.sample_time_s is not None:
            data["sample_time_s"] = self.sample_time_s
        if self.ssp is not None:
            data["ssp"] = self.ssp
        return data

    def resolve(self, path: str) -> Path:
        """``path`` from the campaign file, relative to the file's folder unless absolute."""
        path = Path(path)
        return path if path.is_absolute() else Path(self.base_dir) / path


_TOP_KEYS = {"version", "name", "description", "base_scenario", "preset", "ssp", "duration_s",
             "sample_time_s", "samples", "seed", "success", "metrics", "divergence",
             "parameters"}


def load_campaign(path: str | Path) -> CampaignSpec:
    """Read and check a campaign file.

    Raises
    ------
    ValueError
        The file is not valid JSON or an element is wrong; the message names the file and element.
    """
    path = Path(path)
    return parse_campaign(read_json(path, "campaign file"), source=str(path), base_dir=str(path.parent))


def parse_campaign(data: Any, *, source: str = "<campaign>", base_dir: str = ".") -> CampaignSpec:
    """Check a campaign given as a dict (the parsed JSON) and build its :class:`CampaignSpec`."""

    def fail(where: str, why: str) -> None:
        raise ValueError(f"{source}: {where}: {why}")

    if not isinstance(data, dict):
        fail("top level", "a campaign file holds a JSON object")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        fail(unknown[0], f"unknown key (expected one of {', '.join(sorted(_TOP_KEYS))})")
    if data.get("version", FILE_VERSION) != FILE_VERSION:
        fail("version", f"unsupported version {data['version']!r} (this reads {FILE_VERSION})")
    for key in ("samples", "seed"):
        if key not in data:
            fail(key, "missing")
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, int) or value < (1 if key == "samples" else 0):
            fail(key, f"{value!r} is not an integer >= {1 if key == 'samples' else 0}")
    for key in ("duration_s", "sample_time_s"):
        if key in data and _number(0.0, low_open=True)(data[key]):
            fail(key, _number(0.0, low_open=True)(data[key]))
    base = data.get("base_scenario", "none")
    if not isinstance(base, str) or not base:
        fail("base_scenario", f"{base!r} is neither a paper fault case ({', '.join(FAULT_CASES)}) "
                              "nor a scenario file path")
    preset = data.get("preset", "paper")
    if not isinstance(preset, str):
        fail("preset", f"{preset!r} is not a preset name")
    ssp = data.get("ssp")
    if ssp is not None and (not isinstance(ssp, str) or not ssp):
        fail("ssp", f"{ssp!r} is not a path to an .ssp archive")

    settings, bounds, criterion = read_run_settings(data, fail)

    parameters = data.get("parameters", {})
    if not isinstance(parameters, dict):
        fail("parameters", "expected an object: parameter name -> value or distribution")
    for name, spec in parameters.items():
        _check_parameter(name, spec, lambda why, n=name: fail(f"parameters.{n}", why))

    return CampaignSpec(name=str(data.get("name", Path(source).stem)), base_scenario=base,
                        preset=preset, samples=data["samples"], seed=data["seed"],
                        parameters=dict(parameters), duration_s=data.get("duration_s"),
                        sample_time_s=data.get("sample_time_s"), ssp=ssp,
                        success=criterion,
                        metric_settings=settings, divergence=bounds,
                        base_dir=base_dir, source=source)


#: Campaign-file keys of the metric settings -> MetricSettings fields.
METRIC_SETTING_KEYS = {"transient_end_s": "transient_end", "position_band_m": "position_band_m",
                       "attitude_band_deg": "attitude_band_deg"}


def read_run_settings(data: dict, fail: Callable[[str, str], None]
                      ) -> tuple[MetricSettings, DivergenceBounds, SuccessCriterion]:
    """The ``metrics``, ``divergence`` and ``success`` sections of a campaign or run file (all
    optional). ``fail(where, why)`` reports a bad element.
    """
    success = data.get("success", {})
    if not isinstance(success, dict) or set(success) - {"max_recovery_time_s", "channels"}:
        fail("success", "expected an object with max_recovery_time_s and/or channels")
    default = SuccessCriterion()
    max_recovery = success.get("max_recovery_time_s", default.max_recovery_time_s)
    if _number(0.0, low_open=True)(max_recovery):
        fail("success.max_recovery_time_s", _number(0.0, low_open=True)(max_recovery))
    channels = success.get("channels", list(default.channels))
    if not isinstance(channels, list) or not channels or any(c not in CHANNELS for c in channels):
        fail("success.channels", f"{channels!r}: expected a non-empty list of {', '.join(CHANNELS)}")
    criterion = SuccessCriterion(float(max_recovery), tuple(channels))
    metric_data = data.get("metrics", {})
    if not isinstance(metric_data, dict) or set(metric_data) - set(METRIC_SETTING_KEYS):
        fail("metrics", f"expected an object with some of {', '.join(METRIC_SETTING_KEYS)}")
    bound_keys = tuple(DivergenceBounds.__dataclass_fields__)
    bound_data = data.get("divergence", {})
    if not isinstance(bound_data, dict) or set(bound_data) - set(bound_keys):
        fail("divergence", f"expected an object with some of {', '.join(bound_keys)}")
    for section, values in (("metrics", metric_data), ("divergence", bound_data)):
        for key, value in values.items():
            reason = _number(0.0, low_open=key != "transient_end_s")(value)
            if reason:
                fail(f"{section}.{key}", reason)
    settings = MetricSettings(**{METRIC_SETTING_KEYS[k]: float(v) for k, v in metric_data.items()})
    return settings, DivergenceBounds(**{k: float(v) for k, v in bound_data.items()}), criterion


def run_settings_dict(settings: MetricSettings, bounds: DivergenceBounds,
                      criterion: SuccessCriterion) -> dict:
    """The sections that :func:`read_run_settings` reads back."""
    return {"metrics": {key: getattr(settings, name) for key, name in METRIC_SETTING_KEYS.items()},
            "divergence": dataclasses.asdict(bounds),
            "success": {"max_recovery_time_s": criterion.max_recovery_time_s,
                        "channels": list(criterion.channels)}}


def _check_parameter(name: str, spec: Any, fail: Callable[[str], None]) -> None:
    if name not in PARAMETER_BY_NAME:
        fail(f"unknown parameter (expected one of {', '.join(PARAMETER_BY_NAME)})")
    param = PARAMETER_BY_NAME[name]
    if not isinstance(spec, dict):
        reason = param.check(spec)
        if reason:
            fail(reason)
        return
    if len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
        fail(f"{spec!r}: expected a value or exactly one of "
             + ", ".join(f'{{"{d}": ...}}' for d in DISTRIBUTIONS))
    kind, args = next(iter(spec.items()))
    if kind in ("grid", "choice"):
        if not isinstance(args, list) or not args:
            fail(f"{kind}: expected a non-empty list of values")
        for value in args:
            reason = param.check(value)
            if reason:
                fail(f"{kind}: {reason}")
        return
    if param.is_text:
        fail(f"{kind}: a text parameter takes a value, grid or choice")
    if not isinstance(args, list) or len(args) != 2 or any(_number()(a) for a in args):
        fail(f"{kind}: expected [{'low, high' if kind == 'uniform' else 'mean, std'}] as two numbers")
    if kind == "uniform":
        if args[0] > args[1]:
            fail(f"uniform: low {args[0]} is above high {args[1]}")
        for bound in args:
            reason = param.check(bound)
            if reason:
                fail(f"uniform: bound {reason}")
    elif args[1] < 0:
        fail(f"normal: std {args[1]} is negative")
