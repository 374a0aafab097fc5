"""FaultTolerantController.fmu: the six-channel cascade controllers (adrc, cc1, cc2) as a sampled FMI slave.

A thin adapter over :class:`quav_ftc.core.controllers.Controller`. Sampled-data semantics:
``fmi2DoStep(t, h)`` samples the inputs set before the call (the measured states and the
reference at ``t``), runs one controller sample of length ``h`` and publishes the control held
over ``[t, t + h)``. A Gauss-Seidel master that steps this FMU before the plant therefore closes
the true sampled-data loop with no extra delay. The estimates start at the measurement of the
first ``fmi2DoStep`` (as the reference simulator resets the controller at ``x0``); the initial
outputs (after initialisation) are that first sample computed from the initial inputs with the
preset's sample time, on a copy, so they do not advance the controller.

Parameters: ``controller``, ``preset`` (the defaults) and one parameter per preset field the
controller uses, per channel for the gains (``eso_M1_X``, ``feedback_l2_psi``, ...). A parameter
left at its start value (the ``paper`` preset's value) takes the chosen preset's value; a
parameter set to any other value overrides it (docs/fmus.md).
"""

from __future__ import annotations

import copy
import dataclasses
import math

from pyfmu_build import Boolean, Integer, Real, Slave, String
from quav_ftc.core.controllers import CONTROLLER_NAMES, make_controller
from quav_ftc.core.params import CHANNELS
from quav_ftc.core.presets import PRESET_NAMES, get_preset
from quav_ftc.fmu_interface import (
    ATTITUDE_REFERENCE_NAMES,
    CONTROL_NAMES,
    ESO_NAMES,
    REFERENCE_NAMES,
    STATE_NAMES,
    RealBlock,
    channel_unit,
    description_of,
)

_DEFAULT_PRESET = get_preset("paper")
#: Preset fields the controller does not read (plant-side or identification) or that come from the step size.
_NOT_CONTROLLER_FIELDS = {"name", "description", "coupling", "sample_time", "plant_substeps", "plant"}
#: Prefix of the per-channel gain parameters of each per-channel Preset field.
_GAIN_PREFIX = {"eso": "eso", "feedback": "feedback", "linear_eso": "leso", "adrc_law": "adrc"}
_GAIN_GROUP_TEXT = {"eso": "fixed-time ESO (eq. 11)", "feedback": "fixed-time feedback (eq. 15)",
                    "linear_eso": "linear ESO (eq. 10)", "adrc_law": "ADRC law and tracking differentiator (eq. 10)"}
