"""QuadrotorPlant.fmu: the 12-state QUAV plant of eq. (1), (5), (7) as an FMI 2.0 co-simulation slave.

A thin adapter over :class:`quav_ftc.core.plant.Plant`: ``fmi2DoStep(t, h)`` holds the inputs
set before the step (zero-order hold over ``[t, t + h)``) and integrates the core plant's
classical RK4 over ``h`` with ``n = max(substeps, ceil(h / max_substep))`` equal sub-steps
(``max_substep = 0``: exactly ``substeps``), so any communication step size is integrated at
a bounded sub-step length. The outputs are the states at the communication point.

The same FMU is a Model Exchange FMU too: the 12 outputs are its continuous states and ``der(X)``, ...,
``der(psi_dot)`` their derivatives, computed by the core plant's own right-hand side (``Plant.held_drive`` and
``Plant.accelerations_fast``, the functions ``quav_ftc.core.simulator.simulate_continuous_plant`` integrates),
and the host integrates them with the inputs it sets; there are no events.

The work of one step is bounded: a step that needs more than ``substep_limit`` sub-steps is refused
before any work, and a step of many sub-steps stops once it has run ``max_step_wall_time`` seconds of
wall-clock time; both refusals are fmi2Error with the reason, the state unchanged (FMI 2.0's
``fmi2CancelStep`` does not apply: ``fmi2DoStep`` is synchronous). After each step the states are
checked to be finite: an overflow is refused naming the state and the largest inputs and states it
came from.
"""

from __future__ import annotations

import math
from math import isfinite
from time import perf_counter

