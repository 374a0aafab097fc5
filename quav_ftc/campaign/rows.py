"""A campaign row made concrete: the scenario it runs and the preset it runs with.

This is the one place where campaign parameters meet the core's scenario format, so a row run by
a campaign, exported as a scenario file, or replayed is the same run.

- The base scenario (a paper fault case or a scenario file) gives the reference, the disturbances,
  the initial state and the timing; the campaign's ``duration_s`` / ``sample_time_s`` override
  the timing.
- The row's fault parameters *replace* the base scenario's faults: every channel whose level
  ``rho_<channel>`` is below 1 gets the row's ``fault_profile`` from ``fault_onset_s`` on;
  channels at level 1 stay healthy; ``loss_channel`` (if not ``none``) has rho = 0 for
  ``[loss_start_s, loss_start_s + loss_duration_s]``.
- ``disturbance_scale`` multiplies every disturbance amplitude; ``initial_error_*`` is added to
  the base initial position [m] and attitude [deg].
- ``rotor_fault`` (if not ``none``) replaces the base scenario's rotor faults with one on ``rotor`` from
  ``fault_onset_s`` on (for ``rotor_fault_duration_s``, 0: to the end): ``effectiveness`` at level
  1 - ``rotor_severity`` with the row's ``fault_profile``, ``stuck`` at (1 - ``rotor_severity``) times
  Table 1's hover thrust, ``float``, ``loss``; the ``sensor_*`` parameters add one sensor fault, the
  ``noise_*`` ones white noise on the measured positions and angles, the ``wind_*`` ones Dryden
  turbulence (replacing the base scenario's sensors and wind when set). A seed of -1 is the row's
  sample seed: each sample meets new noise and wind, every grid point of a sample the same.
- ``b0_scale`` is a controller setting, not part of a scenario: it multiplies every input gain
  B0/b0 in the preset (the controller's assumed input gain; the plant's is unchanged).
"""

from __future__ import annotations

import dataclasses
import math

from quav_ftc.campaign.spec import SAMPLE_SEED, CampaignSpec, RunRow
from quav_ftc.core.params import PlantParameters
from quav_ftc.core.rotor_faults import RotorFault, RotorFaults
from quav_ftc.core.scenario import FaultProfile, Faults, Scenario, TotalLoss
from quav_ftc.core.scenario_file import load_scenario, paper_scenario
from quav_ftc.core.sensors import SensorFault, Sensors
from quav_ftc.core.vocabulary import (
    ATTITUDE_CHANNELS,
    CHANNELS,
    FAULT_CASES,
    POSITION_CHANNELS,
)
from quav_ftc.core.wind import DrydenWind

#: Table 1's hover thrust per rotor [N], the unit of a campaign's stuck-rotor thrust.
HOVER_THRUST = PlantParameters().M * PlantParameters().G / 4.0

#: Field names that hold a controller's assumed input gain, wherever they sit in a preset.
INPUT_GAIN_FIELDS = ("B0", "b0")


def base_scenario(spec: CampaignSpec) -> Scenario:
    """The campaign's base scenario with its timing overrides applied.

    Raises
    ------
    ValueError
        The base scenario file cannot be read or is malformed (message names the file).
    """
    name = spec.base_scenario
    if name in FAULT_CASES:
        base = paper_scenario(name)
    else:
        base = load_scenario(spec.resolve(name))
    changes = {}
    if spec.duration_s is not None:
        changes["duration"] = float(spec.duration_s)
    if spec.sample_time_s is not None:
        changes["sample_time"] = float(spec.sample_time_s)
    return dataclasses.replace(base, **changes) if changes else base


def row_scenario(base: Scenario, row: RunRow, campaign_name: str = "campaign"
                 ) -> Scenario:
    """The scenario that run ``row`` simulates, derived from ``base`` (see the module docstring)."""
    v = row.values
    initial = base.initial
    initial = dataclasses.replace(
        initial,
        position_m=tuple(p + v[f"initial_error_{c}"] for p, c in zip(initial.position_m, POSITION_CHANNELS)),
        attitude_deg=tuple(a + v[f"initial_error_{c}"] for a, c in zip(initial.attitude_deg, ATTITUDE_CHANNELS)),
    )
    scale = v["disturbance_scale"]
    disturbances = dataclasses.replace(base.disturbances, channels={
        channel: tuple(dataclasses.replace(term, amplitude=term.amplitude * scale) for term in terms)
        for channel, terms in base.disturbances.channels.items()})
    return dataclasses.replace(
        base,
        name=f"{campaign_name}_run{row.run_id}",
        description=(f"Run {row.run_id} of campaign {campaign_name!r} (sample {row.sample}, seed "
                     f"{row.seed}); controller {v['controller']}, backend {v['backend']}, "
                     f"b0_scale {v['b0_scale']!r}."),
        initial=initial,
        disturbances=disturbances,
        faults=row_faults(row),
        rotor_faults=row_rotor_faults(row) if v["rotor_fault"] != "none" else base.rotor_faults,
        sensors=row_sensors(row) or base.sensors,
        wind=row_wind(row) or base.wind,
    )


