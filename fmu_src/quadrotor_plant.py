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

Coupling ``rotors`` (:class:`quav_ftc.core.rotors.RotorPlant`, the core's functions): the controls are
allocated to four lagged, saturating rotors whose faults arrive as the 8 inputs ``eta_rotor1..4``
(effectiveness in [0, 1]) and ``stuck_rotor1..4`` (a stuck thrust in [0, T_max], < 0 free); the
channel effectiveness ``rho_*`` is unused there, and the airframe is the parameters ``arm_length``,
..., ``rotor_saturation``. Its four motor states are FMU state (snapshot) but no Model Exchange
continuous states: Model Exchange refuses ``rotors`` at its first derivative evaluation, naming why.

Measurement block: the outputs ``measured_X`` .. ``measured_psi_dot`` are what the controller reads,
the states after the sensor faults and noise of parameter ``sensors_json`` (the ``sensors`` object of
a scenario file) on the grid ``k * sensor_sample_time`` up to ``sensor_duration``, applied by the
core's :class:`quav_ftc.core.sensors.Measurement` once per communication point (which must then be the
grid's next point); without ``sensors_json`` they equal the states.
"""

from __future__ import annotations

import math
from math import isfinite
from time import perf_counter

from pyfmu_build import Enumeration, Integer, Real, RealBlock, Slave, String, VariableGroup
from quav_ftc.core.params import PlantParameters
from quav_ftc.core.plant import Plant
from quav_ftc.core.presets import get_preset
from quav_ftc.core.rotors import HEALTHY_ROTOR_INPUTS, ROTOR_INPUT_NAMES, ROTOR_NAMES, RotorPlant
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.core.sensors import Measurement
from quav_ftc.core.vocabulary import CONTROL_NAMES, STATE_NAMES
from quav_ftc.fmus.interface import (
    DISTURBANCE_NAMES,
    EFFECTIVENESS_NAMES,
    MEASURED_NAMES,
    MOTOR_NAMES,
    channel_unit,
    description_of,
    state_description,
    state_unit,
    unit_of,
)
from quav_ftc.fmus.parameters import (
    DEFAULT_PRESET,
    PLANT_ROTOR_PARAMETERS,
    PLANT_TABLE1,
    SELECTORS,
    rotor_parameters,
    sensor_scenario,
)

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
#: Most samples the sensor grid may have (sensor_duration / sensor_sample_time + 1): the measurement holds a table
#: of 12 values per sample (about 400 MB at this bound), as the Scenario FMU bounds its table.
MAX_SENSOR_SAMPLES = 1_000_000


_INPUTS = RealBlock(CONTROL_NAMES + EFFECTIVENESS_NAMES + DISTURBANCE_NAMES, "input", units=unit_of,
                    descriptions=description_of,
                    starts=lambda name: 1.0 if name in EFFECTIVENESS_NAMES else 0.0)
#: The rotors coupling's inputs, a block of their own: read (and checked) only by that coupling.
_ROTOR_INPUTS = RealBlock(ROTOR_INPUT_NAMES, "input", units=unit_of, descriptions=description_of,
                          starts=HEALTHY_ROTOR_INPUTS)
_STATES = RealBlock(STATE_NAMES, "output", units=unit_of, descriptions=description_of)
_MEASURED = RealBlock(MEASURED_NAMES, "output", units=unit_of, descriptions=description_of)
_MOTORS = RealBlock(MOTOR_NAMES, "output", units=unit_of, descriptions=description_of)
_NO_MOTORS = (0.0,) * len(MOTOR_NAMES)
#: Unit and description of each rotor parameter (:data:`quav_ftc.fmus.parameters.PLANT_ROTOR_PARAMETERS`).
_ROTOR_TEXT = {
    "arm_length": ("m", "rotors coupling: centre to rotor axis d"),
    "thrust_coefficient": ("N.s2", "rotors coupling: thrust coefficient c_T, thrust = c_T omega^2 [N/(rad/s)^2]"),
    "torque_coefficient": ("N.m.s2", "rotors coupling: drag-torque coefficient c_M [N m/(rad/s)^2]"),
    "max_rotor_speed": ("rad/s", "rotors coupling: rotor speed at full throttle (T_max = c_T omega_max^2)"),
    "motor_time_constant": ("s", "rotors coupling: first-order lag of each rotor's thrust (0: none)"),
}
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
_write_measured = _MEASURED.write
_write_derivatives = _DERIVATIVES.write
#: The inputs in block order: the controls, the effectiveness rho, the disturbance F.
_CONTROLS = slice(0, len(CONTROL_NAMES))
_RHO = slice(_CONTROLS.stop, _CONTROLS.stop + len(EFFECTIVENESS_NAMES))
_FORCES = slice(_RHO.stop, None)
_ROTORS = "rotors"


class QuadrotorPlant(Slave):
    """The QUAV plant of eq. (1), (5), (7) with actuator effectiveness faults and disturbances."""

    default_experiment = {"start_time": 0.0, "stop_time": 50.0, "step_size": 1e-3}
    bundle = ("quav_ftc",)

    inputs = _INPUTS
    rotor_inputs = _ROTOR_INPUTS
    states = _STATES
    measured = _MEASURED
    motors = _MOTORS
    # the states at a communication point do not depend on the inputs set there (no feedthrough), nor
    # (initial_dependencies, from these) the initial states on any input: they are the initial_* parameters;
    # the measurements are functions of the states (and the sensor parameters)
    output_dependencies = {name: () for name in _STATES.names + _MEASURED.names + _MOTORS.names}
    initial_states = _INITIAL
    table1 = VariableGroup({name: Real(getattr(_PLANT_DEFAULTS, name), causality="parameter",
                                       unit=_PLANT_TEXT[name][0], description=_PLANT_TEXT[name][1])
                            for name in PLANT_TABLE1})
    coupling = Enumeration(_DEFAULT_PRESET.coupling, items=SELECTORS["coupling"].items,
                           declared_type=SELECTORS["coupling"].type_name, causality="parameter",
                           description="translation coupling: 'paper' (eq. 5 as printed: X, Y, Z driven by U_X, U_Y, "
                                       "U_Z), 'rigid_body' (driven by the thrust U1 through the attitude) or 'rotors' "
                                       "(the rigid body driven by four lagged, saturating rotors: co-simulation only)")
    rotor_airframe = VariableGroup({name: Real(getattr(_DEFAULT_PRESET.rotors, name), causality="parameter",
                                               unit=_ROTOR_TEXT[name][0], description=_ROTOR_TEXT[name][1])
                                    for name in PLANT_ROTOR_PARAMETERS})
    rotor_saturation = Enumeration(_DEFAULT_PRESET.rotors.saturation, items=SELECTORS["rotor_saturation"].items,
                                   declared_type=SELECTORS["rotor_saturation"].type_name, causality="parameter",
                                   description="rotors coupling: saturation policy of the allocation, 'clip' (each "
                                               "rotor alone) or 'attitude_priority' (roll/pitch torque kept)")
    sensors_json = String("", causality="parameter",
                          description="sensor faults and noise on the measured_* outputs: the 'sensors' object of a "
                                      "quav-ftc scenario file as JSON ({\"seed\": ..., \"faults\": [...]}); "
                                      "empty: measured_* = the states")
    sensor_sample_time = Real(1e-3, causality="parameter", unit="s",
                              description="sample grid of the sensor faults (the communication step, the scenario's "
                                          "sample_time)")
    sensor_duration = Real(50.0, causality="parameter", unit="s",
                           description="end of the sensor faults' grid (the scenario's duration)")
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

    def _checked_plant(self):
        """The core plant of the parameters (a :class:`Plant`, or a :class:`RotorPlant` with its motors at hover),
        every parameter checked (ValueError naming it)."""
        params = PlantParameters(**{name: getattr(self, name) for name in PLANT_TABLE1})
        if self.coupling not in SELECTORS["coupling"].items:
            raise ValueError(f"parameter coupling = {self.coupling!r}: choose one of {SELECTORS['coupling'].items}")
        if self.coupling == _ROTORS:
            try:
                plant = RotorPlant(params, rotor_parameters(self.__getattribute__))
            except ValueError as exc:
                raise ValueError(f"parameter {str(exc).removeprefix('rotor parameter ')}") from None
        else:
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
        self._measurement, self._sample = self._checked_measurement(start_time), 0
        self._measurement_for = self._sensor_parameters()
        _STATES.write(self, self._state)
        self._publish_measured(start_time, 0)
        _MOTORS.write(self, self._plant.get_state() if self.coupling == _ROTORS else _NO_MOTORS)

    def _checked_measurement(self, start_time: float):
        """``(Measurement, its scenario)`` of the sensor parameters (reset), or None without ``sensors_json``."""
        if not self.sensors_json:
            return None
        scenario = sensor_scenario(self.sensors_json, self.sensor_sample_time, self.sensor_duration)
        if not scenario.sensors.faults:
            return None
        if scenario.sample_count > MAX_SENSOR_SAMPLES:
            raise ValueError(f"sensor_duration = {self.sensor_duration!r} and sensor_sample_time = "
                             f"{self.sensor_sample_time!r} ask for a sensor grid of {scenario.sample_count} samples "
                             f"(at most {MAX_SENSOR_SAMPLES})")
        if scenario.grid_index(start_time) != 0:
            raise ValueError(f"the start time {start_time!r} is not the first point of the sensor grid (0); "
                             "sensor faults need a run from t = 0")
        return Measurement(scenario.sensors, scenario.times(), scenario.sample_time), scenario

    def _sensor_parameters(self) -> tuple:
        """The parameters the measurement is built from (a restore keeps it while they are unchanged)."""
        return (self.sensors_json, self.sensor_sample_time, self.sensor_duration)

    def _sensor_sample(self, time: float):
        """The sensor grid index of communication point ``time``: the next one (ValueError otherwise), or None
        without sensor faults."""
        if self._measurement is None:
            return None
        k = self._measurement[1].grid_index(time)
        if k != self._sample + 1:
            raise ValueError(f"the communication point t={time!r} is not the next point "
                             f"{(self._sample + 1) * self.sensor_sample_time!r} s of the sensor grid (parameters "
                             "sensor_sample_time and sensor_duration): with sensors_json set, step by "
                             "sensor_sample_time up to sensor_duration; the step is refused")
        return k

    def _publish_measured(self, time: float, k) -> None:
        """Write ``measured_*``: the states, or the core measurement of sample ``k`` of them."""
        if self._measurement is None:
            _write_measured(self, self._state)
            return
        measured = self._measurement[0].measure(k, self._state)
        if not isfinite(sum(measured)):
            bad = MEASURED_NAMES[next(i for i, v in enumerate(measured) if not isfinite(v))]
            raise ValueError(f"output {bad} is not finite at t={time!r}; check parameter sensors_json")
        self._sample = k
        _write_measured(self, measured)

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
        rotor_plant = self._plant.coupling == _ROTORS
        if rotor_plant:
            rho = _ROTOR_INPUTS.read(self)
            self._check_rotor_inputs(rho, time, "the step is refused")
        else:
            rho = inputs[_RHO]
        measurement = self._measurement
        sample = None if measurement is None else self._sensor_sample(time + step_size)
        if step_size != self._substeps_for:   # the sub-step count of the last step size, kept
            count = self.substep_count(step_size)
            if count > self.substep_limit:
                raise ValueError(
                    f"the step from t={time!r} over h={step_size!r} needs {count:.6g} RK4 sub-steps of at most "
                    f"max_substep = {self.max_substep!r} s, more than substep_limit = {self.substep_limit}; the step "
                    "is refused before any work (take shorter communication steps, or raise substep_limit)")
            self._substeps_for, self._substeps = step_size, count
        substeps = self._substeps
        motor = self._plant.get_state() if rotor_plant else None
        try:
            if substeps <= SLICE:
                state = (self._advance if rotor_plant else self._plant.advance_fast)(
                    self._state, inputs[_CONTROLS], rho, inputs[_FORCES], step_size, substeps)
            else:
                state = self._advance_in_slices(time, step_size, inputs[_CONTROLS], rho, inputs[_FORCES], substeps)
            # one sum proves the states finite (and when finite states overflowed it, the search finds none)
            if not isfinite(sum(state)) and _STATES.first_non_finite(state) is not None:
                raise ValueError(self._overflow(state, inputs, time, step_size))
        except BaseException:
            if rotor_plant:   # a refused step leaves the motors as they were too
                self._plant.set_state(motor)
            raise
        if measurement is None:
            _write_measured(self, state)
        else:
            previous, self._state = self._state, state
            try:
                self._publish_measured(time + step_size, sample)
            except ValueError:
                self._state = previous
                if rotor_plant:
                    self._plant.set_state(motor)
                raise
        self._state = state
        _write_states(self, state)
        if rotor_plant:
            _MOTORS.write(self, self._plant.get_state())

    def _advance(self, state, u, rho, forces, h, substeps) -> tuple:
        """The core plant's step: ``advance_fast``, or the rotor plant's (which advances its motors too)."""
        if self.coupling == _ROTORS:
            return self._plant.advance_fast_with_accelerations(state, u, rho, forces, h, substeps)[0]
        return self._plant.advance_fast(state, u, rho, forces, h, substeps)

    def _check_rotor_inputs(self, rotor_inputs, time, refusal: str) -> None:
        """The rotors coupling's 8 inputs checked: finite, each eta in [0, 1], each stuck thrust at most T_max
        (ValueError naming the input). The other couplings do not use them."""
        if not isfinite(sum(rotor_inputs)):
            name, value = next((n, v) for n, v in zip(ROTOR_INPUT_NAMES, rotor_inputs) if not isfinite(v))
            raise ValueError(f"input {name} = {value!r} at t={time!r} is not finite; {refusal}")
        for name, value in zip(ROTOR_INPUT_NAMES, rotor_inputs[:len(ROTOR_NAMES)]):
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"input {name} = {value!r} at t={time!r} is outside [0, 1]; {refusal}")
        top = self._plant.rotors.max_thrust
        for name, value in zip(ROTOR_INPUT_NAMES[len(ROTOR_NAMES):], rotor_inputs[len(ROTOR_NAMES):]):
            if value > top:
                raise ValueError(f"input {name} = {value!r} at t={time!r} is more than the rotor's T_max = {top!r} N; "
                                 f"{refusal}")

    def derivatives(self, time):
        """Model Exchange: the states' derivatives under the inputs the host holds, from the core's equations."""
        if self.coupling == _ROTORS:
            raise ValueError("coupling 'rotors' runs in co-simulation only: its four motor states (first-order thrust "
                             "lags) are not continuous states of this Model Exchange FMU; choose 'paper' or "
                             "'rigid_body', or co-simulate")
        if self._measurement is not None:
            raise ValueError("sensor faults (parameter sensors_json) act on the sample grid, in co-simulation only; "
                             "in Model Exchange leave sensors_json empty (measured_* = the states)")
        inputs = _read_inputs(self)
        if inputs != self._held_for:  # an integrator evaluates many times per held input: check and prepare once
            _check_inputs(inputs, time, "the derivatives are refused")
            self._held = self._plant.held_drive(inputs[_CONTROLS], inputs[_RHO], inputs[_FORCES])
            self._held_for = inputs
        drive, thrust = self._held
        state = _read_states(self)
        _write_derivatives(self, state[6:] + self._plant.accelerations_fast(state, drive, thrust))
        _write_measured(self, state)

    def _advance_in_slices(self, time, step_size, u, rho, forces, substeps) -> tuple:
        """The step of ``substeps`` sub-steps in slices of :data:`SLICE`, stopped when it runs over
        ``max_step_wall_time`` (ValueError; nothing is assigned but the rotor plant's motors, which the caller
        restores).

        Each sub-step is one call of the core's ``advance_fast`` over ``h = step_size / substeps``: the core
        computes that same ``h`` for ``advance_fast(..., step_size, substeps)``, so the result is the one
        call's bit for bit. The rotor plant takes each slice as one call of ``SLICE`` sub-steps (its motor lag
        restarts from the slice's start: the one call's result to rounding).
        """
        budget = self.max_step_wall_time
        started = perf_counter()
        deadline = started + budget if budget > 0.0 else math.inf
        advance, h = self._plant.advance_fast, step_size / substeps
        state, done = self._state, 0
        while done < substeps:
            count = min(SLICE, substeps - done)
            if self.coupling == _ROTORS:
                state = self._advance(state, u, rho, forces, count * h, count)
            else:
                for _ in range(count):
                    state = advance(state, u, rho, forces, h, 1)
            done += count
            if done < substeps and perf_counter() > deadline:
                raise ValueError(
                    f"the step from t={time!r} over h={step_size!r} ran longer than max_step_wall_time = {budget!r} s "
                    f"({perf_counter() - started:.3g} s, {done} of its {substeps} RK4 sub-steps done); it is stopped "
                    "and refused, the state unchanged (take shorter communication steps, or raise max_step_wall_time)")
        return state

    # ------------------------------------------------------------------ FMU state
    def snapshot(self):
        # the core plant is a function of the parameters: the state vector is all there is
        # besides, the rotor plant's four motor thrusts, and the measurement's delay line, frozen values and sample
        # index (its noise is a table of the parameters, drawn again from the seed)
        if "_state" not in self.__dict__:
            return {}
        out = {"state": list(self._state)}
        if self.coupling == _ROTORS:
            out["motor"] = self._plant.get_state()
        if self._measurement is not None:
            out["measurement"] = self._measurement[0].get_state()
            out["sample"] = self._sample
        return out

    def restore(self, snapshot) -> None:
        if snapshot == {}:
            for name in ("_plant", "_state", "_substeps_for", "_substeps", "_held_for", "_held", "_measurement",
                         "_sample", "_measurement_for"):
                self.__dict__.pop(name, None)
            return
        if type(snapshot) is not dict or "state" not in snapshot or \
                not set(snapshot) <= {"state", "motor", "measurement", "sample"}:
            raise ValueError("the QuadrotorPlant snapshot is not {'state': [12 numbers]} (and 'motor': [4 numbers] "
                             "in the rotors coupling, 'measurement': [numbers] and 'sample': index with sensor "
                             "faults)")
        state = snapshot["state"]
        if type(state) is not list or len(state) != len(STATE_NAMES) or \
                any(type(value) not in (float, int) or not math.isfinite(value) for value in state):
            raise ValueError(f"the QuadrotorPlant state is not {len(STATE_NAMES)} finite numbers: {state!r}")
        plant = self._checked_plant()
        if (self.coupling == _ROTORS) != ("motor" in snapshot):
            raise ValueError("the QuadrotorPlant snapshot's motor states do not match parameter coupling "
                             f"{self.coupling!r}")
        if "motor" in snapshot:
            plant.set_state(_finite_list(snapshot["motor"], 4, "motor"))
        # the measurement (its noise table) kept when its parameters are those it was built from, else rebuilt
        kept = self.__dict__.get("_measurement")
        measurement = (kept if kept is not None and self.__dict__.get("_measurement_for") == self._sensor_parameters()
                       else self._checked_measurement(0.0))
        if (measurement is not None) != ("measurement" in snapshot):
            raise ValueError("the QuadrotorPlant snapshot's measurement does not match parameter sensors_json")
        sample = 0
        if measurement is not None:
            sample = snapshot.get("sample")
            if type(sample) is not int or not 0 <= sample < measurement[1].sample_count:
                raise ValueError(f"the QuadrotorPlant snapshot's sensor sample {sample!r} is not on the sensor grid")
            values = snapshot["measurement"]
            if type(values) is not list or any(type(v) not in (float, int) for v in values):
                raise ValueError("the QuadrotorPlant snapshot's measurement is not a list of numbers")
            measurement[0].set_state(values)
        self._plant = plant
        self._state = tuple(float(value) for value in state)
        self._measurement, self._sample = measurement, sample
        self._measurement_for = self._sensor_parameters()
        self._substeps_for, self._substeps = None, 0
        self._held_for = self._held = None

    def _overflow(self, state, inputs, time, step_size) -> str:
        """Why the step's states are not finite: the first such state and the largest inputs and states behind it."""
        bad = _STATES.first_non_finite(state)
        value = state[_STATES.names.index(bad)]
        return (f"output {bad} would be {value!r} after the step from t={time!r} (h={step_size!r}): the integration "
                f"overflowed; {_largest('input', _INPUTS.names, inputs)}; "
                f"{_largest('state at the start of the step', _STATES.names, self._state, self)}; the step is refused")


def _finite_list(values, count: int, what: str) -> list:
    """``values`` checked to be a list of ``count`` finite numbers (ValueError naming ``what``)."""
    if type(values) is not list or len(values) != count or \
            any(type(value) not in (float, int) or not math.isfinite(value) for value in values):
        raise ValueError(f"the QuadrotorPlant snapshot's {what} is not {count} finite numbers: {values!r}")
    return [float(value) for value in values]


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
