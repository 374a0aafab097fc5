"""Scenario.fmu: the paper's reference (eq. 38), effectiveness faults (eq. 39-42) and disturbances (eq. 37).

A thin adapter over :class:`quav_ftc.core.scenario.Scenario`: the parameters are assembled into
a scenario document (the JSON schema of the core; :func:`quav_ftc.fmus.parameters.scenario_document`)
and checked by the core's reader, so the FMU and the reference simulator evaluate the very same
functions. The ``scenario_json`` parameter instead takes a whole document, for scenarios outside
the paper's family (ramps, intermittent faults, total losses).

Time semantics: the outputs at communication point ``t`` are the values at ``t`` - after
initialisation the values at the start time, after ``fmi2DoStep(t, h)`` the values at ``t + h``.
A master must therefore hand the scenario's outputs at ``t_k`` to the controller and the plant
for the step from ``t_k`` (a sampled-data loop holds ``r(t_k)``, ``rho(t_k)``, ``F(t_k)`` over
``[t_k, t_k+1)``, as the reference simulator does): in a Gauss-Seidel sweep the scenario is
stepped after its consumers (docs/fmus.md). The outputs at a time are the core scenario's
``signals(t)``: within 1e-9 s of the grid ``k * sample_time`` row k of the core's table of every
signal, filled once (at set-up, by the first lookup) with its vectorised traces on that grid (what
the reference simulator reads, so both see bit-identical values); other times evaluated directly.

An effectiveness profile that asks for rho outside [0, 1] is clipped there, as the core evaluates it
(the reference simulator runs the same clipped values): the FMU logs the core's warning once
(fmi2Warning) and runs. The outputs are checked to be finite after initialisation and each step;
a non-finite one is an fmi2Error naming it and the parameters it comes from.

Rotor faults (the ``rotors`` coupling's, ``rotor_faults`` of a scenario document given in
``scenario_json``): the outputs ``eta_rotor1..4`` and ``stuck_rotor1..4`` are the core scenario's
``rotor_trace`` (healthy without rotor faults: eta 1, stuck -1), on the grid from a table filled by
the first lookup, off it evaluated directly, with the same time semantics as the other outputs.
Sensor faults are not the Scenario's: the Plant FMU's measurement block takes them as parameters
(docs/fmus.md).
"""

from __future__ import annotations

import warnings
from math import isfinite

import numpy as np

from pyfmu_build import Enumeration, Real, RealBlock, Slave, String, VariableGroup
from quav_ftc.core.rotors import HEALTHY_ROTOR_INPUTS, ROTOR_INPUT_NAMES
from quav_ftc.core.scenario_file import ScenarioWarning, scenario_from_dict
from quav_ftc.core.vocabulary import CHANNELS
from quav_ftc.fmus.interface import (
    DISTURBANCE_NAMES,
    EFFECTIVENESS_NAMES,
    REFERENCE_NAMES,
    channel_unit,
    description_of,
    unit_of,
)
from quav_ftc.fmus.parameters import (
    DISTURBANCE_SLOTS,
    REFERENCE_KEYS,
    SCENARIO_START,
    SELECTORS,
    SINE_FAULT_KEYS,
    scenario_document,
)

#: Largest precomputed table (samples) a parameter set may ask for (24 outputs: about 190 MB).
MAX_TABLE_SAMPLES = 1_000_000
#: Start values: the paper's constant-fault scenario (the time-varying fault's sine from its own case).
_START = SCENARIO_START
#: Unit and description of each helix field (:data:`quav_ftc.fmus.parameters.REFERENCE_KEYS`).
_REFERENCE_TEXT = {"radius": ("m", "helix radius"), "angular_rate": ("rad/s", "helix angular rate"),
                   "climb_rate": ("m/s", "climb rate"), "z0": ("m", "initial altitude reference"),
                   "psi_deg": ("deg", "constant yaw reference")}
#: Unit and description of each sine-fault number (:data:`quav_ftc.fmus.parameters.SINE_FAULT_KEYS`).
_SINE_TEXT = {"base": ("1", "mean"), "amplitude": ("1", "amplitude"), "frequency": ("rad/s", "angular frequency")}


