"""The parameters of the quadrotor FMUs and their mapping onto the core's presets and scenarios.

One definition serves the slaves (which declare and read these parameters) and whoever writes
parameter values for them (SSP parameter sets, tests):

- :data:`CONTROLLER_PARAMETERS`, generated from the :class:`~quav_ftc.core.presets.Preset` dataclass:
  one parameter per preset field the controller reads, per channel for the gains
  (``eso_M1_X``, ``feedback_l2_psi``, ``leso_wo_Z``, ``adrc_R_theta``, ``input_limits_phi``, ...).
  :func:`controller_parameter_values` gives a preset's values, :func:`resolve_preset` builds a
  preset back from the parameters a host set (the defaults rule of docs/fmus.md: a parameter the
  host set counts, whatever its value; one it did not set takes the value of the named preset).
- :func:`plant_parameter_values`, :func:`scenario_parameter_values` and :func:`scenario_document`
  do the same for the plant and the scenario; :func:`scenario_json_parameters` passes any core
  scenario whole through the Scenario FMU's ``scenario_json`` parameter.

FMI start values must be finite, so an unbounded per-channel limit (``inf`` in the core) is the
parameter value 0.

Selectors: every choice among names (``controller``, ``preset``, ``coupling``, ``closure``,
``fault_case``, ...) is an FMI 2.0 Enumeration (:data:`SELECTORS`: parameter -> :class:`Selector`,
its declared type and items, the core's vocabulary in order, values 1..N). The value mappings give
the item's *value* (an ``int``), which is what a host sets with ``fmi2SetInteger`` and what an SSP
parameter set binds as ``ssv:Integer``; the slaves read the item's *name*, and the functions that
read parameter values (:func:`resolve_preset`, :func:`scenario_document`) take either.
"""

from __future__ import annotations

import dataclasses
import json
import math

from quav_ftc.core.params import PlantParameters
from quav_ftc.core.presets import PRESET_NAMES, Preset, get_preset
from quav_ftc.core.rotors import ROTOR_SATURATIONS, RotorParameters
from quav_ftc.core.scenario import PROFILE_KEYS, FaultProfile, HelixReference
from quav_ftc.core.scenario_file import SCENARIO_VERSION, paper_scenario, scenario_from_dict
from quav_ftc.core.vocabulary import (
    ADRC_RATE_REFERENCES,
    ATTITUDE_REFERENCE_MODES,
    CHANNELS,
    CLOSURES,
    CONTROLLERS,
    FAULT_CASES,
    FEEDBACK_DISCRETISATIONS,
    PLANT_COUPLINGS,
    POSITION_ESO_INPUTS,
    SINE_TIME_ORIGINS,
    STATE_NAMES,
)
from quav_ftc.fmus.interface import channel_unit


@dataclasses.dataclass(frozen=True)
class Selector:
    """A parameter choosing among names: an FMI 2.0 Enumeration of declared type ``type_name``.

    Item ``k`` (from 1) of ``items`` has the value ``k``.
    """

    type_name: str
    items: tuple

    def value(self, choice) -> int:
        """The FMI value (1..N) of ``choice``, an item name or already a value; ValueError otherwise."""
        return self.items.index(self.item(choice)) + 1

    def item(self, choice) -> str:
        """The item name of ``choice``, an item name or an item value (1..N); ValueError otherwise."""
        if isinstance(choice, str) and choice in self.items:
            return choice
        if isinstance(choice, int) and not isinstance(choice, bool) and 1 <= choice <= len(self.items):
            return self.items[choice - 1]
        raise ValueError(f"{choice!r}: choose one of {self.items} (or its value 1..{len(self.items)})")


#: Every selector parameter of the three FMUs: parameter name -> its Enumeration type and items.
SELECTORS = {
    "controller": Selector("Controller", CONTROLLERS),
    "preset": Selector("Preset", PRESET_NAMES),
    "coupling": Selector("Coupling", PLANT_COUPLINGS),
    "rotor_saturation": Selector("RotorSaturation", ROTOR_SATURATIONS),
    "feedback_discretisation": Selector("FeedbackDiscretisation", FEEDBACK_DISCRETISATIONS),
    "closure": Selector("Closure", CLOSURES),
    "adrc_rate_reference": Selector("AdrcRateReference", ADRC_RATE_REFERENCES),
    "attitude_reference": Selector("AttitudeReference", ATTITUDE_REFERENCE_MODES),
    "position_eso_input": Selector("PositionEsoInput", POSITION_ESO_INPUTS),
    "fault_case": Selector("FaultCase", FAULT_CASES),
    "fault_time_origin": Selector("FaultTimeOrigin", SINE_TIME_ORIGINS),
}


