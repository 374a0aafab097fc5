"""Scenario.fmu: the paper's reference (eq. 38), effectiveness faults (eq. 39-42) and disturbances (eq. 37).

A thin adapter over :class:`quav_ftc.core.scenario.Scenario`: the parameters are assembled into
a scenario document (the JSON schema of the core) and checked by the core's reader, so the FMU
and the reference simulator evaluate the very same functions.

Time semantics: the outputs at communication point ``t`` are the values at ``t`` - after
initialisation the values at the start time, after ``fmi2DoStep(t, h)`` the values at ``t + h``.
A master must therefore hand the scenario's outputs at ``t_k`` to the controller and the plant
for the step from ``t_k`` (a sampled-data loop holds ``r(t_k)``, ``rho(t_k)``, ``F(t_k)`` over
``[t_k, t_k+1)``, as the reference simulator does): in a Gauss-Seidel sweep the scenario is
stepped after its consumers (docs/fmus.md). Times within 1e-9 s of the grid ``k * sample_time``
are served from the table the core fills once on that grid, which is also what the reference
simulator reads, so both see bit-identical values.
"""

from __future__ import annotations

import warnings

from pyfmu_build import Real, Slave, String
from quav_ftc.core.params import CHANNELS
from quav_ftc.core.scenario import FAULT_CASES, SINE_TIME_ORIGINS, ScenarioWarning, paper_scenario, scenario_from_dict
from quav_ftc.fmu_interface import (
    DISTURBANCE_NAMES,
    EFFECTIVENESS_NAMES,
    REFERENCE_NAMES,
    RealBlock,
    channel_unit,
)

#: Largest precomputed table (samples) a parameter set may ask for (about 200 MB).
MAX_TABLE_SAMPLES = 1_000_000
#: Slots of eq. (37) per channel, in the order the terms are summed: a sgn(sin(w t)) term and two cosines.
DISTURBANCE_SLOTS = (("sign", "sign_sin"), ("cos1", "cos"), ("cos2", "cos"))

_CONSTANT = paper_scenario("constant")
_TIME_VARYING = paper_scenario("time_varying")


def _disturbance_defaults() -> dict:
    """Slot parameters (amplitude, frequency) of the paper's eq. (37), per channel."""
    defaults = {}
    for channel in CHANNELS:
        terms = list(_CONSTANT.disturbances.channels.get(channel, ()))
        for slot, kind in DISTURBANCE_SLOTS:
            term = terms.pop(0) if terms and terms[0].type == kind else None
            defaults[(slot, channel)] = (term.amplitude, term.frequency) if term else (0.0, 0.0)
        if terms:
            raise RuntimeError(f"the paper's disturbance of {channel} does not fit the slots {DISTURBANCE_SLOTS}")
    return defaults


_DISTURBANCE_DEFAULTS = _disturbance_defaults()


def _parameters() -> dict:
    declared = {
        "fault_case": String("constant", causality="parameter",
                             description="effectiveness fault: 'none', 'constant' (eq. 39-40, fault_value_*) or "
                                         "'time_varying' (eq. 41-42, fault_base_* + fault_amplitude_* "
                                         "sin(fault_frequency_* t))"),
        "fault_onset": Real(_CONSTANT.faults.onset, causality="parameter", unit="s",
                            description="time the effectiveness fault starts (rho = 1 before)"),
        "fault_time_origin": String("absolute", causality="parameter",
                                    description="time-varying fault: sin of 'absolute' time (eq. 42 as printed) "
                                                "or of the time 'since_onset'"),
        "disturbance_start": Real(_CONSTANT.disturbances.start, causality="parameter", unit="s",
                                  description="start of the disturbance window (eq. 37)"),
        "disturbance_end": Real(_CONSTANT.disturbances.end, causality="parameter", unit="s",
                                description="end of the disturbance window (eq. 37)"),
    }
    for channel in CHANNELS:
        declared[f"fault_value_{channel}"] = Real(
            _CONSTANT.faults.profiles[channel].value, causality="parameter", unit="1",
            description=f"constant fault: effectiveness of {channel} after the onset (eq. 39-40)")
        profile = _TIME_VARYING.faults.profiles[channel]
        for key, text in (("base", "mean"), ("amplitude", "amplitude"), ("frequency", "angular frequency")):
            declared[f"fault_{key}_{channel}"] = Real(
                getattr(profile, key), causality="parameter", unit="rad/s" if key == "frequency" else "1",
                description=f"time-varying fault: {text} of the effectiveness of {channel} (eq. 41-42)")
    for channel in CHANNELS:
        for slot, kind in DISTURBANCE_SLOTS:
            amplitude, frequency = _DISTURBANCE_DEFAULTS[(slot, channel)]
            term = "a sgn(sin(w t))" if kind == "sign_sin" else f"a cos(w t) (term {slot[-1]})"
            declared[f"disturbance_{slot}_amplitude_{channel}"] = Real(
                amplitude, causality="parameter", unit=channel_unit(channel, 2),
                description=f"eq. (37) disturbance of {channel}: amplitude a of {term}; 0 removes the term")
            declared[f"disturbance_{slot}_frequency_{channel}"] = Real(
                frequency, causality="parameter", unit="rad/s",
                description=f"eq. (37) disturbance of {channel}: angular frequency w of {term}")
    helix = _CONSTANT.reference_spec
    for key, unit, text in (("radius", "m", "helix radius"), ("angular_rate", "rad/s", "helix angular rate"),
                            ("climb_rate", "m/s", "climb rate"), ("z0", "m", "initial altitude reference")):
        declared[f"reference_{key}"] = Real(getattr(helix, key), causality="parameter", unit=unit,
                                            description=f"eq. (38) reference: {text}")
    declared["reference_psi_deg"] = Real(helix.psi_deg, causality="parameter", unit="deg",
                                         description="eq. (38) reference: constant yaw reference")
    declared["duration"] = Real(_CONSTANT.duration, causality="parameter", unit="s",
                                description="scenario duration: values on the grid k * sample_time up to it come "
                                            "from a table filled once (later times are evaluated directly)")
    declared["sample_time"] = Real(_CONSTANT.sample_time, causality="parameter", unit="s",
                                   description="grid of that table (the paper's sample time)")
    return declared