def _parameters() -> dict:
    def real(name, unit, description):
        return Real(_START[name], causality="parameter", unit=unit, description=description)

    def choice(name, description):
        selector = SELECTORS[name]
        return Enumeration(_START[name], items=selector.items, declared_type=selector.type_name,
                           causality="parameter", description=description)

    declared = {
        "fault_case": choice("fault_case", "effectiveness fault: 'none', 'constant' (eq. 39-40, fault_value_*) or "
                                           "'time_varying' (eq. 41-42, fault_base_* + fault_amplitude_* "
                                           "sin(fault_frequency_* t))"),
        "fault_onset": real("fault_onset", "s", "time the effectiveness fault starts (rho = 1 before)"),
        "fault_time_origin": choice("fault_time_origin", "time-varying fault: sin of 'absolute' time (eq. 42 as "
                                                         "printed) or of the time 'since_onset'"),
        "disturbance_start": real("disturbance_start", "s", "start of the disturbance window (eq. 37)"),
        "disturbance_end": real("disturbance_end", "s", "end of the disturbance window (eq. 37)"),
    }
    for channel in CHANNELS:
        declared[f"fault_value_{channel}"] = real(
            f"fault_value_{channel}", "1", f"constant fault: effectiveness of {channel} after the onset (eq. 39-40)")
        for key in SINE_FAULT_KEYS:
            unit, text = _SINE_TEXT[key]
            declared[f"fault_{key}_{channel}"] = real(
                f"fault_{key}_{channel}", unit,
                f"time-varying fault: {text} of the effectiveness of {channel} (eq. 41-42)")
    for channel in CHANNELS:
        for slot, kind in DISTURBANCE_SLOTS:
            term = "a sgn(sin(w t))" if kind == "sign_sin" else f"a cos(w t) (term {slot[-1]})"
            declared[f"disturbance_{slot}_amplitude_{channel}"] = real(
                f"disturbance_{slot}_amplitude_{channel}", channel_unit(channel, 2),
                f"eq. (37) disturbance of {channel}: amplitude a of {term}; 0 removes the term")
            declared[f"disturbance_{slot}_frequency_{channel}"] = real(
                f"disturbance_{slot}_frequency_{channel}", "rad/s",
                f"eq. (37) disturbance of {channel}: angular frequency w of {term}")
    for key in REFERENCE_KEYS:
        unit, text = _REFERENCE_TEXT[key]
        declared[f"reference_{key}"] = real(f"reference_{key}", unit, f"eq. (38) reference: {text}")
    declared["duration"] = real("duration", "s", "scenario duration: values on the grid k * sample_time up to it "
                                "come from a table filled once (later times are evaluated directly)")
    declared["sample_time"] = real("sample_time", "s", "grid of that table (the paper's sample time)")
    declared["scenario_json"] = String("", causality="parameter",
                                       description="a whole scenario document (the JSON of a quav-ftc scenario "
                                                   "file: ramps, intermittent faults, losses, any eq. 37 terms); when "
                                                   "set, every other parameter keeps its start value")
    return declared


#: In the order of the core scenario's ``signals(t)``.
_OUTPUTS = RealBlock(REFERENCE_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES, "output", units=unit_of,
                     descriptions=description_of)
_write_outputs = _OUTPUTS.write
_ROTOR_OUTPUTS = RealBlock(ROTOR_INPUT_NAMES, "output", units=unit_of, descriptions=description_of)
_write_rotor_outputs = _ROTOR_OUTPUTS.write