#: Units of gains with an SI unit; the others multiply fractional powers of the channel's error
#: (their unit depends on channel and exponent) and are declared "1".
_GAIN_UNITS = {("linear_eso", "wo"): "rad/s", ("adrc_law", "wc"): "rad/s", ("adrc_law", "h0"): "s"}
_SCALAR_TEXT = {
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
class _PresetParameter:
    """One FMI parameter mapped onto a preset field (``channel`` and ``gain`` for per-channel gains)."""

    name: str
    field: str
    start: object
    unit: str
    description: str
    channel: int = -1
    gain: str = ""


def _preset_parameters() -> list:
    out = [_PresetParameter("M", "plant", _DEFAULT_PRESET.plant.M, "kg", "vehicle mass the AISC assumes")]
    for preset_field in dataclasses.fields(_DEFAULT_PRESET):
        name = preset_field.name
        if name in _NOT_CONTROLLER_FIELDS:
            continue
        value = getattr(_DEFAULT_PRESET, name)
        if isinstance(value, tuple) and not dataclasses.is_dataclass(value[0]):
            unit, text = _SCALAR_TEXT.get(name, ("1", f"preset field {name}"))
            for i, channel in enumerate(CHANNELS):
                start, note = (0.0, " (0: unbounded)") if value[i] == math.inf else (value[i], "")
                out.append(_PresetParameter(f"{name}_{channel}", name, start, unit,
                                            f"{text}, channel {channel}{note}", i))
        elif isinstance(value, tuple):
            for i, channel in enumerate(CHANNELS):
                for gain in dataclasses.fields(value[i]):
                    if gain.name == "tanh_width":
                        unit = channel_unit(channel, 0)
                    else:
                        unit = _GAIN_UNITS.get((name, gain.name), "1")
                    out.append(_PresetParameter(
                        f"{_GAIN_PREFIX.get(name, name)}_{gain.name}_{channel}", name, getattr(value[i], gain.name),
                        unit, f"{_GAIN_GROUP_TEXT.get(name, name)}, channel {channel}: {gain.name}", i, gain.name))
        else:
            unit, text = _SCALAR_TEXT.get(name, ("1", f"preset field {name}"))
            out.append(_PresetParameter(name, name, value, unit, text))
    return out


_PARAMETERS = _preset_parameters()


def _declaration(p: _PresetParameter):
    if isinstance(p.start, bool):
        return Boolean(p.start, causality="parameter", description=p.description)
    if isinstance(p.start, str):
        return String(p.start, causality="parameter", description=p.description)
    if isinstance(p.start, int) and not isinstance(p.start, bool):
        return Integer(p.start, causality="parameter", description=p.description)
    return Real(float(p.start), causality="parameter", unit=p.unit or "1", description=p.description)


def _input_description(name: str) -> str:
    return f"measured {description_of(name)}" if name in STATE_NAMES else description_of(name)


def _output_description(name: str) -> str:
    return description_of(name) + (", held over the sample" if name in CONTROL_NAMES else " at this sample")


_INPUTS = RealBlock(STATE_NAMES + REFERENCE_NAMES, "input", descriptions=_input_description, starts=[0.0] * 24)
_OUTPUTS = RealBlock(CONTROL_NAMES + ATTITUDE_REFERENCE_NAMES + ESO_NAMES, "output",
                     descriptions=_output_description)


def _reference_rows(values) -> list:
    """The 12 reference inputs as the core's 4 rows (value, first, second derivative)."""
    return [values[0:3], values[3:6], values[6:9], values[9:12]]


class FaultTolerantController(Slave):
    """Sampled fault-tolerant cascade controller for the QUAV: adrc, cc1 or cc2 (Figure 2)."""

    default_experiment = {"start_time": 0.0, "stop_time": 50.0, "step_size": 1e-3}
    bundle = ("quav_ftc",)

    locals().update(_INPUTS.declare())
    locals().update(_OUTPUTS.declare())
    controller = String("cc2", causality="parameter",
                        description="controller: 'adrc' (linear ESO + ADRC law), 'cc1' (fixed-time ESO + ADRC law) "
                                    "or 'cc2' (fixed-time ESO + fixed-time feedback, the paper's)")
    preset = String(_DEFAULT_PRESET.name, causality="parameter",
                    description="preset supplying the value of every parameter left at its start value: "
                                + ", ".join(PRESET_NAMES))
    locals().update({p.name: _declaration(p) for p in _PARAMETERS})

    def resolved_preset(self):
        """The preset named by ``preset`` with every parameter that differs from its start value applied."""
        if self.preset not in PRESET_NAMES:
            raise ValueError(f"parameter preset = {self.preset!r}: choose one of {PRESET_NAMES}")
        base = get_preset(self.preset)
        scalars, gains = {}, {}
        for p in _PARAMETERS:
            value = getattr(self, p.name)
            if value == p.start:
                continue
            if isinstance(value, float) and not math.isfinite(value):
                raise ValueError(f"parameter {p.name} = {value!r} is not finite")
            if p.field == "plant":
                scalars["plant"] = dataclasses.replace(base.plant, M=value)
            elif p.channel >= 0 and not p.gain:
                # per-channel numbers (input_limits): 0 stands for the unbounded inf
                gains.setdefault(p.field, {})[p.channel] = math.inf if value == 0.0 else value
            elif p.channel >= 0:
                gains.setdefault(p.field, {}).setdefault(p.channel, {})[p.gain] = value
            else:
                scalars[p.field] = value
        for field, per_channel in gains.items():
            values = list(getattr(base, field))
            for i, changes in per_channel.items():
                values[i] = dataclasses.replace(values[i], **changes) if isinstance(changes, dict) else changes
            scalars[field] = tuple(values)
        try:
            return dataclasses.replace(base, name=f"{base.name}+fmu_parameters" if scalars else base.name, **scalars)
        except ValueError as exc:
            raise ValueError(f"parameters: {exc}") from None

    def setup(self, start_time):
        if self.controller not in CONTROLLER_NAMES:
            raise ValueError(f"parameter controller = {self.controller!r}: choose one of {CONTROLLER_NAMES}")
        preset = self.resolved_preset()
        if not 0 < preset.plant.M < math.inf:
            raise ValueError(f"parameter M = {preset.plant.M!r}: the mass must be a finite number > 0")
        try:
            self._core = make_controller(self.controller, preset)
        except ValueError as exc:
            raise ValueError(f"parameters of controller {self.controller!r}: {exc}") from None
        self._reset_pending = True
        inputs = self._checked_inputs(start_time)
        probe = copy.deepcopy(self._core)
        self._publish(probe, inputs, preset.sample_time)

    def _checked_inputs(self, time) -> list:
        inputs = _INPUTS.read(self)
        bad = _INPUTS.first_non_finite(inputs)
        if bad is not None:
            raise ValueError(f"input {bad} = {inputs[_INPUTS.names.index(bad)]!r} at t={time!r} is not finite; "
                             "the step is refused")
        return inputs

    def _publish(self, core, inputs, step_size) -> None:
        """One controller sample on ``core`` (reset first when pending) and its outputs published."""
        measured = inputs[:12]
        if self._reset_pending or core is not self._core:
            core.reset(measured)
        core.dt = step_size
        u, theta_d, phi_d, eso, _ = core.step(measured, _reference_rows(inputs[12:]))
        outputs = u + [theta_d, phi_d] + eso
        bad = _OUTPUTS.first_non_finite(outputs)
        if bad is not None:
            raise ValueError(f"the controller produced a non-finite {bad} ({outputs[_OUTPUTS.names.index(bad)]!r}); "
                             "the closed loop has diverged")
        _OUTPUTS.write(self, outputs)

    def step(self, time, step_size):
        inputs = self._checked_inputs(time)
        self._publish(self._core, inputs, step_size)
        self._reset_pending = False