def choice_name(parameter: str, value) -> str:
    """The item name of selector ``parameter``'s ``value`` (a name or a value); ValueError naming the parameter."""
    try:
        return SELECTORS[parameter].item(value)
    except ValueError as exc:
        raise ValueError(f"parameter {parameter} = {exc}") from None

#: The preset whose values are the controller parameters' start values.
DEFAULT_PRESET = "paper"
#: Preset fields the controller does not read (plant side or identification) or that come from the step size.
NOT_CONTROLLER_FIELDS = frozenset({"name", "description", "coupling", "sample_time", "plant_substeps", "plant",
                                   "rotors"})
#: Prefix of the per-channel gain parameters of each per-channel Preset field.
GAIN_PREFIX = {"eso": "eso", "feedback": "feedback", "linear_eso": "leso", "adrc_law": "adrc"}
_GAIN_GROUP_TEXT = {"eso": "fixed-time ESO (eq. 11)", "feedback": "fixed-time feedback (eq. 15)",
                    "linear_eso": "linear ESO (eq. 10)", "adrc_law": "ADRC law and tracking differentiator (eq. 10)"}
#: Units of gains with an SI unit; the others multiply fractional powers of the channel's error
#: (their unit depends on channel and exponent) and are declared "1".
_GAIN_UNITS = {("linear_eso", "wo"): "rad/s", ("adrc_law", "wc"): "rad/s", ("adrc_law", "h0"): "s"}
_FIELD_TEXT = {
    "feedback_discretisation": ("", "cc2: eq. (15) sampled 'explicit' (as printed) or 'implicit' (backward-Euler consistent)"),
    "closure": ("", "cc1/cc2: how Z3 and B0 enter the applied input, 'input_gain' or 'law_gain'"),
    "adrc_rate_reference": ("", "adrc/cc1: the law's rate reference, 'td' (TD output v2) or 'none' (0, as printed)"),
    "attitude_reference": ("", "cc2: theta_d/phi_d derivatives from a 'tracking_differentiator' or 'zero'"),
    "attitude_td_R": ("1", "cc2: speed factor of the attitude-reference tracking differentiator"),
    "attitude_td_h0": ("s", "cc2: filter factor of the attitude-reference tracking differentiator"),
    "position_eso_input": ("", "what the position ESOs are fed: the 'commanded' or the 'realised' virtual control"),
    "min_vertical_accel": ("m/s2", "lower bound on U_Z fed to the attitude inverse solution (AISC)"),
    "max_tilt": ("rad", "bound on |theta_d| and |phi_d|"),
    "eso_substeps": ("", "forward-Euler sub-steps of every ESO per sample (>= 1)"),
    "input_limits": ("1", "bound on |u| of the channel's applied input (unit of that input)"),
    "hover_initial_estimate": ("", "start the Z channel's Z3 at its hover value (gravity) instead of 0"),
}


@dataclasses.dataclass(frozen=True)
class PresetParameter:
    """One controller FMU parameter mapped onto a preset field.

    ``channel`` >= 0 for per-channel fields; ``gain`` names the field of a per-channel gains
    dataclass (empty for per-channel numbers such as ``input_limits``). ``selector`` is set for a
    choice (an Enumeration, :data:`SELECTORS`); its ``start`` is then the item's name.
    """
    name: str
    field: str
    start: object
    unit: str
    description: str
    channel: int = -1
    gain: str = ""
    selector: Selector | None = None

    def value_in(self, preset):
        """This parameter's value for ``preset`` (FMI encoding: inf -> 0, a choice as its item's value)."""
        if self.field == "plant":
            return preset.plant.M
        value = getattr(preset, self.field)
        if self.selector is not None:
            return self.selector.value(value)
        if self.channel < 0:
            return value
        value = value[self.channel]
        if self.gain:
            return getattr(value, self.gain)
        return 0.0 if value == math.inf else value


