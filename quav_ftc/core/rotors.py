"""The rotor-level plant (coupling ``rotors``): an X-configuration quadrotor with four rotors.

Airframe (:class:`RotorParameters`): Table 1's mass and inertia (the rigid body of
:class:`~quav_ftc.core.plant.Plant`), and the rotor geometry and coefficients of a DJI F450-class
frame (450 mm motor-to-motor diagonal) as given in Q. Quan, *Introduction to Multicopter Design and
Control*, Springer 2017 (its F450 example): arm length d = 0.225 m, thrust coefficient
c_T = 1.105e-5 N/(rad/s)^2, torque coefficient c_M = 1.779e-7 N m/(rad/s)^2, motor time constant
T_m = 0.0136 s, throttle-to-speed line C_R = 1148 rad/s, omega_b = -141.4 rad/s (full throttle:
omega_max = 1006.6 rad/s). A rotor's thrust is then limited to [0, T_max], T_max = c_T omega_max^2
= 11.2 N (thrust-to-weight 2.28 at Table 1's 2 kg); its drag torque is c f with c = c_M / c_T =
0.0161 m.

Rotor numbering and sense (PX4's "Quadrotor X"; z up, x forward): rotor 1 front right
(+l, -l), 2 rear left (-l, +l), 3 front left (+l, +l), 4 rear right (-l, -l), l = d / sqrt(2);
rotors 1, 2 turn counter-clockwise seen from above (their drag torque on the body is -c f),
3, 4 clockwise (+c f). The mixer (:func:`mixer_matrix`) maps rotor thrusts f to the wrench
``(T, tau_phi, tau_theta, tau_psi) = B f``: T = sum f, tau_phi = sum y_i f_i (about body x),
tau_theta = -sum x_i f_i (about body y), tau_psi = c sum s_i f_i. Its rows are orthogonal, so
``B^-1 = B^T diag(1/4, 1/(4 l^2), 1/(4 l^2), 1/(4 c^2))``.

Allocation (:meth:`RotorPlant.allocate`): the controller's U1 and angular accelerations become the
wanted wrench ``(U1, J1 U_phi, J2 U_theta, J3 U_psi)`` (the plant's eq. 7 reads U_theta etc. as
angular accelerations), the inverse mixer gives rotor thrusts, and the saturation policy
(:data:`ROTOR_SATURATIONS`) brings them into [0, T_max]:

- ``clip`` (the default): each rotor clipped alone (the wrench then changes in every component);
- ``attitude_priority`` (as autopilot mixers do): roll and pitch torque are kept;
  if their rotor spread alone exceeds T_max they are scaled down together to fit; the collective
  is then moved by as little as needed to bring every rotor into range, and the yaw torque is
  scaled down (0 to 1) by as much as needed to keep it there. Moving the collective adds thrust the
  controller did not ask for: with the paper's controllers, whose initial transients ask for far
  more torque than four rotors give, this policy made cc2 climb away on the rotors preset, where
  ``clip`` tracks (docs/faults.md), hence the default.

Motors: each rotor's thrust m_i follows its command c_i with a first-order lag
``m_i' = (c_i - m_i) / T_m`` (T_m applied to thrust: linearised about a speed, T = c_T omega^2 has
the speed's time constant). The command is held over the sample, so the lag is integrated exactly,
``m(s) = c + (m(0) - c) exp(-s / T_m)``, and the rigid body's RK4 stages see the thrust at their own
times. T_m = 0 means no lag. The four motor states are internal to :class:`RotorPlant`
(``motor``; :meth:`RotorPlant.get_state` / :meth:`RotorPlant.set_state`), start at hover
(M G / 4 each) and the 12-state vector and :class:`~quav_ftc.core.result.SimulationResult` stay as
for the other couplings.

Rotor faults reach the plant as 8 numbers per sample (:data:`ROTOR_INPUT_NAMES`): the
effectiveness eta_i in [0, 1] multiplying rotor i's thrust, and a stuck thrust s_i: s_i >= 0
replaces the rotor's thrust by s_i (stuck, or float with s_i = 0), s_i < 0 means free. The applied
thrust is ``f_i = s_i if s_i >= 0 else eta_i m_i``. The scenario's rotor faults
(:mod:`quav_ftc.core.rotor_faults`) generate them. The six channel effectiveness factors rho of the
other couplings are not used by this coupling (a rotor fault acts through its thrust, hence on the
total thrust and the torques together).

Translation and attitude are the rigid body of the ``rigid_body`` coupling with U1 = T and
U_theta, U_phi, U_psi = tau_theta / J2, tau_phi / J1, tau_psi / J3: with healthy rotors, no lag and
no saturation the two couplings coincide (tests/core/test_rotors.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quav_ftc.core.params import PlantParameters
from quav_ftc.core.plant import Plant

#: Saturation policies of the rotor allocation (module docstring).
ROTOR_SATURATIONS = ("clip", "attitude_priority")
#: The rotors' names, in order.
ROTOR_NAMES = ("rotor1", "rotor2", "rotor3", "rotor4")
#: The 8 per-sample rotor inputs: effectiveness eta_i, then stuck thrust s_i (< 0: free).
ROTOR_INPUT_NAMES = tuple(f"eta_{r}" for r in ROTOR_NAMES) + tuple(f"stuck_{r}" for r in ROTOR_NAMES)
#: The rotor inputs of a healthy vehicle.
HEALTHY_ROTOR_INPUTS = (1.0, 1.0, 1.0, 1.0, -1.0, -1.0, -1.0, -1.0)
#: Rotor positions in units of l = d / sqrt(2) (x forward, y left) and drag-torque signs (PX4 quad X).
_ROTOR_X = (1.0, -1.0, 1.0, -1.0)
_ROTOR_Y = (-1.0, 1.0, 1.0, -1.0)
_ROTOR_SPIN = (-1.0, -1.0, 1.0, 1.0)


@dataclass(frozen=True)
class RotorParameters:
    """Rotor geometry, coefficients, motor lag and saturation policy (module docstring for the source).

    Attributes
    ----------
    arm_length : float
        Centre to rotor axis d [m].
    thrust_coefficient, torque_coefficient : float
        c_T [N/(rad/s)^2] and c_M [N m/(rad/s)^2].
    max_rotor_speed : float
        omega_max [rad/s] at full throttle.
    motor_time_constant : float
        T_m [s] of the first-order thrust lag (0: none).
    saturation : {"attitude_priority", "clip"}
        :data:`ROTOR_SATURATIONS`.
    """

    arm_length: float = 0.225
    thrust_coefficient: float = 1.105e-5
    torque_coefficient: float = 1.779e-7
    max_rotor_speed: float = 1148.0 - 141.4
    motor_time_constant: float = 0.0136
    saturation: str = "clip"

    def __post_init__(self) -> None:
        for name in ("arm_length", "thrust_coefficient", "torque_coefficient", "max_rotor_speed"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"rotor parameter {name} must be a finite number > 0, got {value!r}")
        if not (math.isfinite(self.motor_time_constant) and self.motor_time_constant >= 0.0):
            raise ValueError(f"rotor parameter motor_time_constant must be a finite number >= 0, "
                             f"got {self.motor_time_constant!r}")
        if self.saturation not in ROTOR_SATURATIONS:
            raise ValueError(f"rotor saturation must be one of {ROTOR_SATURATIONS}, got {self.saturation!r}")

    @property
    def max_thrust(self) -> float:
        """T_max = c_T omega_max^2 [N], the most one rotor pushes."""
        return self.thrust_coefficient * self.max_rotor_speed**2

    @property
    def torque_ratio(self) -> float:
        """c = c_M / c_T [m]: a rotor's drag torque per newton of thrust."""
        return self.torque_coefficient / self.thrust_coefficient