from pyfmu_build import Enumeration, Integer, Real, RealBlock, Slave, VariableGroup
from quav_ftc.core.params import PlantParameters
from quav_ftc.core.plant import Plant
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.vocabulary import CONTROL_NAMES, COUPLINGS, STATE_NAMES
from quav_ftc.fmus.interface import (
    DISTURBANCE_NAMES,
    EFFECTIVENESS_NAMES,
    channel_unit,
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
#: Default of ``substep_limit``: one step may take this many RK4 sub-steps (about 6 s on a 2020s x86-64 core).
SUBSTEP_LIMIT = 1_000_000
#: Default of ``max_step_wall_time`` [s].
MAX_STEP_WALL_TIME = 10.0
#: A step of more sub-steps runs in slices of this many, the wall-clock budget checked after each (a slice takes
#: about 6 ms); a step of at most this many is one call of the core (the fast path).
SLICE = 1000


_INPUTS = RealBlock(CONTROL_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES, "input", units=unit_of,
                    descriptions=description_of,
                    starts=lambda name: 1.0 if name in EFFECTIVENESS_NAMES else 0.0)
_STATES = RealBlock(STATE_NAMES, "output", units=unit_of, descriptions=description_of)
_INITIAL = RealBlock([f"initial_{name}" for name in STATE_NAMES], "parameter",
                     units=lambda name: state_unit(name[8:]),
                     descriptions=lambda name: f"initial {state_description(name[8:])}",
                     starts=_INITIAL_STATE)
#: Model Exchange: ``der_X`` ... ``der_psi_dot``, FMI names ``der(X)`` ..., the derivatives of the states.
_DERIVATIVES = RealBlock([f"der_{name}" for name in STATE_NAMES], "local",
                         units=lambda name: channel_unit(name[4:].removesuffix("_dot"), 1 + name.endswith("_dot")),
                         descriptions=lambda name: f"time derivative of the {state_description(name[4:])}",
                         fmi_names=lambda name: f"der({name[4:]})")
_read_inputs = _INPUTS.read
_read_states = _STATES.read
_write_states = _STATES.write
_write_derivatives = _DERIVATIVES.write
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
    substep_limit = Integer(SUBSTEP_LIMIT, causality="parameter",
                            description="most RK4 sub-steps one communication step may take; a step that needs "
                                        "more is refused (fmi2Error) before any work, the state unchanged")
    max_step_wall_time = Real(MAX_STEP_WALL_TIME, causality="parameter", unit="s",
                              description="wall-clock budget of one communication step: a step still running after "
                                          "it stops and is refused (fmi2Error), the state unchanged (0: no budget)")
    # Model Exchange: the host integrates the 12 states (the outputs) from these derivatives
    state_rates = _DERIVATIVES
    state_derivatives = dict(zip(_STATES.names, _DERIVATIVES.names))

    def _checked_plant(self) -> Plant:
        """The core plant of the parameters, every parameter checked (ValueError naming it)."""
        params = PlantParameters(**{name: getattr(self, name) for name in PLANT_TABLE1})
        if self.coupling not in COUPLINGS:
            raise ValueError(f"parameter coupling = {self.coupling!r}: choose one of {COUPLINGS}")
        plant = Plant(params, self.coupling)
        if self.substeps < 1:
            raise ValueError(f"parameter substeps = {self.substeps}: must be >= 1")
        if self.substep_limit < 1:
            raise ValueError(f"parameter substep_limit = {self.substep_limit}: must be >= 1")
        if self.substeps > self.substep_limit:
            raise ValueError(f"parameter substeps = {self.substeps} is more than substep_limit = {self.substep_limit}"
                             " (the most RK4 sub-steps one communication step may take)")
        if not (math.isfinite(self.max_substep) and self.max_substep >= 0.0):
            raise ValueError(f"parameter max_substep = {self.max_substep!r}: must be a finite number >= 0")
        if not (math.isfinite(self.max_step_wall_time) and self.max_step_wall_time >= 0.0):
            raise ValueError(f"parameter max_step_wall_time = {self.max_step_wall_time!r}: must be a finite number "
                             ">= 0 (0: no budget)")
        return plant

    def setup(self, start_time):
        self._plant = self._checked_plant()
        initial = _INITIAL.read(self)
        bad = _INITIAL.first_non_finite(initial)
        if bad is not None:
            raise ValueError(f"parameter {bad} is not finite")
        self._state = tuple(initial)
        self._substeps_for, self._substeps = None, 0
        self._held_for = self._held = None
        _STATES.write(self, self._state)

    def substep_count(self, step_size: float):
        """RK4 sub-steps used for a communication step of ``step_size`` seconds (``math.inf`` beyond any count)."""
        if self.max_substep == 0.0:
            return self.substeps
        # the relative slack keeps h = k * max_substep (up to rounding) at k sub-steps
        ratio = step_size / self.max_substep * (1.0 - 1e-12)
        return max(self.substeps, math.ceil(ratio)) if math.isfinite(ratio) else math.inf

    def step(self, time, step_size):
        inputs = _read_inputs(self)
        _check_inputs(inputs, time, "the step is refused")
        rho = inputs[_RHO]
        if step_size != self._substeps_for:   # the sub-step count of the last step size, kept
            count = self.substep_count(step_size)
            if count > self.substep_limit:
                raise ValueError(
                    f"the step from t={time!r} over h={step_size!r} needs {count:.6g} RK4 sub-steps of at most "
                    f"max_substep = {self.max_substep!r} s, more than substep_limit = {self.substep_limit}; the step "
                    "is refused before any work (take shorter communication steps, or raise substep_limit)")
            self._substeps_for, self._substeps = step_size, count
        substeps = self._substeps
        if substeps <= SLICE:
            state = self._plant.advance_fast(self._state, inputs[_CONTROLS], rho, inputs[_FORCES], step_size, substeps)
        else:
            state = self._advance_in_slices(time, step_size, inputs, substeps)
        # one sum proves the states finite (and when finite states overflowed it, the search finds none)
        if not isfinite(sum(state)) and _STATES.first_non_finite(state) is not None:
            raise ValueError(self._overflow(state, inputs, time, step_size))
        self._state = state
        _write_states(self, state)

    def derivatives(self, time):
        """Model Exchange: the states' derivatives under the inputs the host holds, from the core's equations."""
        inputs = _read_inputs(self)
        if inputs != self._held_for:  # an integrator evaluates many times per held input: check and prepare once
            _check_inputs(inputs, time, "the derivatives are refused")
            self._held = self._plant.held_drive(inputs[_CONTROLS], inputs[_RHO], inputs[_FORCES])
            self._held_for = inputs
        drive, thrust = self._held
        state = _read_states(self)
        _write_derivatives(self, state[6:] + self._plant.accelerations_fast(state, drive, thrust))

    def _advance_in_slices(self, time, step_size, inputs, substeps) -> tuple:
        """The step of ``substeps`` sub-steps in slices of :data:`SLICE`, stopped when it runs over
        ``max_step_wall_time`` (ValueError; nothing is assigned).

        Each sub-step is one call of the core's ``advance_fast`` over ``h = step_size / substeps``: the core
        computes that same ``h`` for ``advance_fast(..., step_size, substeps)``, so the result is the one
        call's bit for bit.
        """
        budget = self.max_step_wall_time
        started = perf_counter()
        deadline = started + budget if budget > 0.0 else math.inf
        advance, h = self._plant.advance_fast, step_size / substeps
        u, rho, forces = inputs[_CONTROLS], inputs[_RHO], inputs[_FORCES]
        state, done = self._state, 0
        while done < substeps:
            for _ in range(min(SLICE, substeps - done)):
                state = advance(state, u, rho, forces, h, 1)
            done += min(SLICE, substeps - done)
            if done < substeps and perf_counter() > deadline:
                raise ValueError(
                    f"the step from t={time!r} over h={step_size!r} ran longer than max_step_wall_time = {budget!r} s "
                    f"({perf_counter() - started:.3g} s, {done} of its {substeps} RK4 sub-steps done); it is stopped "
                    "and refused, the state unchanged (take shorter communication steps, or raise max_step_wall_time)")
        return state

    # ------------------------------------------------------------------ FMU state
    def snapshot(self):
        # the core plant is a function of the parameters: the state vector is all there is
        return {"state": list(self._state)} if "_state" in self.__dict__ else {}

    def restore(self, snapshot) -> None:
        if snapshot == {}:
            for name in ("_plant", "_state", "_substeps_for", "_substeps", "_held_for", "_held"):
                self.__dict__.pop(name, None)
            return
        if type(snapshot) is not dict or set(snapshot) != {"state"}:
            raise ValueError("the QuadrotorPlant snapshot is not {'state': [12 numbers]}")
        state = snapshot["state"]
        if type(state) is not list or len(state) != len(STATE_NAMES) or \
                any(type(value) not in (float, int) or not math.isfinite(value) for value in state):
            raise ValueError(f"the QuadrotorPlant state is not {len(STATE_NAMES)} finite numbers: {state!r}")
        self._plant = self._checked_plant()
        self._state = tuple(float(value) for value in state)
        self._substeps_for, self._substeps = None, 0
        self._held_for = self._held = None

    def _overflow(self, state, inputs, time, step_size) -> str:
        """Why the step's states are not finite: the first such state and the largest inputs and states behind it."""
        bad = _STATES.first_non_finite(state)
        value = state[_STATES.names.index(bad)]
        return (f"output {bad} would be {value!r} after the step from t={time!r} (h={step_size!r}): the integration "
                f"overflowed; {_largest('input', _INPUTS.names, inputs)}; "
                f"{_largest('state at the start of the step', _STATES.names, self._state, self)}; the step is refused")


def _check_inputs(inputs, time, refusal: str) -> None:
    """The inputs (block order) checked finite and rho in [0, 1]; ValueError naming the input, ending in ``refusal``."""
    # a finite sum proves every input finite: the search for the culprit runs only on failure (and finds none
    # when finite inputs overflowed the sum)
    if not isfinite(sum(inputs)):
        bad = _INPUTS.first_non_finite(inputs)
        if bad is not None:
            raise ValueError(f"input {bad} = {inputs[_INPUTS.names.index(bad)]!r} at t={time!r} is not finite; "
                             f"{refusal}")
    rho = inputs[_RHO]
    if min(rho) < 0.0 or max(rho) > 1.0:
        name, value = next((n, v) for n, v in zip(EFFECTIVENESS_NAMES, rho) if not 0.0 <= v <= 1.0)
        raise ValueError(f"input {name} = {value!r} at t={time!r} is outside [0, 1]; {refusal}")


def _largest(what: str, names, values, slave=None, count: int = 3) -> str:
    """``largest <what>: a = 1e+308, b = ...``: the values of largest magnitude (within a factor 1000 of the largest,
    at most ``count``); a state equal to its ``initial_*`` parameter is said to be that parameter's."""
    ranked = sorted(zip(names, values), key=lambda pair: -abs(pair[1]))
    if not ranked or ranked[0][1] == 0.0:
        return f"every {what} is 0"
    top = abs(ranked[0][1])
    chosen = [(name, value) for name, value in ranked[:count] if abs(value) * 1e3 >= top]
    described = []
    for name, value in chosen:
        text = f"{name} = {value!r}"
        if slave is not None and getattr(slave, f"initial_{name}", None) == value:
            text += f" (parameter initial_{name})"
        described.append(text)
    return f"largest {what}: " + ", ".join(described)