def _end(onset: float, duration: float) -> float:
    return onset + duration if duration > 0 else math.inf


def _seed(row: RunRow, name: str) -> int:
    return row.seed if row[name] == SAMPLE_SEED else int(row[name])


def row_rotor_faults(row: RunRow) -> RotorFaults:
    """The rotor fault of ``row`` (its ``rotor_*`` parameters; none for ``rotor_fault`` none)."""
    v = row.values
    kind = v["rotor_fault"]
    if kind == "none":
        return RotorFaults()
    onset, severity = v["fault_onset_s"], v["rotor_severity"]
    fault = RotorFault(
        rotor=int(v["rotor"]), type=kind, onset=onset, end=_end(onset, v["rotor_fault_duration_s"]),
        profile=_profile(v["fault_profile"], 1.0 - severity, v) if kind == "effectiveness" else None,
        thrust=(1.0 - severity) * HOVER_THRUST if kind == "stuck" else 0.0)
    return RotorFaults((fault,))


def row_sensors(row: RunRow) -> Sensors | None:
    """The sensor fault and noise of ``row``, or None when it has neither."""
    v = row.values
    faults = []
    if v["sensor_fault"] != "none":
        onset = v["fault_onset_s"]
        faults.append(SensorFault(v["sensor_state"], v["sensor_fault"], v["sensor_value"], onset,
                                  _end(onset, v["sensor_fault_duration_s"])))
    for names, key in ((POSITION_CHANNELS, "noise_position_density"), (ATTITUDE_CHANNELS, "noise_attitude_density")):
        if v[key] > 0:
            faults += [SensorFault(name, "noise", v[key]) for name in names]
    return Sensors(seed=_seed(row, "noise_seed"), faults=tuple(faults)) if faults else None


def row_wind(row: RunRow) -> DrydenWind | None:
    """The Dryden turbulence of ``row``, or None without wind."""
    v = row.values
    if v["wind_w20_m_s"] <= 0:
        return None
    return DrydenWind(seed=_seed(row, "wind_seed"), w20=v["wind_w20_m_s"], drag_rate=v["wind_drag_rate"])


def row_faults(row: RunRow) -> Faults:
    """The effectiveness faults of ``row``: its profile on every channel below level 1, and its
    total-loss interval."""
    v = row.values
    profiles = {}
    for channel in CHANNELS:
        level = v[f"rho_{channel}"]
        if level < 1.0:
            profiles[channel] = _profile(v["fault_profile"], level, v)
    losses = ()
    if v["loss_channel"] != "none" and v["loss_duration_s"] > 0:
        losses = (TotalLoss(channel=v["loss_channel"], start=v["loss_start_s"],
                            end=v["loss_start_s"] + v["loss_duration_s"]),)
    return Faults(onset=v["fault_onset_s"], profiles=profiles, losses=losses)


def _profile(kind: str, level: float, v: dict) -> FaultProfile:
    if kind == "step":
        return FaultProfile(type="step", value=level)
    if kind == "ramp":
        return FaultProfile(type="ramp", value=level, duration=v["ramp_time_s"])
    if kind == "sine":
        # Measured from the onset, so the sampled onset time decides where the sine starts.
        return FaultProfile(type="sine", base=level, amplitude=v["sine_amplitude"],
                            frequency=v["sine_rate_rad_s"], time="since_onset")
    return FaultProfile(type="intermittent", value=level, period=v["intermittent_period_s"],
                        duty=v["intermittent_duty"])


def scale_input_gains(config, factor: float):
    """A copy of a (frozen dataclass) preset with every B0/b0 field multiplied by ``factor``.

    Walks nested dataclasses, tuples and dicts, so it does not depend on how the preset groups
    its per-channel gains.
    """
    if factor == 1.0:
        return config
    return _scaled(config, factor)


def _scaled(value, factor: float):
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        changes = {}
        for f in dataclasses.fields(value):
            current = getattr(value, f.name)
            if f.name in INPUT_GAIN_FIELDS and isinstance(current, (int, float)):
                changes[f.name] = current * factor
            else:
                scaled = _scaled(current, factor)
                if scaled is not current:
                    changes[f.name] = scaled
        return dataclasses.replace(value, **changes) if changes else value
    if isinstance(value, tuple):
        items = tuple(_scaled(item, factor) for item in value)
        return items if any(a is not b for a, b in zip(items, value)) else value
    if isinstance(value, dict):
        items = {k: _scaled(item, factor) for k, item in value.items()}
        return items if any(items[k] is not value[k] for k in value) else value
    return value