class Scenario(Slave):
    """The paper's scenario: reference trajectory, actuator effectiveness faults and disturbances."""

    default_experiment = {"start_time": 0.0, "stop_time": 50.0, "step_size": 1e-3}
    bundle = ("quav_ftc",)

    outputs = _OUTPUTS
    rotor_outputs = _ROTOR_OUTPUTS
    parameters = VariableGroup(_parameters())
    # no inputs at all: no output depends on one, at initialisation (initial_dependencies, from these) neither
    output_dependencies = {name: () for name in _OUTPUTS.names + _ROTOR_OUTPUTS.names}

    def scenario_document(self) -> dict:
        """The parameters as a core scenario document (the JSON schema of quav_ftc.core.scenario)."""
        return scenario_document(self.__getattribute__)

    def _built_scenario(self):
        """``(scenario, document)`` of the parameters, checked; the core's warnings (a fault clipped to [0, 1])
        logged once per instance."""
        source = "parameter scenario_json" if self.scenario_json else "Scenario FMU parameters"
        document = self.scenario_document()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ScenarioWarning)
            scenario = scenario_from_dict(document, source)
        for warning in caught:
            self._warn_once(str(warning.message).replace("faults.profiles.", "fault parameters of "))
        if scenario.sample_count > MAX_TABLE_SAMPLES:
            raise ValueError(f"duration = {scenario.duration!r} and sample_time = {scenario.sample_time!r} "
                             f"ask for a table of {scenario.sample_count} samples (at most {MAX_TABLE_SAMPLES})")
        return scenario, document

    def _warn_once(self, message: str) -> None:
        warned = self.__dict__.setdefault("_warned", [])
        if message not in warned:
            warned.append(message)
            self.log(message, "warning")

    def setup(self, start_time):
        self._scenario, self._document = self._built_scenario()
        self._finite_table = self._checked_table = 0
        self._rotor_table = None
        if not self._scenario.rotor_faults.faults:   # healthy rotors throughout: written once (and kept in FMU states)
            _write_rotor_outputs(self, HEALTHY_ROTOR_INPUTS)
        self._publish(start_time)

    def _publish(self, time: float) -> None:
        row = self._scenario.signals(time)
        values = row.tolist()
        # On the grid the row is a view of the core's table of every sample (Scenario.signals), checked to be finite
        # once, when first seen; other values are checked here (a finite sum proves every value finite, and the
        # search finds none when finite values overflowed the sum).
        if id(row.base) != self._finite_table and not self._finite(row.base) and not isfinite(sum(values)) \
                and (bad := _OUTPUTS.first_non_finite(values)) is not None:
            raise ValueError(self._non_finite(bad, values, time))
        _write_outputs(self, values)
        if self._scenario.rotor_faults.faults:
            self._publish_rotors(time)

    def _publish_rotors(self, time: float) -> None:
        """The rotor outputs at ``time`` (the scenario has rotor faults): row k of the core's ``rotor_trace`` on the
        grid (the table filled by the first lookup), the direct evaluation off it."""
        scenario = self._scenario
        k = scenario.grid_index(time)
        if k is None:
            _write_rotor_outputs(self, scenario.rotor_trace(time)[0].tolist())
            return
        if self._rotor_table is None:
            self._rotor_table = scenario.rotor_trace(scenario.times()).tolist()
        _write_rotor_outputs(self, self._rotor_table[k])

    def _finite(self, table) -> bool:
        """Whether ``table`` (a row's base: the core's signal table, or None off the grid) is finite throughout. The
        slave keeps the table's id, not the table (the core scenario owns it as long as it is ``_scenario``)."""
        if table is None or id(table) == self._checked_table:
            return False
        self._checked_table = id(table)
        if not np.isfinite(table).all():
            return False
        self._finite_table = id(table)
        return True

    def _non_finite(self, name: str, values, time: float) -> str:
        value = values[_OUTPUTS.names.index(name)]
        channel = name.split("_")[1] if name.startswith(("rho_", "F_")) else None
        if self.scenario_json:
            where = (f"faults.profiles.{channel}" if name.startswith("rho_") else
                     f"disturbances.channels.{channel}" if channel else "reference")
            cause = f"check {where} of parameter scenario_json"
        else:
            prefix = ("fault_" if name.startswith("rho_") else "disturbance_" if channel else "reference_")
            related = [(key, self.__dict__[key]) for key in Scenario.parameters.variables
                       if key.startswith(prefix) and (channel is None or key.endswith(f"_{channel}"))]
            ranked = sorted((pair for pair in related if isinstance(pair[1], float)), key=lambda pair: -abs(pair[1]))
            cause = "its parameters of largest magnitude: " + ", ".join(f"{key} = {number!r}"
                                                                         for key, number in ranked[:3])
        return f"output {name} = {value!r} at t={time!r} is not finite; {cause}"

    def step(self, time, step_size):
        self._publish(time + step_size)

    # ------------------------------------------------------------------ FMU state
    def snapshot(self):
        # The scenario is a pure function of the parameters (restore rebuilds it from them, or keeps it and its
        # table when they are unchanged): only the warnings already logged are state besides.
        return {"warned": list(self.__dict__.get("_warned", []))} if "_scenario" in self.__dict__ else {}

    def restore(self, snapshot) -> None:
        if snapshot == {}:
            for name in ("_scenario", "_document", "_finite_table", "_checked_table", "_rotor_table"):
                self.__dict__.pop(name, None)
            return
        if type(snapshot) is not dict or set(snapshot) != {"warned"} or type(snapshot["warned"]) is not list \
                or any(type(text) is not str for text in snapshot["warned"]):
            raise ValueError("the Scenario snapshot is not {'warned': [messages]}")
        self._warned = list(snapshot["warned"])
        if "_scenario" in self.__dict__ and self.scenario_document() == self.__dict__.get("_document"):
            return
        self._scenario, self._document = self._built_scenario()
        self._finite_table = self._checked_table = 0
        self._rotor_table = None
