"""Part 4: the linear predictions against the core simulator's sampled nonlinear loop.

A small reference step on one channel, then a step in that channel's disturbance, simulated by
:func:`quav_ftc.core.simulator.simulate` (six channels, 1 ms, the preset's discretisation) and
predicted by ``control.forced_response`` of the linear closed loop
(:func:`quav_ftc.analysis.loop.closed_loop`). The channel starts at rest at 0 (X) with the ESO
started at the measurement, as in the linear model; Z is avoided because gravity is a large
constant disturbance the ESO has not yet estimated at t = 0.

The ADRC baseline is simulated with ``adrc_rate_reference = "none"`` (eq. 10 as printed,
``-K2 Z2``): the linear LADRC has no reference-rate feedforward, and with the tracking
differentiator's rate the response gains the zero of ``(kd s + kp)`` and about 13 % overshoot.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import control
import numpy as np

from quav_ftc.analysis.designs import DesignSettings, Reading
from quav_ftc.analysis.fixed_time import equivalent_design, linear_limit
from quav_ftc.analysis.ladrc import LinearADRC
from quav_ftc.analysis.loop import channel_plant, closed_loop
from quav_ftc.core.presets import get_preset
from quav_ftc.core.simulator import simulate
from quav_ftc.core.vocabulary import CHANNELS

#: Channels whose reference the scenario sets directly (rows of the simulator's reference).
REFERENCE_ROWS = {"X": 0, "Y": 1, "Z": 2, "psi": 3}


@dataclass(frozen=True)
class StepScenario:
    """A reference step at t = 0 and a disturbance step at ``disturbance_time`` on one channel.

    Duck-types the scenario interface of :func:`quav_ftc.core.simulator.simulate`. Every other
    channel holds its initial value (Z at ``hover_height``); no fault.
    """

    channel: str = "X"
    step: float = 0.01
    disturbance_step: float = 0.01
    disturbance_time: float = 2.5
    duration: float = 5.0
    sample_time: float = 1e-3
    hover_height: float = 2.0

    def __post_init__(self):
        if self.channel not in REFERENCE_ROWS or self.channel == "Z":
            raise ValueError(f"step scenarios exist for X, Y and psi, got channel {self.channel!r}")
        if not 0.0 < self.disturbance_time < self.duration:
            raise ValueError(f"disturbance_time must lie in (0, duration), got {self.disturbance_time!r}")

    @property
    def name(self) -> str:
        return f"step_{self.channel}_{self.step:g}"

    @property
    def initial_state(self) -> np.ndarray:
        x = np.zeros(12)
        x[2] = self.hover_height
        return x

    def reference(self, t: float) -> np.ndarray:
        r = np.zeros((4, 3))
        r[2, 0] = self.hover_height
        r[REFERENCE_ROWS[self.channel], 0] += self.step
        return r

    def effectiveness(self, t: float) -> np.ndarray:
        return np.ones(6)

    def disturbance(self, t: float) -> np.ndarray:
        f = np.zeros(6)
        if t >= self.disturbance_time:
            f[CHANNELS.index(self.channel)] = self.disturbance_step
        return f

    def inputs(self, t: np.ndarray) -> np.ndarray:
        """``(r, f)`` of the linear closed loop on the time grid ``t``, shape (2, len(t))."""
        return np.vstack([np.full(t.shape, self.step),
                          np.where(t >= self.disturbance_time, self.disturbance_step, 0.0)])


def predict(design: LinearADRC, scenario: StepScenario, t: np.ndarray) -> np.ndarray:
    """The linear closed loop's output on ``t`` (the plant of :func:`channel_plant`, with drag)."""
    loop = closed_loop(channel_plant(scenario.channel), design.state_space())
    return control.forced_response(loop, t, scenario.inputs(t)).outputs[0]


def agreement(simulated: np.ndarray, predicted: np.ndarray, t: np.ndarray,
              scenario: StepScenario) -> dict:
    """Deviation of the simulation from a prediction, in the two phases of the scenario.

    ``step_error``: max |y_sim - y_lin| before the disturbance, relative to the step;
    ``disturbance_error``: max |y_sim - y_lin| after it, relative to the predicted peak
    deviation caused by the disturbance (None when that is 0: no disturbance).
    """
    if scenario.step == 0.0:
        raise ValueError("agreement is relative to the step: the scenario's step must be non-zero")
    before = t < scenario.disturbance_time
    gap = np.abs(simulated - predicted)
    predicted_peak = float(np.max(np.abs(predicted[~before] - scenario.step)))
    simulated_peak = float(np.max(np.abs(simulated[~before] - scenario.step)))
    return {"step_error": float(np.max(gap[before]) / abs(scenario.step)),
            "disturbance_error": float(np.max(gap[~before]) / predicted_peak) if predicted_peak > 0.0 else None,
            "predicted_disturbance_peak": predicted_peak,
            "simulated_disturbance_peak": simulated_peak}


def crosscheck(settings: DesignSettings = DesignSettings(), steps=(1e-3, 1e-1),
               channel: str = "X", disturbance_per_step: float = 1.0,
               traces: dict | None = None) -> dict:
    """Simulate and predict the ADRC baseline and every cc2 reading for each step size.

    For cc2 the predictions are the linear limit (a) and the describing-function design (b)
    at the amplitude ``X = step``. The disturbance step is ``disturbance_per_step * step``.

    Parameters
    ----------
    traces : dict, optional
        If given, filled with ``{(controller, preset, step): (t, simulated, {label: predicted})}``
        for the plots.
    """
    runs = []
    baseline_preset = dataclasses.replace(get_preset(settings.baseline), adrc_rate_reference="none")
    for step in steps:
        scenario = StepScenario(channel=channel, step=step, disturbance_step=disturbance_per_step * step)
        cases = [("adrc", baseline_preset, {"ladrc_baseline": settings.baseline_design(channel)})]
        for name in settings.readings:
            r = Reading.from_preset(get_preset(name), channel)
            cases.append(("cc2", get_preset(name), {
                f"ft_linear_limit@{name}": linear_limit(r.eso, r.law, r.closure),
                f"ft_describing@{name}": equivalent_design(r.eso, r.law, step, r.closure)}))
        for controller, preset, predictions in cases:
            result = simulate(scenario, preset, controller)
            entry = {"controller": controller, "preset": preset.name, "step": step,
                     "disturbance_step": scenario.disturbance_step, "status": result.status,
                     "predictions": {}}
            if result.status == "ok":
                y = result.state[:, CHANNELS.index(channel)]
                predicted = {label: predict(design, scenario, result.t)
                             for label, design in predictions.items()}
                for label, y_lin in predicted.items():
                    entry["predictions"][label] = agreement(y, y_lin, result.t, scenario)
                if traces is not None:
                    traces[(controller, preset.name, step)] = (result.t, y, predicted)
            runs.append(entry)
    return {"channel": channel, "scenario": dataclasses.asdict(StepScenario(channel=channel)),
            "disturbance_per_step": disturbance_per_step, "runs": runs}
