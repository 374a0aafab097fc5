"""QuadrotorPlant.fmu: the 12-state QUAV plant of eq. (1), (5), (7) as an FMI 2.0 co-simulation slave.

A thin adapter over :class:`quav_ftc.core.plant.Plant`: ``fmi2DoStep(t, h)`` holds the inputs
set before the step (zero-order hold over ``[t, t + h)``) and integrates the core plant's
classical RK4 over ``h`` with ``n = max(substeps, ceil(h / max_substep))`` equal sub-steps
(``max_substep = 0``: exactly ``substeps``), so any communication step size is integrated at
a bounded sub-step length. The outputs are the states at the communication point.
"""

from __future__ import annotations

import math

from pyfmu_build import Enumeration, Integer, Real, RealBlock, Slave, VariableGroup
from quav_ftc.core.params import PlantParameters
from quav_ftc.core.plant import Plant
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.vocabulary import CONTROL_NAMES, COUPLINGS, STATE_NAMES
from quav_ftc.fmus.interface import (
    DISTURBANCE_NAMES,
    EFFECTIVENESS_NAMES,
    description_of,
    state_description,
    state_unit,
    unit_of,
)
from quav_ftc.fmus.parameters import DEFAULT_PRESET, PLANT_TABLE1, SELECTORS

_PLANT_DEFAULTS = PlantParameters()
#: The coupling and sub-step count start as the default preset's (the controller's start values are its too).
_DEFAULT_PRESET = get_preset(DEFAULT_PRESET)
#: Unit and description of each Table 1 parameter (:data:`quav_ftc.fmus.parameters.PLANT_TABLE1`).
_PLANT_TEXT = {
    "J1": ("kg.m2", "moment of inertia about the body x axis (Table 1)"),
    "J2": ("kg.m2", "moment of inertia about the body y axis (Table 1)"),
    "J3": ("kg.m2", "moment of inertia about the body z axis (Table 1)"),
    "KF": ("N.s/m", "air-resistance (drag) coefficient (Table 1)"),
    "M": ("kg", "mass (Table 1)"),
    "G": ("m/s2", "gravitational acceleration (Table 1)"),
}
#: The paper's initial state (every paper scenario starts there).
_INITIAL_STATE = paper_scenario("none").initial_state.tolist()


_INPUTS = RealBlock(CONTROL_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES, "input", units=unit_of,
                    descriptions=description_of,
                    starts=lambda name: 1.0 if name in EFFECTIVENESS_NAMES else 0.0)
_STATES = RealBlock(STATE_NAMES, "output", units=unit_of, descriptions=description_of)
_INITIAL = RealBlock([f"initial_{name}" for name in STATE_NAMES], "parameter",
                     units=lambda name: state_unit(name[8:]),
                     descriptions=lambda name: f"initial {state_description(name[8:])}",
                     starts=_INITIAL_STATE)
_read_inputs = _INPUTS.read
_write_states = _STATES.write
#: The inputs in block order: the controls, the effectiveness rho, the disturbance F.
_CONTROLS = slice(0, len(CONTROL_NAMES))
_RHO = slice(_CONTROLS.stop, _CONTROLS.stop + len(EFFECTIVENESS_NAMES))
_FORCES = slice(_RHO.stop, None)


class QuadrotorPlant(Slave):
    """The QUAV plant of eq. (1), (5), (7) with actuator effectiveness faults and disturbances."""

    default_experiment = {"start_time": 0.0, "stop_time": 50.0, "step_size": 1e-3}
    bundle = ("quav_ftc",)

    inputs = _INPUTS
    states = _STATES
    # the states at a communication point do not depend on the inputs set there (no feedthrough), nor
    # (initial_dependencies, from these) the initial states on any input: they are the initial_* parameters
    output_dependencies = {name: () for name in _STATES.names}
    initial_states = _INITIAL
    table1 = VariableGroup({name: Real(getattr(_PLANT_DEFAULTS, name), causality="parameter",
                                       unit=_PLANT_TEXT[name][0], description=_PLANT_TEXT[name][1])
                            for name in PLANT_TABLE1})
    coupling = Enumeration(_DEFAULT_PRESET.coupling, items=SELECTORS["coupling"].items,
                           declared_type=SELECTORS["coupling"].type_name, causality="parameter",
                           description="translation coupling: 'paper' (eq. 5 as printed: X, Y, Z driven by U_X, U_Y, "
                                       "U_Z) or 'rigid_body' (driven by the thrust U1 through the attitude)")
    substeps = Integer(_DEFAULT_PRESET.plant_substeps, causality="parameter",
                       description="least number of RK4 sub-steps per communication step (>= 1)")
    max_substep = Real(1e-3, causality="parameter", unit="s",
                       description="longest RK4 sub-step; a longer communication step is split further "
                                   "(0: always exactly 'substeps' sub-steps)")

    def setup(self, start_time):
        params = PlantParameters(**{name: getattr(self, name) for name in PLANT_TABLE1})
        if self.coupling not in COUPLINGS:
            raise ValueError(f"parameter coupling = {self.coupling!r}: choose one of {COUPLINGS}")
        self._plant = Plant(params, self.coupling)
        if self.substeps < 1:
            raise ValueError(f"parameter substeps = {self.substeps}: must be >= 1")
        if not (math.isfinite(self.max_substep) and self.max_substep >= 0.0):
            raise ValueError(f"parameter max_substep = {self.max_substep!r}: must be a finite number >= 0")
        initial = _INITIAL.read(self)
        bad = _INITIAL.first_non_finite(initial)
        if bad is not None:
            raise ValueError(f"parameter {bad} is not finite")
        self._state = tuple(initial)
        self._substeps_for, self._substeps = None, 0
        _STATES.write(self, self._state)

    def substep_count(self, step_size: float) -> int:
        """RK4 sub-steps used for a communication step of ``step_size`` seconds."""
        if self.max_substep == 0.0:
            return self.substeps
        # the relative slack keeps h = k * max_substep (up to rounding) at k sub-steps
        return max(self.substeps, math.ceil(step_size / self.max_substep * (1.0 - 1e-12)))

    def step(self, time, step_size):
        inputs = _read_inputs(self)
        # a finite sum proves every input finite: the search for the culprit runs only on failure
        if not math.isfinite(sum(inputs)):
            bad = _INPUTS.first_non_finite(inputs)
            raise ValueError(f"input {bad} = {inputs[_INPUTS.names.index(bad)]!r} at t={time!r} is not finite; "
                             "the step is refused")
        rho = inputs[_RHO]
        if min(rho) < 0.0 or max(rho) > 1.0:
            name, value = next((n, v) for n, v in zip(EFFECTIVENESS_NAMES, rho) if not 0.0 <= v <= 1.0)
            raise ValueError(f"input {name} = {value!r} at t={time!r} is outside [0, 1]; the step is refused")
        if step_size != self._substeps_for:   # the sub-step count of the last step size, kept
            self._substeps_for, self._substeps = step_size, self.substep_count(step_size)
        self._state = self._plant.advance_fast(self._state, inputs[_CONTROLS], rho, inputs[_FORCES], step_size,
                                               self._substeps)
        _write_states(self, self._state)
