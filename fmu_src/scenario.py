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
"""

from __future__ import annotations

import warnings

from pyfmu_build import Enumeration, Real, RealBlock, Slave, String, VariableGroup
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


class Scenario(Slave):
    """The paper's scenario: reference trajectory, actuator effectiveness faults and disturbances."""

    default_experiment = {"start_time": 0.0, "stop_time": 50.0, "step_size": 1e-3}
    bundle = ("quav_ftc",)

    outputs = _OUTPUTS
    parameters = VariableGroup(_parameters())
    # no inputs at all: no output depends on one, at initialisation (initial_dependencies, from these) neither
    output_dependencies = {name: () for name in _OUTPUTS.names}

    def scenario_document(self) -> dict:
        """The parameters as a core scenario document (the JSON schema of quav_ftc.core.scenario)."""
        return scenario_document(self.__getattribute__)

    def setup(self, start_time):
        with warnings.catch_warnings():
            # a fault outside [0, 1] would be clipped silently by the core: refuse it here
            warnings.simplefilter("error", ScenarioWarning)
            source = "parameter scenario_json" if self.scenario_json else "Scenario FMU parameters"
            try:
                self._scenario = scenario_from_dict(self.scenario_document(), source)
            except ScenarioWarning as exc:
                raise ValueError(f"{exc}".replace("faults.profiles.", "fault parameters of ")) from None
        if self._scenario.sample_count > MAX_TABLE_SAMPLES:
            raise ValueError(f"duration = {self._scenario.duration!r} and sample_time = {self._scenario.sample_time!r} "
                             f"ask for a table of {self._scenario.sample_count} samples (at most {MAX_TABLE_SAMPLES})")
        self._publish(start_time)

    def _publish(self, time: float) -> None:
        _write_outputs(self, self._scenario.signals(time).tolist())

    def step(self, time, step_size):
        self._publish(time + step_size)

    def snapshot(self):
        # The scenario is a pure function of the parameters: keep its document, not its tables.
        return {"document": self._scenario.to_dict()} if hasattr(self, "_scenario") else {}

    def restore(self, snapshot) -> None:
        if "document" in snapshot:
            self._scenario = scenario_from_dict(snapshot["document"], "restored Scenario FMU state")
        else:
            self.__dict__.pop("_scenario", None)