_OUTPUTS = RealBlock(REFERENCE_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES, "output")


class Scenario(Slave):
    """The paper's scenario: reference trajectory, actuator effectiveness faults and disturbances."""

    default_experiment = {"start_time": 0.0, "stop_time": 50.0, "step_size": 1e-3}
    bundle = ("quav_ftc",)

    locals().update(_OUTPUTS.declare())
    locals().update(_parameters())

    def scenario_document(self) -> dict:
        """The parameters as a core scenario document (the JSON schema of quav_ftc.core.scenario)."""
        if self.fault_case not in FAULT_CASES:
            raise ValueError(f"parameter fault_case = {self.fault_case!r}: choose one of {FAULT_CASES}")
        if self.fault_time_origin not in SINE_TIME_ORIGINS:
            raise ValueError(f"parameter fault_time_origin = {self.fault_time_origin!r}: choose one of "
                             f"{SINE_TIME_ORIGINS}")
        profiles = {}
        for channel in CHANNELS if self.fault_case != "none" else ():
            if self.fault_case == "constant":
                profiles[channel] = {"type": "step", "value": getattr(self, f"fault_value_{channel}")}
            else:
                profiles[channel] = {"type": "sine", "time": self.fault_time_origin,
                                     **{key: getattr(self, f"fault_{key}_{channel}")
                                        for key in ("base", "amplitude", "frequency")}}
        disturbances = {}
        for channel in CHANNELS:
            terms = []
            for slot, kind in DISTURBANCE_SLOTS:
                amplitude = getattr(self, f"disturbance_{slot}_amplitude_{channel}")
                if amplitude != 0.0:
                    terms.append({"type": kind, "amplitude": amplitude,
                                  "frequency": getattr(self, f"disturbance_{slot}_frequency_{channel}")})
            if terms:
                disturbances[channel] = terms
        return {
            "version": 1,
            "name": f"fmu_{self.fault_case}",
            "duration": self.duration,
            "sample_time": self.sample_time,
            "reference": {"type": "helix", "radius": self.reference_radius, "angular_rate": self.reference_angular_rate,
                          "climb_rate": self.reference_climb_rate, "z0": self.reference_z0,
                          "psi_deg": self.reference_psi_deg},
            "disturbances": {"start": self.disturbance_start, "end": self.disturbance_end, "channels": disturbances},
            "faults": {"onset": self.fault_onset, "profiles": profiles},
        }

    def setup(self, start_time):
        with warnings.catch_warnings():
            # a fault outside [0, 1] would be clipped silently by the core: refuse it here
            warnings.simplefilter("error", ScenarioWarning)
            try:
                self._scenario = scenario_from_dict(self.scenario_document(), "Scenario FMU parameters")
            except ScenarioWarning as exc:
                raise ValueError(f"{exc}".replace("faults.profiles.", "fault parameters of ")) from None
        if self._scenario.sample_count > MAX_TABLE_SAMPLES:
            raise ValueError(f"parameters duration = {self.duration!r} and sample_time = {self.sample_time!r} ask for "
                             f"a table of {self._scenario.sample_count} samples (at most {MAX_TABLE_SAMPLES})")
        self._publish(start_time)

    def _publish(self, time: float) -> None:
        s = self._scenario
        _OUTPUTS.write(self, s.reference(time).ravel().tolist() + s.effectiveness(time).tolist()
                       + s.disturbance(time).tolist())

    def step(self, time, step_size):
        self._publish(time + step_size)

    def snapshot(self):
        # The scenario is a pure function of the parameters: keep its document, not its tables.
        return {"document": self._scenario.to_dict()} if hasattr(self, "_scenario") else {}

    def restore(self, snapshot) -> None:
        if "document" in snapshot:
            self._scenario = scenario_from_dict(snapshot["document"], "restored Scenario FMU state")
        elif hasattr(self, "_scenario"):
            del self._scenario
