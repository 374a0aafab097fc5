"""FaultTolerantController.fmu: the six-channel cascade controllers (adrc, cc1, cc2) as a sampled FMI slave.

A thin adapter over :class:`quav_ftc.core.controllers.Controller`. Sampled-data semantics:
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

from pyfmu_build import Boolean, Enumeration, Integer, Real, RealBlock, Slave, VariableGroup
from quav_ftc.core.controllers import make_controller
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

    def set_preset_parameters(self) -> dict:
        """``{name: value}`` of the controller parameters the host set (:meth:`Slave.set_by_host`)."""
        return {name: self.__dict__[name] for name in self.set_by_host() & _CONTROLLER_PARAMETER_NAMES}

    def resolved_preset(self):
        """The preset named by ``preset`` with every controller parameter the host set applied."""
        return resolve_preset(self.preset, self.set_preset_parameters())

    def setup(self, start_time):
        if self.controller not in CONTROLLERS:
            raise ValueError(f"parameter controller = {self.controller!r}: choose one of {CONTROLLERS}")
        preset = self.resolved_preset()
        try:
            self._core = make_controller(self.controller, preset)
        except ValueError as exc:
            raise ValueError(f"parameters of controller {self.controller!r}: {exc}") from None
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
        bad = _INPUTS.first_non_finite(inputs)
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
        if not isfinite(sum(outputs)):
            bad = _OUTPUTS.first_non_finite(outputs)
            raise ValueError(f"the controller produced a non-finite {bad} ({outputs[_OUTPUTS.names.index(bad)]!r}); "
                             "the closed loop has diverged")
        _OUTPUTS.write(self, outputs)

    def step(self, time, step_size):
        inputs = _read_inputs(self)
        if not isfinite(sum(inputs)):
            self._checked_inputs(time)  # names the first non-finite input and refuses the step
        self._publish(self._core, inputs, step_size)
        self._reset_pending = False
