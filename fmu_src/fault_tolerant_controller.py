"""FaultTolerantController.fmu: the six-channel cascade controllers (adrc, cc1, cc2) as a sampled FMI slave.

A thin adapter over :class:`quav_ftc.core.controllers.Controller`. Sampled-data semantics (FMI 2.0; the FMI 3.0
build, ``--fmi-version 3``, runs the same sample at each tick of its input clock ``sample_clock``, whose interval is
the preset's sample time, and ``fmi3DoStep`` holds the outputs):
``fmi2DoStep(t, h)`` samples the inputs set before the call (the measured states and the
reference at ``t``), runs one controller sample of length ``h`` and publishes the control held
over ``[t, t + h)``. A Gauss-Seidel master that steps this FMU before the plant therefore closes
the true sampled-data loop with no extra delay. The estimates start at the measurement of the
first ``fmi2DoStep`` (as the reference simulator resets the controller at ``x0``); the initial
outputs (after initialisation) are that first sample computed from the initial inputs with the
preset's sample time, on a second controller built alike, so they do not advance this one.

Parameters: ``controller``, ``preset`` (the defaults) and one parameter per preset field the
controller uses, per channel for the gains (``eso_M1_X``, ``feedback_l2_psi``, ...;
:data:`quav_ftc.fmus.parameters.CONTROLLER_PARAMETERS`). A parameter the host set (before the end
of initialisation, to any value, its start value too) overrides the chosen preset; one it did not
set takes the preset's value (docs/fmus.md). The choices (``controller``, ``preset``, ``closure``,
...) are FMI Enumerations (:data:`quav_ftc.fmus.parameters.SELECTORS`): the host sets an item's
value, the slave reads its name.

Initial outputs: the probe's first sample reads every input (the measured states and the
reference), so ``initial_dependencies`` lists all of them; after initialisation no output depends
on an input set at a communication point (``output_dependencies``).
"""

from __future__ import annotations

import operator
from math import isfinite

from pyfmu_build import Boolean, Clock, Enumeration, Integer, Real, RealBlock, Slave, VariableGroup
from quav_ftc.core.controllers import Controller, make_controller
from quav_ftc.core.presets import PRESET_NAMES
from quav_ftc.core.vocabulary import (
    ATTITUDE_REFERENCE_NAMES,
    CONTROL_NAMES,
    CONTROLLERS,
    REFERENCE_CHANNELS,
    STATE_NAMES,
)
from quav_ftc.fmus.interface import ESO_INPUT_NAMES, ESO_NAMES, REFERENCE_NAMES, description_of, unit_of
from quav_ftc.fmus.parameters import (
    CONTROLLER_PARAMETERS,
    DEFAULT_PRESET,
    SELECTORS,
    PresetParameter,
    Selector,
    resolve_preset,
)


def _choice(start: str, selector: Selector, description: str) -> Enumeration:
    return Enumeration(start, items=selector.items, declared_type=selector.type_name, causality="parameter",
                       description=description)


def _declaration(p: PresetParameter):
    if isinstance(p.start, bool):
        return Boolean(p.start, causality="parameter", description=p.description)
    if p.selector is not None:
        return _choice(p.start, p.selector, p.description)
    if isinstance(p.start, int):
        return Integer(p.start, causality="parameter", description=p.description)
    return Real(float(p.start), causality="parameter", unit=p.unit or "1", description=p.description)


def _input_description(name: str) -> str:
    return f"measured {description_of(name)}" if name in STATE_NAMES else description_of(name)


def _output_description(name: str) -> str:
    return description_of(name) + (", held over the sample" if name in CONTROL_NAMES else " at this sample")


_INPUTS = RealBlock(STATE_NAMES + REFERENCE_NAMES, "input", units=unit_of, descriptions=_input_description, starts=0.0)
_OUTPUTS = RealBlock(CONTROL_NAMES + ATTITUDE_REFERENCE_NAMES + ESO_NAMES + ESO_INPUT_NAMES, "output", units=unit_of,
                     descriptions=_output_description)