def mixer_matrix(rotors: RotorParameters = RotorParameters()) -> np.ndarray:
    """B (4, 4): ``(T, tau_phi, tau_theta, tau_psi) = B @ f`` for rotor thrusts f (module docstring)."""
    l = rotors.arm_length / math.sqrt(2.0)
    c = rotors.torque_ratio
    return np.array([
        [1.0, 1.0, 1.0, 1.0],
        [l * y for y in _ROTOR_Y],
        [-l * x for x in _ROTOR_X],
        [c * s for s in _ROTOR_SPIN],
    ])


def inverse_mixer_matrix(rotors: RotorParameters = RotorParameters()) -> np.ndarray:
    """B^-1 (4, 4) in closed form, ``B^T diag(1/4, 1/(4 l^2), 1/(4 l^2), 1/(4 c^2))``."""
    b = mixer_matrix(rotors)
    return b.T / np.sum(b * b, axis=1)


def _desaturate(f_att, f_collective, f_yaw, top):
    """Rotor thrusts under ``attitude_priority`` from the roll/pitch, collective and yaw parts (lists of 4)."""
    low, high = min(f_att), max(f_att)
    if high - low > top:
        # Roll/pitch alone do not fit: scale them to the full range, no yaw.
        k = top / (high - low)
        f_att = [k * v for v in f_att]
        low, high = k * low, k * high
        return [min(max(v - low, 0.0), top) for v in f_att]  # the clip removes rounding only
    # The collective (the same on each rotor), moved as little as needed into [-low, top - high].
    collective = min(max(f_collective, -low), top - high)
    base = [a + collective for a in f_att]
    # The largest yaw fraction in [0, 1] that keeps every rotor in [0, top].
    k = 1.0
    for b, y in zip(base, f_yaw):
        if y > 0.0 and b + y > top:
            k = min(k, (top - b) / y)
        elif y < 0.0 and b + y < 0.0:
            k = min(k, -b / y)
    k = max(k, 0.0)
    return [min(max(b + k * y, 0.0), top) for b, y in zip(base, f_yaw)]