def _controller_parameters() -> tuple:
    preset = get_preset(DEFAULT_PRESET)
    out = [PresetParameter("M", "plant", preset.plant.M, "kg", "vehicle mass the AISC assumes")]
    for preset_field in dataclasses.fields(preset):
        name = preset_field.name
        if name in NOT_CONTROLLER_FIELDS:
            continue
        value = getattr(preset, name)
        unit, text = _FIELD_TEXT.get(name, ("1", f"preset field {name}"))
        if isinstance(value, tuple) and not dataclasses.is_dataclass(value[0]):
            for i, channel in enumerate(CHANNELS):
                start, note = (0.0, " (0: unbounded)") if value[i] == math.inf else (value[i], "")
                out.append(PresetParameter(f"{name}_{channel}", name, start, unit, f"{text}, channel {channel}{note}", i))
        elif isinstance(value, tuple):
            for i, channel in enumerate(CHANNELS):
                for gain in dataclasses.fields(value[i]):
                    gain_unit = (channel_unit(channel, 0) if gain.name == "tanh_width"
                                 else _GAIN_UNITS.get((name, gain.name), "1"))
                    out.append(PresetParameter(
                        f"{GAIN_PREFIX.get(name, name)}_{gain.name}_{channel}", name, getattr(value[i], gain.name),
                        gain_unit, f"{_GAIN_GROUP_TEXT.get(name, name)}, channel {channel}: {gain.name}", i,
                        gain.name))
        elif isinstance(value, str):
            if name not in SELECTORS:
                raise ValueError(f"Preset field {name!r} is a choice without an Enumeration type in SELECTORS")
            out.append(PresetParameter(name, name, value, unit, text, selector=SELECTORS[name]))
        else:
            out.append(PresetParameter(name, name, value, unit, text))
    return tuple(out)


CONTROLLER_PARAMETERS = _controller_parameters()


def controller_parameter_values(preset) -> dict:
    """``{parameter: value}`` of every controller parameter for ``preset`` (a Preset or a preset name).

    With ``preset`` (the Enumeration) included, so that applying them reproduces the preset. Choices
    are their items' values (ints: ``ssv:Integer`` in a parameter set).
    """
    preset = get_preset(preset) if isinstance(preset, str) else preset
    values = {"preset": SELECTORS["preset"].value(preset.name if preset.name in PRESET_NAMES else DEFAULT_PRESET)}
    values.update({p.name: p.value_in(preset) for p in CONTROLLER_PARAMETERS})
    return values


def resolve_preset(preset_name: str, set_parameters) -> Preset:
    """The preset ``preset_name`` with every controller parameter the host set applied (the defaults rule).

    Parameters
    ----------
    preset_name : str or int
        The ``preset`` parameter: the item's name or its value.
    set_parameters : mapping
        ``{parameter name: value}`` of the parameters the host set, and only those: each
        controller parameter among them (:data:`CONTROLLER_PARAMETERS`) replaces the preset's
        value, whatever its value (the preset's own, or the start value, too); a choice may be
        given by name or by value. Other names (the FMU's ``preset`` and ``controller``, its
        inputs) are ignored.

    Returns
    -------
    Preset
        ``get_preset(preset_name)`` itself when the parameters change nothing, else a copy named
        ``<preset_name>+fmu_parameters``.

    Raises
    ------
    ValueError
        Unknown preset, non-finite value, or a value the core's Preset rejects (its message).
    """
    preset_name = choice_name("preset", preset_name)
    base = get_preset(preset_name)
    changes, per_channel = {}, {}
    for p in CONTROLLER_PARAMETERS:
        if p.name not in set_parameters:
            continue
        value = set_parameters[p.name]
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"parameter {p.name} = {value!r} is not finite")
        if p.field == "plant":
            if not 0.0 < value < math.inf:
                raise ValueError(f"parameter M = {value!r}: the mass must be a finite number > 0")
            changes["plant"] = dataclasses.replace(base.plant, M=value)
        elif p.channel >= 0 and not p.gain:
            per_channel.setdefault(p.field, {})[p.channel] = math.inf if value == 0.0 else value
        elif p.channel >= 0:
            per_channel.setdefault(p.field, {}).setdefault(p.channel, {})[p.gain] = value
        elif p.selector is not None:
            changes[p.field] = choice_name(p.name, value)
        else:
            changes[p.field] = value
    for field, channels in per_channel.items():
        values = list(getattr(base, field))
        for i, change in channels.items():
            values[i] = dataclasses.replace(values[i], **change) if isinstance(change, dict) else change
        changes[field] = tuple(values)
    if not changes:
        return base
    try:
        resolved = dataclasses.replace(base, **changes)
    except ValueError as exc:
        raise ValueError(f"parameters: {exc}") from None
    return base if resolved == base else dataclasses.replace(resolved, name=f"{base.name}+fmu_parameters")


