"""Linearisation (c): the fixed-time channel as a python-control nonlinear I/O system, and
``control.linearize`` of it with the finite-difference step made explicit.

The observer's right-hand side is the core's :meth:`quav_ftc.core.observers.FixedTimeESO.derivative`
(eq. 11) and the law the core's :func:`quav_ftc.core.laws.fixed_time_feedback` (eq. 15, in
continuous time); nothing of either is re-implemented here. ``control.linearize`` uses forward
differences ``(f(x + eps e_i) - f(x)) / eps``: with exponents below 1 the slope of
``[[e]]^a`` is infinite at ``e = 0``, so at (or near) zero error the result is set by ``eps``,
not by the system.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from quav_ftc.analysis.fixed_time import model_gain, tangent_design
from quav_ftc.analysis.ladrc import LinearADRC
from quav_ftc.analysis.loop import ChannelPlant, closed_loop
from quav_ftc.core.laws import fixed_time_feedback
from quav_ftc.core.observers import FixedTimeESO
from quav_ftc.core.params import FixedTimeESOGains, FixedTimeFeedbackGains


def fixed_time_controller(eso: FixedTimeESOGains = FixedTimeESOGains(),
                          law: FixedTimeFeedbackGains = FixedTimeFeedbackGains(),
                          closure: str = "input_gain") -> control.NonlinearIOSystem:
    """ESO (eq. 11) + law (eq. 15) + closure, with inputs ``(r, y)``, output ``u``, states ``Z``.

    ``U0`` is eq. (15) on ``x1 = Z1 - r``, ``x2 = Z2`` (set point: ``r' = r'' = 0``). The closure
    is the one of the core's ``controllers._Channel.law`` (``input_gain``: ``u = (U0 - Z3)/B0``,
    ESO fed ``u``; ``law_gain``: ``u = B0 U0 - Z3``, ESO fed ``u/B0``), in continuous time;
    tests/analysis/test_nonlinear.py checks the two agree.
    """
    model_gain(eso, closure)  # validates the closure name
    observer = FixedTimeESO(eso)
    law_gain = closure == "law_gain"

    def control_input(z, r):
        u0 = fixed_time_feedback(z[0] - r, z[1], law)
        return eso.B0 * u0 - z[2] if law_gain else (u0 - z[2]) / eso.B0

    def update(t, z, inputs, params):
        r, y = inputs
        u = control_input(z, r)
        fed = u / eso.B0 if law_gain else u
        return np.array(observer.derivative(z[0], z[1], z[2], y, fed))

    def output(t, z, inputs, params):
        return np.array([control_input(z, inputs[0])])

    return control.nlsys(update, output, inputs=["r", "y"], outputs=["u"],
                         states=["z1", "z2", "z3"], name="fixed_time_controller")


@dataclass(frozen=True)
class OperatingPoint:
    """A point of the closed channel with non-zero errors (not an equilibrium: the ESO's
    integral action drives every equilibrium to zero error, where the Jacobian does not exist).

    The plant sits at ``y = r + tracking_error``, ``y' = rate_error``; the ESO at
    ``Z1 = y + observer_error``, ``Z2 = y'``, ``Z3 = 0``.
    """

    tracking_error: float = 0.01
    rate_error: float = 0.01
    observer_error: float = 1e-3
    reference: float = 0.0

    def plant_state(self) -> np.ndarray:
        return np.array([self.reference + self.tracking_error, self.rate_error])

    def controller_state(self) -> np.ndarray:
        return np.array([self.reference + self.tracking_error + self.observer_error,
                         self.rate_error, 0.0])

    def controller_inputs(self) -> np.ndarray:
        return np.array([self.reference, self.reference + self.tracking_error])

    def tangent(self, eso: FixedTimeESOGains, law: FixedTimeFeedbackGains,
                closure: str = "input_gain") -> LinearADRC:
        """The exact Jacobian at this point (the controller sees ``x1 = Z1 - r``)."""
        return tangent_design(eso, law, observer_error=self.observer_error,
                              tracking_error=self.tracking_error + self.observer_error,
                              rate_error=self.rate_error, closure=closure)


def linearize_controller(point: OperatingPoint, eps: float,
                         eso: FixedTimeESOGains = FixedTimeESOGains(),
                         law: FixedTimeFeedbackGains = FixedTimeFeedbackGains(),
                         closure: str = "input_gain") -> control.StateSpace:
    """``control.linearize`` of :func:`fixed_time_controller` at ``point`` with step ``eps``."""
    if not (np.isfinite(eps) and eps > 0.0):
        raise ValueError(f"finite-difference step eps must be > 0, got {eps!r}")
    system = fixed_time_controller(eso, law, closure)
    return control.linearize(system, point.controller_state(), point.controller_inputs(), eps=eps,
                             inputs=["r", "y"], outputs=["u"], states=["z1", "z2", "z3"])


def linearize_closed_loop(plant: ChannelPlant, point: OperatingPoint, eps: float,
                          eso: FixedTimeESOGains = FixedTimeESOGains(),
                          law: FixedTimeFeedbackGains = FixedTimeFeedbackGains(),
                          closure: str = "input_gain") -> control.StateSpace:
    """``control.linearize`` of the whole channel (plant + ESO + law) with inputs ``(r, f)``.

    The nonlinear closed loop is the python-control interconnection of the plant and
    :func:`fixed_time_controller`; its states are ``(x1, x2, z1, z2, z3)``.
    """
    if not (np.isfinite(eps) and eps > 0.0):
        raise ValueError(f"finite-difference step eps must be > 0, got {eps!r}")
    system = closed_loop(plant, fixed_time_controller(eso, law, closure))
    state = np.concatenate([point.plant_state(), point.controller_state()])
    return control.linearize(system, state, [point.reference, 0.0], eps=eps)


def eps_study(plant: ChannelPlant, point: OperatingPoint, eps_values,
              eso: FixedTimeESOGains = FixedTimeESOGains(),
              law: FixedTimeFeedbackGains = FixedTimeFeedbackGains(),
              closure: str = "input_gain") -> dict:
    """How the finite-difference step changes the linearisation at ``point``.

    For every ``eps``: the equivalent :class:`LinearADRC` gains read off the linearised
    controller (``l_i = dZi'/dy``, ``kp = b0 du/dr``, ``kd = -b0 du/dZ2`` with ``b0`` the closure's
    model gain), their largest relative error against the exact Jacobian (when every error is
    non-zero), and the linearised closed loop's poles.

    Returns
    -------
    dict
        JSON-ready: ``eps``, ``gains`` (one dict per eps), ``max_relative_gain_error``,
        ``closed_loop_poles``, and the ``exact`` gains and poles (or None at a zero error).
    """
    try:
        exact = point.tangent(eso, law, closure)
    except ValueError:
        exact = None
    b0 = model_gain(eso, closure)
    rows, errors, poles = [], [], []
    for eps in eps_values:
        lin = linearize_controller(point, float(eps), eso, law, closure)
        gains = {"l1": lin.B[0, 1], "l2": lin.B[1, 1], "l3": lin.B[2, 1],
                 "kp": b0 * lin.D[0, 0], "kd": -b0 * lin.C[0, 1]}
        rows.append({k: float(v) for k, v in gains.items()})
        if exact is not None:
            errors.append(max(abs(gains[k] / getattr(exact, k) - 1.0) for k in gains))
        p = np.sort_complex(linearize_closed_loop(plant, point, float(eps), eso, law, closure).poles())
        poles.append([[float(z.real), float(z.imag)] for z in p])
    result = {"operating_point": point.__dict__, "closure": closure, "eps": [float(e) for e in eps_values],
              "gains": rows, "closed_loop_poles": poles,
              "max_relative_gain_error": errors if exact is not None else None,
              "exact": None}
    if exact is not None:
        exact_poles = np.sort_complex(closed_loop(plant, exact.state_space()).poles())
        result["exact"] = {"gains": {k: float(getattr(exact, k)) for k in ("l1", "l2", "l3", "kp", "kd")},
                           "closed_loop_poles": [[float(z.real), float(z.imag)] for z in exact_poles]}
    return result