_read_inputs = _INPUTS.read
#: The inputs are the measured states, then per reference channel its value, first and second derivative:
#: ``_reference_rows(inputs)`` are the core's reference rows.
_STATES = len(STATE_NAMES)
_ORDERS = len(REFERENCE_NAMES) // len(REFERENCE_CHANNELS)
_reference_rows = operator.itemgetter(*(slice(start, start + _ORDERS)
                                         for start in range(_STATES, len(_INPUTS), _ORDERS)))
_CONTROLLER_PARAMETER_NAMES = frozenset(p.name for p in CONTROLLER_PARAMETERS)
#: Most ESO sub-steps per sample (``eso_substeps``): each sample runs that many Euler steps of six ESOs, so this
#: bounds the work of one fmi2DoStep (about 0.1 s at the bound).
MAX_ESO_SUBSTEPS = 10_000


class FaultTolerantController(Slave):
    """Sampled fault-tolerant cascade controller for the QUAV: adrc, cc1 or cc2 (Figure 2)."""

    default_experiment = {"start_time": 0.0, "stop_time": 50.0, "step_size": 1e-3}
    bundle = ("quav_ftc",)

    inputs = _INPUTS
    outputs = _OUTPUTS
    # sampled: the outputs change only at fmi2DoStep, so no input feeds through to them directly
    output_dependencies = {name: () for name in _OUTPUTS.names}
    # but the initial outputs are the probe's first sample of every input (setup)
    initial_dependencies = {name: _INPUTS.names for name in _OUTPUTS.names}
    controller = _choice("cc2", SELECTORS["controller"],
                         "controller: 'adrc' (linear ESO + ADRC law), 'cc1' (fixed-time ESO + ADRC law) "
                         "or 'cc2' (fixed-time ESO + fixed-time feedback, the paper's)")
    preset = _choice(DEFAULT_PRESET, SELECTORS["preset"],
                     "preset supplying the value of every parameter the host does not set: " + ", ".join(PRESET_NAMES))
    preset_parameters = VariableGroup({p.name: _declaration(p) for p in CONTROLLER_PARAMETERS})
    # FMI 3.0 build: a periodic input clock at the sample time, so that a host knows it is a sampled system; its
    # outputs change only at the ticks, where step runs one sample over the interval. FMI 2.0 has no clocks: there
    # every fmi2DoStep is a sample (fmi2="step"), and the FMU is as without this declaration.
    sample_clock = Clock("sample_interval", clocks=_OUTPUTS.names, fmi2="step",
                         description="the controller's sample instants, every sample_time of the resolved preset")

    def sample_interval(self) -> float:
        """The interval of ``sample_clock``: the resolved preset's sample time (at the end of initialisation)."""
        return self.resolved_preset().sample_time

    def set_preset_parameters(self) -> dict:
        """``{name: value}`` of the controller parameters the host set (:meth:`Slave.set_by_host`)."""
        return {name: self.__dict__[name] for name in self.set_by_host() & _CONTROLLER_PARAMETER_NAMES}

    def resolved_preset(self):
        """The preset named by ``preset`` with every controller parameter the host set applied."""
        return resolve_preset(self.preset, self.set_preset_parameters())

    def _checked_preset(self):
        """The resolved preset, the controller choice and the work bound checked (ValueError naming the parameter)."""
        if self.controller not in CONTROLLERS:
            raise ValueError(f"parameter controller = {self.controller!r}: choose one of {CONTROLLERS}")
        preset = self.resolved_preset()
        if preset.eso_substeps > MAX_ESO_SUBSTEPS:
            raise ValueError(f"parameter eso_substeps = {preset.eso_substeps}: at most {MAX_ESO_SUBSTEPS} "
                             "(every sample runs that many Euler steps of each ESO)")
        return preset

    def _built_core(self, preset):
        try:
            return make_controller(self.controller, preset)
        except ValueError as exc:
            raise ValueError(f"parameters of controller {self.controller!r}: {exc}") from None

    def _core_key_now(self) -> tuple:
        """What the core controller is built from: the controller, the preset and the parameters the host set."""
        return self.controller, self.preset, tuple(sorted(self.set_preset_parameters().items()))

    def setup(self, start_time):
        preset = self._checked_preset()
        self._core = self._built_core(preset)
        self._core_key = self._core_key_now()
        self._reset_pending = True
        inputs = self._checked_inputs(start_time, "the initial outputs cannot be computed")
        # The probe is a second controller built alike, not copy.deepcopy(self._core): deepcopy reads
        # every object's __dict__ through __reduce_ex__, and on CPython 3.11 an instance whose dict was
        # materialised loses the inline-attribute fast path, which made every later core.step of the
        # copied original about 4.5 us (45 %) slower (benchmarks/fmus/step_cost.py).
        probe = make_controller(self.controller, preset)
        self._publish(probe, inputs, preset.sample_time)

    def _checked_inputs(self, time, consequence="the step is refused") -> tuple:
        inputs = _INPUTS.read(self)
        bad = _INPUTS.first_non_finite(inputs)  # None also when finite inputs overflowed their sum
        if bad is not None:
            raise ValueError(f"input {bad} = {inputs[_INPUTS.names.index(bad)]!r} at t={time!r} is not finite; "
                             f"{consequence}")
        return inputs

    def _publish(self, core, inputs, step_size) -> None:
        """One controller sample on ``core`` (reset first when pending) and its outputs published."""
        measured = inputs[:_STATES]
        if self._reset_pending or core is not self._core:
            core.reset(measured)
        core.dt = step_size
        u, theta_d, phi_d, eso, fed = core.step(measured, _reference_rows(inputs))
        outputs = u + [theta_d, phi_d] + eso + fed
        # a finite sum proves every output finite: the search for the culprit runs only on failure
        if not isfinite(sum(outputs)) and (bad := _OUTPUTS.first_non_finite(outputs)) is not None:
            raise ValueError(f"the controller produced a non-finite {bad} ({outputs[_OUTPUTS.names.index(bad)]!r}); "
                             "the closed loop has diverged")
        _OUTPUTS.write(self, outputs)

    def step(self, time, step_size):
        inputs = _read_inputs(self)
        if not isfinite(sum(inputs)):
            self._checked_inputs(time)  # names the first non-finite input and refuses the step, if there is one
        self._publish(self._core, inputs, step_size)
        self._reset_pending = False

    # ------------------------------------------------------------------ FMU state
    def snapshot(self):
        # the core controller as plain numbers (Controller.get_state); restore rebuilds it from the parameters
        if "_core" not in self.__dict__:
            return {}
        return {"core": self._core.get_state().tolist(), "dt": self._core.dt, "reset_pending": self._reset_pending}

    def restore(self, snapshot) -> None:
        if snapshot == {}:
            for name in ("_core", "_core_key", "_reset_pending"):
                self.__dict__.pop(name, None)
            return
        if type(snapshot) is not dict or set(snapshot) != {"core", "dt", "reset_pending"}:
            raise ValueError("the FaultTolerantController snapshot is not {'core': [...], 'dt': ..., "
                             "'reset_pending': ...}")
        state, dt, reset_pending = snapshot["core"], snapshot["dt"], snapshot["reset_pending"]
        size = Controller.STATE_SIZE
        if type(state) is not list or len(state) != size or any(type(value) not in (float, int) for value in state):
            raise ValueError(f"the controller state is not {size} numbers")
        if type(dt) is not float or not (isfinite(dt) and dt > 0.0) or type(reset_pending) is not bool:
            raise ValueError(f"the controller's sample time {dt!r} or reset flag {reset_pending!r} is invalid")
        key = self._core_key_now()
        # built from the same parameters: the current core takes the state (nothing to resolve or build)
        core = self._core if self.__dict__.get("_core_key") == key else self._built_core(self._checked_preset())
        core.set_state(state)
        core.dt = dt
        self._core, self._core_key, self._reset_pending = core, key, reset_pending