# ---------------------------------------------------------------------------- plant
#: The plant's Table 1 parameters (the fields of :class:`~quav_ftc.core.params.PlantParameters`), FMU parameters
#: of the same names.
PLANT_TABLE1 = tuple(field.name for field in dataclasses.fields(PlantParameters))
#: The rotors coupling's airframe (the numeric fields of :class:`~quav_ftc.core.rotors.RotorParameters`), Plant FMU
#: parameters of the same names; its ``saturation`` is the Enumeration parameter ``rotor_saturation``.
PLANT_ROTOR_PARAMETERS = tuple(field.name for field in dataclasses.fields(RotorParameters)
                               if field.name != "saturation")


def rotor_parameters(value_of) -> RotorParameters:
    """The core's :class:`~quav_ftc.core.rotors.RotorParameters` of Plant FMU parameter values (``value_of``:
    ``name -> value``, ``rotor_saturation`` by item name or value); ValueError naming a bad one."""
    return RotorParameters(**{name: float(value_of(name)) for name in PLANT_ROTOR_PARAMETERS},
                           saturation=choice_name("rotor_saturation", value_of("rotor_saturation")))


def plant_parameter_values(preset, initial_state) -> dict:
    """QuadrotorPlant parameters for ``preset`` (Table 1 values, coupling, RK4 sub-steps) and ``initial_state`` (12,).

    ``max_substep`` is 0: exactly ``preset.plant_substeps`` RK4 steps per communication step, as
    the reference simulator takes per sample.
    """
    preset = get_preset(preset) if isinstance(preset, str) else preset
    values = {name: float(getattr(preset.plant, name)) for name in PLANT_TABLE1}
    values.update({"coupling": SELECTORS["coupling"].value(preset.coupling), "substeps": int(preset.plant_substeps),
                   "max_substep": 0.0})
    values.update({name: float(getattr(preset.rotors, name)) for name in PLANT_ROTOR_PARAMETERS})
    values["rotor_saturation"] = SELECTORS["rotor_saturation"].value(preset.rotors.saturation)
    values.update({f"initial_{name}": float(v) for name, v in zip(STATE_NAMES, initial_state)})
    return values


# ---------------------------------------------------------------------------- scenario
#: Slots of eq. (37) per channel, in the order the terms are summed: a sgn(sin(w t)) term and two cosines.
DISTURBANCE_SLOTS = (("sign", "sign_sin"), ("cos1", "cos"), ("cos2", "cos"))
#: The helix reference's fields (eq. 38), Scenario FMU parameters ``reference_<key>``.
REFERENCE_KEYS = tuple(field.name for field in dataclasses.fields(HelixReference))
#: The sine fault's numbers (eq. 41-42), Scenario FMU parameters ``fault_<key>_<channel>`` (its ``time`` is
#: the one ``fault_time_origin``).
SINE_FAULT_KEYS = tuple(key for key in PROFILE_KEYS["sine"] if key != "time")
#: Fault profiles the Scenario FMU expresses, per fault case.
_CASE_PROFILE = {"constant": "step", "time_varying": "sine"}