class RotorPlant:
    """The 12-state rigid body driven by four lagged, saturating, possibly faulty rotors.

    Parameters
    ----------
    params : PlantParameters
        Table 1 by default (mass, inertia, drag, gravity).
    rotors : RotorParameters
        The airframe's rotors (module docstring).
    """

    coupling = "rotors"

    def __init__(self, params: PlantParameters = PlantParameters(), rotors: RotorParameters = RotorParameters()):
        self.params = params
        self.rotors = rotors
        # The rigid body's accelerations are the rigid_body coupling's (same checks of params).
        self._body = Plant(params, "rigid_body")
        self._inverse = inverse_mixer_matrix(rotors).tolist()
        self._mixer = mixer_matrix(rotors).tolist()
        self._top = rotors.max_thrust
        self._tau = rotors.motor_time_constant
        self._clip = rotors.saturation == "clip"
        self._inertia = (params.J1, params.J2, params.J3)
        self._inv_inertia = (1.0 / params.J1, 1.0 / params.J2, 1.0 / params.J3)
        self._inv_m = 1.0 / params.M
        self._g = params.G
        self.reset()

    @property
    def hover_thrust(self) -> float:
        """M G / 4 [N]: each rotor's thrust in hover."""
        return self.params.M * self.params.G / 4.0

    def reset(self, motor=None) -> None:
        """Motor states to ``motor`` (4 thrusts [N]), by default hover."""
        self.motor = [self.hover_thrust] * 4 if motor is None else [float(v) for v in motor]

    def get_state(self) -> list:
        """The four motor thrusts [N] (the plant's only state besides the 12 of the rigid body)."""
        return list(self.motor)

    def set_state(self, state) -> None:
        values = [float(v) for v in state]
        if len(values) != 4 or not all(math.isfinite(v) for v in values):
            raise ValueError(f"rotor plant state must be 4 finite motor thrusts, got {state!r}")
        self.motor = values

    # -- allocation and wrench -------------------------------------------------------------------
    def wanted_wrench(self, u) -> list:
        """``(T, tau_phi, tau_theta, tau_psi)`` the controller's 7 inputs ask for."""
        j1, j2, j3 = self._inertia
        return [u[0], j1 * u[5], j2 * u[4], j3 * u[6]]

    def allocate(self, u) -> list:
        """The four rotor thrust commands in [0, T_max] for the controller's inputs ``u`` (7,)."""
        inv = self._inverse
        w = self.wanted_wrench(u)
        top = self._top
        if self._clip:
            return [min(max(sum(inv[i][j] * w[j] for j in range(4)), 0.0), top) for i in range(4)]
        f_att = [inv[i][1] * w[1] + inv[i][2] * w[2] for i in range(4)]
        f_yaw = [inv[i][3] * w[3] for i in range(4)]
        return _desaturate(f_att, w[0] / 4.0, f_yaw, top)

    def wrench(self, f) -> list:
        """``(T, tau_phi, tau_theta, tau_psi)`` of rotor thrusts ``f`` (4,)."""
        b = self._mixer
        return [sum(b[i][j] * f[j] for j in range(4)) for i in range(4)]

    def applied_thrust(self, motor, rotor_inputs) -> list:
        """Rotor thrusts after the faults: ``s_i`` where stuck (``s_i >= 0``), else ``eta_i m_i``."""
        return [rotor_inputs[4 + i] if rotor_inputs[4 + i] >= 0.0 else rotor_inputs[i] * motor[i] for i in range(4)]

    # -- the per-sample path ---------------------------------------------------------------------
    def _drive(self, w, F):
        """``(drive, thrust)`` of :meth:`Plant.accelerations_fast` for the wrench ``w`` and disturbance ``F``."""
        ji1, ji2, ji3 = self._inv_inertia
        a = w[0] * self._inv_m
        return ((F[0], F[1], F[2] - self._g, w[2] * ji2 + F[3], w[1] * ji1 + F[4], w[3] * ji3 + F[5]),
                (a, a, a))

    def _accelerations(self, x, f, F):
        return self._body.accelerations_fast(x, *self._drive(self.wrench(f), F))

    def _motor_at(self, m0, c, s):
        if self._tau == 0.0:
            return c
        decay = math.exp(-s / self._tau)
        return [ci + (mi - ci) * decay for mi, ci in zip(m0, c)]

    def advance_fast_with_accelerations(self, x, u, rotor_inputs, F, dt: float, substeps: int = 1):
        """One held sample: ``(x_next, accelerations at x)``; advances the motor states too.

        ``rotor_inputs``: the 8 values of :data:`ROTOR_INPUT_NAMES`, held over the sample (unchecked).
        The rigid body is integrated with ``substeps`` classical RK4 steps, each stage with the
        rotor thrust at its own time (the exact lag solution).
        """
        c = self.allocate(u)
        m0 = self.motor
        # The applied thrust is affine in the lag's decay d(s) = exp(-s / T_m): f(s) = fixed + d(s) fading
        # (a stuck rotor has no fading part), so is the wrench; two wrenches per sample serve every stage.
        fixed = self.applied_thrust(c, rotor_inputs)
        fading = [0.0 if rotor_inputs[4 + i] >= 0.0 else rotor_inputs[i] * (m0[i] - c[i]) for i in range(4)]
        w_fixed, w_fading = self.wrench(fixed), self.wrench(fading)
        tau = self._tau
        acc = self._body.accelerations_fast
        h = dt / substeps
        x = list(x)
        start = None
        for j in range(substeps):
            s0 = j * h
            d1, d2, d4 = ((0.0, 0.0, 0.0) if tau == 0.0 else
                          (math.exp(-s0 / tau), math.exp(-(s0 + 0.5 * h) / tau), math.exp(-(s0 + h) / tau)))
            drive1 = self._drive([a + d1 * b for a, b in zip(w_fixed, w_fading)], F)
            drive2 = self._drive([a + d2 * b for a, b in zip(w_fixed, w_fading)], F)
            drive4 = self._drive([a + d4 * b for a, b in zip(w_fixed, w_fading)], F)
            k1 = acc(x, *drive1)
            if start is None:
                start = k1
            xa = _stage(x, x[6:], k1, 0.5 * h)
            k2 = acc(xa, *drive2)
            xb = _stage(x, xa[6:], k2, 0.5 * h)
            k3 = acc(xb, *drive2)
            xc = _stage(x, xb[6:], k3, h)
            k4 = acc(xc, *drive4)
            rates = [(a + 2.0 * (b + cc) + d) / 6.0 for a, b, cc, d in zip(x[6:], xa[6:], xb[6:], xc[6:])]
            accs = [(a + 2.0 * (b + cc) + d) / 6.0 for a, b, cc, d in zip(k1, k2, k3, k4)]
            x = _stage(x, rates, accs, h)
        self.motor = self._motor_at(m0, c, dt)
        return tuple(x), start

    def held_thrust(self, u, rotor_inputs) -> list:
        """The applied rotor thrusts at the start of a sample that holds ``u`` (without lag: the new command)."""
        return self.applied_thrust(self._motor_at(self.motor, self.allocate(u), 0.0), rotor_inputs)

    def accelerations_now(self, x, u, rotor_inputs, F):
        """The six accelerations at ``x`` at the start of a sample that holds ``u`` (motor states unchanged)."""
        return self._accelerations(x, self.held_thrust(u, rotor_inputs), F)


def _stage(x, rates, accelerations, h):
    """``x + h (rates, accelerations)`` as a 12-list."""
    return [p + h * v for p, v in zip(x[:6], rates)] + [v + h * a for v, a in zip(x[6:], accelerations)]
