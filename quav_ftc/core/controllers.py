"""The six-channel cascade controllers of Figure 2: ``adrc``, ``cc1`` and ``cc2``.

- ``adrc``: linear ESO (eq. 10) + ADRC law with Han's tracking differentiator (eq. 10).
- ``cc1`` ("Composite Controller 1"): fixed-time ESO (eq. 11) + the same ADRC law.
- ``cc2`` ("Composite Controller 2", the paper's): fixed-time ESO + fixed-time feedback (eq. 15).

One sample of the cascade (:meth:`Controller.update` at ``t_k``):

1. X, Y, Z channels: virtual controls U_X, U_Y, U_Z from the laws on the ESO estimates
   (:func:`~quav_ftc.core.laws.adrc_law` for adrc and cc1, eq. 15 for cc2).
2. AISC (eq. 2-4, :func:`~quav_ftc.core.aisc.attitude_inverse`): theta_d, phi_d and the thrust U1
   from (U_X, U_Y, U_Z) and the measured yaw, with U_Z floored at ``Preset.min_vertical_accel``
   and |theta_d|, |phi_d| bounded by ``Preset.max_tilt``.
3. theta, phi, psi channels: U_theta, U_phi, U_psi tracking (theta_d, phi_d, psi_d).
4. Every ESO advances one sample with this sample's measurement and the input it is fed.

For cc2 the error of eq. (13) is formed on the estimates, ``xi1 = Z1 - r``, ``xi2 = Z2 - r'``, and
the closure (``Preset.closure``) adds ``r''`` and cancels ``Z3``. The controller holds all of its
discrete state; :meth:`Controller.get_state` / :meth:`Controller.set_state` round-trip it
bit-for-bit as one flat float array.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quav_ftc.core.aisc import attitude_inverse, thrust_vector
from quav_ftc.core.laws import FixedTimeFeedback, TrackingDifferentiator, adrc_law
from quav_ftc.core.observers import FixedTimeESO, LinearESO
from quav_ftc.core.presets import Preset, get_preset
from quav_ftc.core.vocabulary import CHANNELS, CONTROLLERS

_X, _Y, _Z, _THETA, _PHI, _PSI = range(6)


@dataclass
class ControllerOutput:
    """What one controller sample produces.

    Attributes
    ----------
    u : numpy.ndarray (7,)
        Applied inputs U1, U_X, U_Y, U_Z, U_theta, U_phi, U_psi (``result.CONTROL_NAMES``).
    theta_d, phi_d : float
        AISC attitude references.
    eso : numpy.ndarray (6, 3)
        The estimates Z1, Z2, Z3 per channel the laws used at this sample.
    eso_input : numpy.ndarray (6,)
        The input each ESO was fed at this sample (its ``B0 * eso_input`` is the modelled effect).
    reference : numpy.ndarray (6,)
        The desired value per channel (X_d, Y_d, Z_d, theta_d, phi_d, psi_d).
    """

    u: np.ndarray
    theta_d: float
    phi_d: float
    eso: np.ndarray
    eso_input: np.ndarray
    reference: np.ndarray


class _Channel:
    """One channel: its observer, its law and the closure."""

    def __init__(self, kind: str, preset: Preset, index: int):
        self.fixed_time_law = kind == "cc2"
        if kind == "adrc":
            self.observer = LinearESO(preset.linear_eso[index], preset.eso_substeps)
            self.b = preset.linear_eso[index].b0
            self.law_gain_closure = False
        else:
            self.observer = FixedTimeESO(preset.eso[index], preset.eso_substeps)
            self.b = preset.eso[index].B0
            self.law_gain_closure = preset.closure == "law_gain"
        # The ESO is fed the bounded input, so the bound cannot wind the estimate up.
        self.limit = preset.input_limits[index]
        if self.b == 0.0:
            raise ValueError(f"channel {CHANNELS[index]}: the ESO input gain must be non-zero")
        if self.fixed_time_law:
            gains = preset.feedback[index]
            if self.law_gain_closure:
                # Eq. (15)'s output U acts on the channel as B0 U (the law-gain reading of B0):
                # the law in acceleration units has gains B0 * lambda, and the implicit scheme
                # must see that loop gain to solve the right closed loop.
                gains = gains.time_scaled(1.0, input_gain=self.b)
            self.feedback = FixedTimeFeedback(gains, preset.feedback_discretisation)
            self.td = None
        else:
            g = preset.adrc_law[index]
            self.K1, self.K2 = g.K1, g.K2
            # Under the law-gain closure the ADRC law's output is already an acceleration
            # (presets.CLOSURES): it is applied undivided and the ESO is fed u / B0.
            self.adrc_divisor = 1.0 if self.law_gain_closure else self.b
            self.td = TrackingDifferentiator(g.R, g.h0)
            self.use_rate_reference = preset.adrc_rate_reference == "td"

    def law(self, r: float, r1: float, r2: float, dt: float):
        """``(u, fed)``: the applied input and what the ESO is fed (closure of ``Preset.closure``)."""
        o = self.observer
        lim = self.limit
        if self.fixed_time_law:
            u0 = self.feedback.control(o.z1 - r, o.z2 - r1, dt)
            if self.law_gain_closure:
                u = u0 + r2 - o.z3
                u = -lim if u < -lim else (lim if u > lim else u)
                return u, u / self.b
            u = (u0 + r2 - o.z3) / self.b
            u = -lim if u < -lim else (lim if u > lim else u)
            return u, u
        v1, v2, _ = self.td.update(r, dt)
        if not self.use_rate_reference:
            v2 = 0.0
        u = adrc_law(v1, v2, o.z1, o.z2, o.z3, self.K1, self.K2, self.adrc_divisor)
        u = -lim if u < -lim else (lim if u > lim else u)
        return u, (u / self.b if self.law_gain_closure else u)


class Controller:
    """A sampled six-channel cascade controller (module docstring).

    Parameters
    ----------
    kind : {"adrc", "cc1", "cc2"}
    preset : Preset
    """

    def __init__(self, kind: str, preset: Preset):
        if kind not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, got {kind!r}")
        self.kind = kind
        self.preset = preset
        self.dt = preset.sample_time
        self.mass = preset.plant.M
        self.channels = [_Channel(kind, preset, i) for i in range(6)]
        self._observers = tuple(c.observer for c in self.channels)
        self.attitude_td = None
        if kind == "cc2" and preset.attitude_reference == "tracking_differentiator":
            self.attitude_td = (
                TrackingDifferentiator(preset.attitude_td_R, preset.attitude_td_h0),
                TrackingDifferentiator(preset.attitude_td_R, preset.attitude_td_h0),
            )
        self._realised = preset.position_eso_input == "realised"
        self._min_uz = preset.min_vertical_accel
        # tan once here: the per-sample AISC bounds tangents (aisc.attitude_inverse).
        self._tan_max_tilt = math.tan(preset.max_tilt)
        self.reset(np.zeros(12))

    @property
    def eso_gains(self) -> np.ndarray:
        """(6,): each ESO's input gain (B0 of eq. 11, b0 of eq. 10)."""
        return np.array([c.b for c in self.channels])

    def reset(self, initial_measurement) -> None:
        """Start every estimate at the measured output and rate, TDs at the measurement.

        Z3 starts at 0, except on Z when ``Preset.hover_initial_estimate``: there it starts at
        its hover value (gravity is the one disturbance known in advance), ``-B0 * fed`` with
        ``fed`` the input the ESO is fed at hover (``G / B0`` for the law-gain closure, so
        Z3 = -G; ``G`` for the input-gain closure, so Z3 = -B0 G).
        """
        x = np.asarray(initial_measurement, dtype=float).reshape(-1)
        if x.size != 12 or not np.all(np.isfinite(x)):
            raise ValueError(f"initial measurement must be 12 finite numbers, got {initial_measurement!r}")
        for i, channel in enumerate(self.channels):
            z3 = 0.0
            if i == _Z and self.preset.hover_initial_estimate:
                g = self.preset.plant.G
                z3 = -channel.b * (g / channel.b if channel.law_gain_closure else g)
            channel.observer.reset(x[i], x[i + 6], z3)
            if channel.td is not None:
                channel.td.reset(x[i], x[i + 6])
        for channel in self.channels:
            if channel.fixed_time_law:
                channel.feedback.last_u = 0.0
        if self.attitude_td is not None:
            self.attitude_td[0].reset(x[_THETA], x[_THETA + 6])
            self.attitude_td[1].reset(x[_PHI], x[_PHI + 6])

    # -- the per-sample path --------------------------------------------------------------------
    def step(self, x, ref):
        """Fast path of :meth:`update` on plain sequences.

        ``x``: 12 floats; ``ref``: 4 rows (value, rate, acceleration) for X, Y, Z, psi.
        Returns ``(u, theta_d, phi_d, eso, fed)``: 7-list, floats, 18-list (Z1, Z2, Z3 per
        channel), 6-list.
        """
        dt = self.dt
        ch = self.channels
        ox, oy, oz, ot, op, os_ = self._observers
        eso = [ox.z1, ox.z2, ox.z3, oy.z1, oy.z2, oy.z3, oz.z1, oz.z2, oz.z3,
               ot.z1, ot.z2, ot.z3, op.z1, op.z2, op.z3, os_.z1, os_.z2, os_.z3]
        ux, fx = ch[_X].law(*ref[0], dt)
        uy, fy = ch[_Y].law(*ref[1], dt)
        uz, fz = ch[_Z].law(*ref[2], dt)

        psi = x[_PSI]
        # Positional: keyword arguments would add per-sample cost to this call.
        theta_d, phi_d, u1 = attitude_inverse(ux, uy, uz, psi, self.mass, None, self._min_uz, self._tan_max_tilt)

        if self.attitude_td is not None:
            ut, ft = ch[_THETA].law(*self.attitude_td[0].update(theta_d, dt), dt)
            up, fp = ch[_PHI].law(*self.attitude_td[1].update(phi_d, dt), dt)
        else:
            ut, ft = ch[_THETA].law(theta_d, 0.0, 0.0, dt)
            up, fp = ch[_PHI].law(phi_d, 0.0, 0.0, dt)
        us, fs = ch[_PSI].law(*ref[3], dt)

        if self._realised:
            # The position ESOs see the acceleration the thrust produces at the measured attitude.
            ax, ay, az = thrust_vector(u1, x[_THETA], x[_PHI], psi, self.mass)
            fx, fy, fz = (ax / ch[_X].b if ch[_X].law_gain_closure else ax,
                          ay / ch[_Y].b if ch[_Y].law_gain_closure else ay,
                          az / ch[_Z].b if ch[_Z].law_gain_closure else az)
        ox.update(x[_X], fx, dt)
        oy.update(x[_Y], fy, dt)
        oz.update(x[_Z], fz, dt)
        ot.update(x[_THETA], ft, dt)
        op.update(x[_PHI], fp, dt)
        os_.update(x[_PSI], fs, dt)
        return [u1, ux, uy, uz, ut, up, us], theta_d, phi_d, eso, [fx, fy, fz, ft, fp, fs]

    def update(self, t: float, measured_state, reference) -> ControllerOutput:
        """One controller sample at time ``t``.

        Parameters
        ----------
        t : float
            Sample time instant (the laws are time-invariant; kept for the FMU interface).
        measured_state : array_like (12,)
            Measured plant state.
        reference : array_like (4, 3)
            Rows X, Y, Z, psi; columns value, first, second derivative.
        """
        x = np.asarray(measured_state, dtype=float).reshape(-1)
        ref = np.asarray(reference, dtype=float)
        if x.size != 12 or ref.shape != (4, 3):
            raise ValueError(f"update needs a (12,) state and a (4, 3) reference, got {x.shape} and {ref.shape}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(ref))):
            raise ValueError(f"update at t={t}: non-finite measurement or reference")
        u, theta_d, phi_d, eso, fed = self.step(x.tolist(), ref.tolist())
        r = ref[:, 0]
        return ControllerOutput(
            u=np.array(u), theta_d=theta_d, phi_d=phi_d, eso=np.array(eso).reshape(6, 3),
            eso_input=np.array(fed), reference=np.array([r[0], r[1], r[2], theta_d, phi_d, r[3]]),
        )

    # -- state save/restore -----------------------------------------------------------------------
    #: Layout of the flat state: 6 x (Z1, Z2, Z3), 6 x law TD (v1, v2, v2'), 2 x attitude TD,
    #: 6 x the fixed-time feedback's previous output (the implicit solver's starting guess).
    STATE_SIZE = 18 + 18 + 6 + 6

    def get_state(self) -> np.ndarray:
        """Every discrete state of the controller as a flat float array (:attr:`STATE_SIZE`)."""
        out = []
        for c in self.channels:
            out += c.observer.get_state().tolist()
        for c in self.channels:
            out += c.td.get_state() if c.td is not None else [0.0, 0.0, 0.0]
        for k in range(2):
            out += self.attitude_td[k].get_state() if self.attitude_td is not None else [0.0, 0.0, 0.0]
        out += [c.feedback.last_u if c.fixed_time_law else 0.0 for c in self.channels]
        return np.array(out, dtype=float)

    def set_state(self, state) -> None:
        """Restore a state from :meth:`get_state` (same controller kind and preset)."""
        s = np.asarray(state, dtype=float).reshape(-1)
        if s.size != self.STATE_SIZE:
            raise ValueError(f"controller state must have {self.STATE_SIZE} elements, got {s.size}")
        values = s.tolist()
        for i, c in enumerate(self.channels):
            c.observer.set_state(values[3 * i: 3 * i + 3])
            if c.td is not None:
                c.td.set_state(values[18 + 3 * i: 18 + 3 * i + 3])
        if self.attitude_td is not None:
            self.attitude_td[0].set_state(values[36:39])
            self.attitude_td[1].set_state(values[39:42])
        for i, c in enumerate(self.channels):
            if c.fixed_time_law:
                c.feedback.last_u = values[42 + i]


def make_controller(name: str, preset_or_config) -> Controller:
    """Build controller ``name`` (``adrc``, ``cc1``, ``cc2``) for a :class:`Preset` or a preset name."""
    preset = get_preset(preset_or_config) if isinstance(preset_or_config, str) else preset_or_config
    if not isinstance(preset, Preset):
        raise ValueError(f"make_controller needs a Preset or a preset name, got {type(preset_or_config).__name__}")
    return Controller(name, preset)