def scenario_parameter_values(scenario) -> dict:
    """Scenario FMU parameters reproducing a core :class:`~quav_ftc.core.scenario.Scenario`.

    Every fault parameter is given (the step values and the sine; those of the other case keep
    the paper's values), so parameter sets built from it replace each other completely.

    Raises
    ------
    ValueError
        When the scenario leaves the paper's family: fault profiles other than steps or sines (one
        kind for all faulty channels; healthy channels are fine), per-profile onsets, total
        losses, sines with different time origins, or disturbance terms that do not fit
        :data:`DISTURBANCE_SLOTS`.
    """
    profiles = scenario.faults.profiles
    kinds = {p.type for p in profiles.values()}
    if not profiles:
        case = "none"
    elif len(kinds) == 1 and kinds <= set(_CASE_PROFILE.values()):
        case = "constant" if kinds == {"step"} else "time_varying"
    else:
        raise ValueError(f"scenario {scenario.name!r}: its faults ({', '.join(sorted(kinds))}) are neither none, "
                         "steps nor sines (one kind for all faulty channels)")
    if scenario.faults.losses or any(p.onset is not None for p in profiles.values()):
        raise ValueError(f"scenario {scenario.name!r}: per-profile onsets and total losses have no Scenario FMU "
                         "parameter")
    # A healthy channel of the active case is a step to 1 or a sine of amplitude 0 around 1 (rho = 1
    # exactly); the other case's parameters keep the paper's values.
    healthy = {"step": FaultProfile(type="step", value=1.0),
               "sine": FaultProfile(type="sine", base=1.0, amplitude=0.0, frequency=1.0)}
    step = dict(paper_scenario("constant").faults.profiles)
    sine = dict(paper_scenario("time_varying").faults.profiles)
    active = step if case == "constant" else sine if case == "time_varying" else {}
    for channel in CHANNELS if active else ():
        active[channel] = profiles.get(channel, healthy[_CASE_PROFILE[case]])
    origins = {p.time for p in profiles.values() if p.type == "sine"} or {sine[CHANNELS[0]].time}
    if len(origins) != 1:
        raise ValueError(f"scenario {scenario.name!r}: the sine faults mix time origins {sorted(origins)}")
    values = {"fault_case": SELECTORS["fault_case"].value(case), "fault_onset": float(scenario.faults.onset),
              "fault_time_origin": SELECTORS["fault_time_origin"].value(origins.pop()),
              "duration": float(scenario.duration), "sample_time": float(scenario.sample_time),
              "disturbance_start": float(scenario.disturbances.start),
              "disturbance_end": float(scenario.disturbances.end)}
    for channel in CHANNELS:
        values[f"fault_value_{channel}"] = float(step[channel].value)
        for key in SINE_FAULT_KEYS:
            values[f"fault_{key}_{channel}"] = float(getattr(sine[channel], key))
    for channel in CHANNELS:
        terms = list(scenario.disturbances.channels.get(channel, ()))
        for slot, kind in DISTURBANCE_SLOTS:
            term = terms.pop(0) if terms and terms[0].type == kind else None
            values[f"disturbance_{slot}_amplitude_{channel}"] = float(term.amplitude) if term else 0.0
            values[f"disturbance_{slot}_frequency_{channel}"] = float(term.frequency) if term else 0.0
        if terms:
            raise ValueError(f"scenario {scenario.name!r}: the disturbance of {channel} does not fit the slots "
                             f"{[kind for _, kind in DISTURBANCE_SLOTS]} of the Scenario FMU")
    reference = scenario.reference_spec
    values.update({f"reference_{key}": float(getattr(reference, key))
                   for key in REFERENCE_KEYS})
    return values


def sensor_parameter_values(scenario) -> dict:
    """Plant FMU parameters of the measurement block for a core scenario: its ``sensors`` (the scenario file's
    ``sensors`` object as JSON, ``""`` without sensor faults) on its sample grid."""
    sensors = scenario.to_dict().get("sensors")
    return {"sensors_json": json.dumps(sensors, separators=(",", ":")) if sensors else "",
            "sensor_sample_time": float(scenario.sample_time), "sensor_duration": float(scenario.duration)}


def sensor_scenario(sensors_json: str, sample_time: float, duration: float):
    """The core scenario carrying the Plant FMU's sensor parameters (only its ``sensors`` and sample grid count),
    read by the core's scenario reader; ValueError naming the bad parameter or element."""
    try:
        sensors = json.loads(sensors_json)
    except json.JSONDecodeError as exc:
        raise ValueError(f"parameter sensors_json is not valid JSON (line {exc.lineno}, column {exc.colno}: "
                         f"{exc.msg})") from None
    document = {"version": SCENARIO_VERSION, "name": "sensors", "duration": duration, "sample_time": sample_time,
                "sensors": sensors}
    try:
        return scenario_from_dict(document, "parameter sensors_json")
    except ValueError as exc:   # the reader's message, without its frames (an FMU logs the traceback)
        raise ValueError(str(exc)) from None


