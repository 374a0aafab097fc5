"""Linear observer-based controller of one channel (linear ESO + linear state feedback),
as python-control systems.

The classic linear ADRC of Gao's bandwidth parameterisation is one instance
(:meth:`LinearADRC.from_bandwidths`); the linear limit and the describing-function
equivalents of the fixed-time design (:mod:`quav_ftc.analysis.fixed_time`) are others.

Structure (anchors: Gao 2003, Tian and Gao 2007, Herbst 2013)::

    z1' = z2 + l1 (y - z1)
    z2' = z3 + l2 (y - z1) + b0 u
    z3' =      l3 (y - z1)
    u   = (kp (r - z1) - kd z2 - z3) / b0

The reference enters through ``kp r`` only (no reference-derivative feedforward), which is
what a set-point step sees.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import control
import numpy as np


@dataclass(frozen=True)
class LinearADRC:
    """Gains of a linear ESO + state-feedback controller for a channel ``y'' = b u + f``.

    Attributes
    ----------
    l1, l2, l3 : float
        ESO gains on the output estimation error ``y - z1``.
    kp, kd : float
        Feedback gains on the position error and on the rate estimate.
    b0 : float
        The controller's model of the input gain ``b``.
    """

    l1: float
    l2: float
    l3: float
    kp: float
    kd: float
    b0: float

    def __post_init__(self):
        for name, value in asdict(self).items():
            if not np.isfinite(value):
                raise ValueError(f"LinearADRC.{name} must be finite, got {value!r}")
        if self.b0 == 0.0:
            raise ValueError("LinearADRC.b0 must be non-zero (the control law divides by it)")

    @classmethod
    def from_bandwidths(cls, wo: float, wc: float, b0: float) -> "LinearADRC":
        """Bandwidth parameterisation: observer poles at ``-wo`` (triple), controller at ``-wc`` (double).

        Parameters
        ----------
        wo, wc : float
            Observer and controller bandwidths [rad/s], both > 0.
        b0 : float
            Model input gain.
        """
        if not (wo > 0.0 and wc > 0.0):
            raise ValueError(f"bandwidths must be > 0, got wo={wo!r}, wc={wc!r}")
        return cls(l1=3.0 * wo, l2=3.0 * wo**2, l3=wo**3, kp=wc**2, kd=2.0 * wc, b0=b0)

    # -- the controller as a state-space system ------------------------------------------

    def state_space(self) -> control.StateSpace:
        """The controller with inputs ``(r, y)``, output ``u`` and states ``(z1, z2, z3)``."""
        l = np.array([self.l1, self.l2, self.l3])
        feedback = np.array([[self.kp, self.kd, 1.0]]) / self.b0
        a_model = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
        b_u = np.array([[0.0], [self.b0], [0.0]])
        # Substitute u = (kp r - K z)/b0 into the observer so the system is strictly (r, y) -> u.
        a = a_model - np.outer(l, [1.0, 0.0, 0.0]) - b_u @ feedback
        b = np.column_stack([b_u[:, 0] * self.kp / self.b0, l])
        c = -feedback
        d = np.array([[self.kp / self.b0, 0.0]])
        return control.ss(a, b, c, d, inputs=["r", "y"], outputs=["u"], states=["z1", "z2", "z3"])

    def controller_tf(self) -> control.TransferFunction:
        """Feedback part ``C(s)`` of the 2-DOF form ``u = C(s) (H(s) r - y)``."""
        return control.minreal(-control.ss2tf(self.state_space()[0, 1]), verbose=False)

    def prefilter_tf(self) -> control.TransferFunction:
        """Reference prefilter ``H(s)`` of the 2-DOF form ``u = C(s) (H(s) r - y)``."""
        u_from_r = control.ss2tf(self.state_space()[0, 0])
        return control.minreal(u_from_r / self.controller_tf(), verbose=False)

    def observer_poles(self) -> np.ndarray:
        """Roots of ``s^3 + l1 s^2 + l2 s + l3``."""
        return np.roots([1.0, self.l1, self.l2, self.l3])

    def feedback_poles(self) -> np.ndarray:
        """Roots of ``s^2 + kd s + kp`` (the closed loop with a perfect observer and ``b = b0``)."""
        return np.roots([1.0, self.kd, self.kp])

    def equivalent_bandwidths(self) -> tuple[float, float]:
        """The bandwidths ``(wo, wc)`` of the bandwidth-parameterised LADRC with the same integrated errors.

        ``wc = 2 kp / kd`` gives the same integrated step error of ``kp / (s^2 + kd s + kp)``
        (``kd/kp``, the sum of its time constants); ``wo = 3 l3 / l2`` gives the same integrated
        error of the total-disturbance estimate after a step in the disturbance (``l2/l3``).
        Both are exact for a bandwidth-parameterised design.
        """
        return 3.0 * self.l3 / self.l2, 2.0 * self.kp / self.kd


def closed_form_controller_tf(design: LinearADRC) -> control.TransferFunction:
    """``C(s)`` from the published closed form (anchors: Tian and Gao 2007, Herbst 2013).

    ``C(s) = [(kp l1 + kd l2 + l3) s^2 + (kp l2 + kd l3) s + kp l3]
    / [b0 s (s^2 + (l1 + kd) s + (l2 + kd l1 + kp))]``; used to check :meth:`LinearADRC.controller_tf`.
    """
    g = design
    num = [g.kp * g.l1 + g.kd * g.l2 + g.l3, g.kp * g.l2 + g.kd * g.l3, g.kp * g.l3]
    den = np.polymul([g.b0, 0.0], [1.0, g.l1 + g.kd, g.l2 + g.kd * g.l1 + g.kp])
    return control.tf(num, den)