def scenario_json_parameters(scenario) -> dict:
    """The ``scenario_json`` parameter carrying any core scenario whole (ramps, losses, ... included)."""
    return {"scenario_json": json.dumps(scenario.to_dict(), separators=(",", ":"))}


def _scenario_start() -> dict:
    return {**scenario_parameter_values(paper_scenario("constant")), "scenario_json": ""}


def scenario_document(value_of) -> dict:
    """The core scenario document (JSON schema of quav_ftc.core.scenario) of Scenario FMU parameter values.

    ``value_of``: ``parameter name -> current value`` (``fault_case`` and ``fault_time_origin`` by
    item name or value). A non-empty ``scenario_json`` is the whole document; every other parameter
    must then keep its start value (:data:`SCENARIO_START`). Disturbance terms with amplitude 0 are
    left out.

    Raises
    ------
    ValueError
        Unknown choices, ``scenario_json`` that is not a JSON object, or a parameter set besides it.
    """
    text = value_of("scenario_json")
    if text:
        changed = [name for name, start in SCENARIO_START.items()
                   if name != "scenario_json" and _fmi_value(name, value_of(name)) != start]
        if changed:
            raise ValueError(f"parameter scenario_json defines the whole scenario, but {changed[0]} was set too "
                             f"({value_of(changed[0])!r}, start value {SCENARIO_START[changed[0]]!r}); set one or "
                             "the other")
        try:
            document = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"parameter scenario_json is not valid JSON (line {exc.lineno}, column {exc.colno}: "
                             f"{exc.msg})") from None
        if not isinstance(document, dict):
            raise ValueError(f"parameter scenario_json must hold a JSON object, not {type(document).__name__}")
        return document
    case, origin = choice_name("fault_case", value_of("fault_case")), choice_name("fault_time_origin",
                                                                                  value_of("fault_time_origin"))
    profiles = {}
    for channel in CHANNELS if case != "none" else ():
        if case == "constant":
            profiles[channel] = {"type": "step", "value": value_of(f"fault_value_{channel}")}
        else:
            profiles[channel] = {"type": "sine", "time": origin,
                                 **{key: value_of(f"fault_{key}_{channel}") for key in SINE_FAULT_KEYS}}
    disturbances = {}
    for channel in CHANNELS:
        terms = [{"type": kind, "amplitude": value_of(f"disturbance_{slot}_amplitude_{channel}"),
                  "frequency": value_of(f"disturbance_{slot}_frequency_{channel}")}
                 for slot, kind in DISTURBANCE_SLOTS if value_of(f"disturbance_{slot}_amplitude_{channel}") != 0.0]
        if terms:
            disturbances[channel] = terms
    return {
        "version": 1,
        "name": f"fmu_{case}",
        "duration": value_of("duration"),
        "sample_time": value_of("sample_time"),
        "reference": {"type": "helix", **{key: value_of(f"reference_{key}")
                                          for key in REFERENCE_KEYS}},
        "disturbances": {"start": value_of("disturbance_start"), "end": value_of("disturbance_end"),
                         "channels": disturbances},
        "faults": {"onset": value_of("fault_onset"), "profiles": profiles},
    }


def _fmi_value(name: str, value):
    """``value`` as its FMI value: a selector's item value (a name or a value given), any other unchanged."""
    if name in SELECTORS:
        try:
            return SELECTORS[name].value(value)
        except ValueError:
            return value
    return value


#: Start values of the Scenario FMU parameters (FMI values: choices as their items' values): the paper's
#: constant-fault scenario, no scenario_json.
SCENARIO_START = _scenario_start()

__all__ = ["CONTROLLER_PARAMETERS", "REFERENCE_KEYS", "SINE_FAULT_KEYS", "SCENARIO_START", "SELECTORS", "Selector",
           "choice_name", "scenario_json_parameters", "DEFAULT_PRESET", "DISTURBANCE_SLOTS", "GAIN_PREFIX",
           "NOT_CONTROLLER_FIELDS", "PLANT_ROTOR_PARAMETERS", "PresetParameter", "controller_parameter_values",
           "plant_parameter_values", "rotor_parameters", "sensor_parameter_values", "sensor_scenario",
           "resolve_preset", "scenario_document", "scenario_parameter_values"]
