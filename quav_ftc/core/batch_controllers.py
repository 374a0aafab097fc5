"""The cascade controllers of :mod:`quav_ftc.core.controllers` over a run axis: one sample of
``adrc``, ``cc1`` or ``cc2`` for many runs at once (:meth:`BatchController.step`).

Built from the scalar controllers of the runs (:meth:`BatchController.from_controllers`), whose
gains, bounds and closure it reads, so that a preset is turned into a controller in one place. All
runs of a batch share the controller kind and the preset's structural choices (closure,
discretisation, attitude reference, ESO input, rate reference, sub-steps: :func:`structure`); the
numbers (gains, B0, bounds, mass) may differ per run. Arrays are channel-major, ``(channels, runs)``.

The discrete state is held as arrays and maps one to one onto the scalar layout
(:meth:`get_state` / :meth:`set_state`, ``Controller.STATE_SIZE`` rows), so a run can be handed to
the scalar controller for one sample (how the batched simulator reproduces the scalar one's failure
reports) and a batch can fork (:meth:`take`).
"""

from __future__ import annotations

import numpy as np

from quav_ftc.core.batch_laws import BatchFixedTimeFeedback, tracking_differentiator_update
from quav_ftc.core.batch_observers import BatchESO
from quav_ftc.core.controllers import Controller
from quav_ftc.core.laws import adrc_law

_POSITION, _ATTITUDE = slice(0, 3), slice(3, 6)


def structure(controller: Controller) -> tuple:
    """What must be equal for two runs to share a batch: the kind and the preset's structural choices."""
    p = controller.preset
    return (controller.kind, p.closure, p.feedback_discretisation, p.attitude_reference, p.position_eso_input,
            p.adrc_rate_reference, p.eso_substeps, p.sample_time, controller.attitude_td is not None)


def _column(controllers, value) -> np.ndarray:
    """(runs,) of ``value(controller)``."""
    return np.array([value(c) for c in controllers], dtype=float)


def _per_channel(controllers, value, channels=range(6)) -> np.ndarray:
    """(channels, runs) of ``value(channel)`` over each controller's channels."""
    return np.array([[value(c.channels[i]) for c in controllers] for i in channels], dtype=float)


def _clip(u, limit):
    # The scalar bound: -lim if u < -lim else (lim if u > lim else u); a NaN passes through.
    return np.where(u < -limit, -limit, np.where(u > limit, limit, u))


class BatchController:
    """Many controllers of one kind and structure, advanced one sample at a time on arrays."""

    def __init__(self, controllers: list[Controller]):
        kinds = {structure(c) for c in controllers}
        if len(kinds) != 1:
            raise ValueError("a batch needs controllers of one kind and one preset structure")
        first = controllers[0]
        self.kind = first.kind
        self.dt = first.dt
        self.runs = len(controllers)
        self.fixed_time_law = self.kind == "cc2"
        self.law_gain_closure = first.channels[0].law_gain_closure
        self.realised = first._realised
        self.attitude_td = first.attitude_td is not None
        self.eso = BatchESO.from_observers([[c.channels[i].observer for c in controllers] for i in range(6)])
        self.b = _per_channel(controllers, lambda ch: ch.b)
        self.limit = _per_channel(controllers, lambda ch: ch.limit)
        self.mass = _column(controllers, lambda c: c.mass)
        self.min_uz = _column(controllers, lambda c: c._min_uz)
        self.tan_max_tilt = _column(controllers, lambda c: c._tan_max_tilt)
        if self.fixed_time_law:
            implicit = first.channels[0].feedback._implicit
            self.feedback = [BatchFixedTimeFeedback([[c.channels[i].feedback._terms for c in controllers]
                                                     for i in group], implicit)
                             for group in (range(3), range(3, 6))]
        else:
            self.K1 = _per_channel(controllers, lambda ch: ch.K1)
            self.K2 = _per_channel(controllers, lambda ch: ch.K2)
            self.divisor = _per_channel(controllers, lambda ch: ch.adrc_divisor)
            self.td_R = _per_channel(controllers, lambda ch: ch.td.R)
            self.td_h0 = _per_channel(controllers, lambda ch: ch.td.h0)
            self.use_rate_reference = first.channels[0].use_rate_reference
        if self.attitude_td:
            self.att_R = np.array([[c.attitude_td[k].R for c in controllers] for k in range(2)])
            self.att_h0 = np.array([[c.attitude_td[k].h0 for c in controllers] for k in range(2)])
        self.set_state(np.array([c.get_state() for c in controllers]).T)
        #: (runs,) bool: the runs still simulated (the implicit law's scalar fallback skips the others).
        self.active = np.ones(self.runs, dtype=bool)

    # -- state ------------------------------------------------------------------------------------
    def get_state(self) -> np.ndarray:
        """(``Controller.STATE_SIZE``, runs): each column is the scalar :meth:`Controller.get_state`."""
        out = np.zeros((Controller.STATE_SIZE, self.runs))
        out[0:18:3], out[1:18:3], out[2:18:3] = self.z1, self.z2, self.z3
        if not self.fixed_time_law:
            out[18:36:3], out[19:36:3], out[20:36:3] = self.td_v1, self.td_v2, self.td_a
        if self.attitude_td:
            out[36:42:3], out[37:42:3], out[38:42:3] = self.att_v1, self.att_v2, self.att_a
        if self.fixed_time_law:
            out[42:48] = self.last_u
        return out

    def set_state(self, state) -> None:
        """Restore from (``Controller.STATE_SIZE``, runs) columns of the scalar layout."""
        s = np.asarray(state, dtype=float)
        self.z1, self.z2, self.z3 = s[0:18:3].copy(), s[1:18:3].copy(), s[2:18:3].copy()
        if not self.fixed_time_law:
            self.td_v1, self.td_v2, self.td_a = s[18:36:3].copy(), s[19:36:3].copy(), s[20:36:3].copy()
        if self.attitude_td:
            self.att_v1, self.att_v2, self.att_a = s[36:42:3].copy(), s[37:42:3].copy(), s[38:42:3].copy()
        if self.fixed_time_law:
            self.last_u = s[42:48].copy()

    def set_run_state(self, j: int, state) -> None:
        """Overwrite run ``j``'s state with one scalar state vector."""
        full = self.get_state()
        full[:, j] = state
        self.set_state(full)

    def take(self, index) -> None:
        """Keep the runs ``index``, in that order (repeats allowed: a fork copies a run's state)."""
        index = np.asarray(index, dtype=int)
        state = self.get_state()[:, index]
        self.runs = index.size
        self.eso.take(index)
        for name in ("b", "limit", "K1", "K2", "divisor", "td_R", "td_h0", "att_R", "att_h0"):
            if hasattr(self, name):
                setattr(self, name, getattr(self, name)[:, index].copy())
        for name in ("mass", "min_uz", "tan_max_tilt"):
            setattr(self, name, getattr(self, name)[index])
        if self.fixed_time_law:
            for law in self.feedback:
                law.take(index)
        self.active = self.active[index]
        self.set_state(state)

    # -- one sample -------------------------------------------------------------------------------
    def _laws(self, group, r, r1, r2):
        """``(u, fed)`` of the channels ``group`` (0: X, Y, Z; 1: theta, phi, psi) for references (3, runs)."""
        rows = _POSITION if group == 0 else _ATTITUDE
        z1, z2, z3 = self.z1[rows], self.z2[rows], self.z3[rows]
        b, lim = self.b[rows], self.limit[rows]
        if self.fixed_time_law:
            u0 = self.feedback[group].control(z1 - r, z2 - r1, self.dt, self.last_u[rows], self.active)
            self._new_last_u[rows] = u0
            if self.law_gain_closure:
                u = _clip(u0 + r2 - z3, lim)
                return u, u / b
            u = _clip((u0 + r2 - z3) / b, lim)
            return u, u
        v1, v2, a = tracking_differentiator_update(self.td_v1[rows], self.td_v2[rows], r, self.td_R[rows],
                                                   self.td_h0[rows], self.dt)
        self._new_td[0][rows], self._new_td[1][rows], self._new_td[2][rows] = v1, v2, a
        if not self.use_rate_reference:
            v2 = np.zeros_like(v2)
        u = _clip(adrc_law(v1, v2, z1, z2, z3, self.K1[rows], self.K2[rows], self.divisor[rows]), lim)
        return u, (u / b if self.law_gain_closure else u)

    def _attitude_inverse(self, ux, uy, uz, psi):
        """:func:`quav_ftc.core.aisc.attitude_inverse` elementwise (the controllers' call: theta_d in eq. 4)."""
        uz = np.where(uz > self.min_uz, uz, self.min_uz)
        lim = self.tan_max_tilt
        cs, ss = np.cos(psi), np.sin(psi)
        theta_d = np.arctan(_clip((ux * cs + uy * ss) / uz, lim))
        phi_d = np.arctan(_clip(np.cos(theta_d) * (ux * ss - uy * cs) / uz, lim))
        u1 = self.mass * uz / (np.cos(phi_d) * np.cos(theta_d))
        return theta_d, phi_d, u1, uz

    def step(self, x, ref):
        """One sample for every run: :meth:`Controller.step` on arrays.

        Parameters
        ----------
        x : numpy.ndarray (12, runs)
            Measured states.
        ref : numpy.ndarray (4, 3, runs)
            Rows X, Y, Z, psi; columns value, rate, acceleration.

        Returns
        -------
        u (7, runs), theta_d (runs,), phi_d (runs,), eso (6, 3, runs), fed (6, runs), vertical (runs,)
            As the scalar step; ``eso`` holds the estimates the laws used; ``vertical`` is the
            floored U_Z of the AISC (not > 0 where the scalar AISC raises). The state advances;
            the previous state stays readable through :attr:`previous_state` until the next step.
        """
        with np.errstate(all="ignore"):  # the masks discard the branches not taken (batch_laws)
            return self._step(x, ref)

    def _step(self, x, ref):
        dt = self.dt
        self.previous_state = (self.z1, self.z2, self.z3, getattr(self, "td_v1", None), getattr(self, "td_v2", None),
                               getattr(self, "td_a", None), getattr(self, "att_v1", None),
                               getattr(self, "att_v2", None), getattr(self, "att_a", None),
                               getattr(self, "last_u", None))
        eso = np.stack((self.z1, self.z2, self.z3), axis=1)
        if self.fixed_time_law:
            self._new_last_u = np.empty_like(self.last_u)
        else:
            self._new_td = (np.empty_like(self.td_v1), np.empty_like(self.td_v2), np.empty_like(self.td_a))
        u_pos, fed_pos = self._laws(0, ref[:3, 0], ref[:3, 1], ref[:3, 2])
        psi = x[5]
        theta_d, phi_d, u1, vertical = self._attitude_inverse(u_pos[0], u_pos[1], u_pos[2], psi)

        r, r1, r2 = np.empty((3, 3, self.runs))
        r[2], r1[2], r2[2] = ref[3, 0], ref[3, 1], ref[3, 2]
        if self.attitude_td:
            att = np.stack((theta_d, phi_d))
            v1, v2, a = tracking_differentiator_update(self.att_v1, self.att_v2, att, self.att_R, self.att_h0, dt)
            self.att_v1, self.att_v2, self.att_a = v1, v2, a
            r[:2], r1[:2], r2[:2] = v1, v2, a
        else:
            r[0], r[1] = theta_d, phi_d
            r1[:2] = r2[:2] = 0.0
        u_att, fed_att = self._laws(1, r, r1, r2)
        fed = np.concatenate((fed_pos, fed_att))
        if self.realised:
            a = u1 / self.mass
            cp, sp = np.cos(x[4]), np.sin(x[4])
            ct, st = np.cos(x[3]), np.sin(x[3])
            cs, ss = np.cos(psi), np.sin(psi)
            realised = np.stack(((cp * st * cs + sp * ss) * a, (cp * st * ss - sp * cs) * a, cp * ct * a))
            fed[:3] = realised / self.b[:3] if self.law_gain_closure else realised
        if self.fixed_time_law:
            self.last_u = self._new_last_u
        else:
            self.td_v1, self.td_v2, self.td_a = self._new_td
        self.z1, self.z2, self.z3 = self.eso.update(self.z1, self.z2, self.z3, x[:6], fed, dt)
        u = np.concatenate((u1[None], u_pos, u_att))
        return u, theta_d, phi_d, eso, fed, vertical

    def previous_run_state(self, j: int) -> np.ndarray:
        """Run ``j``'s state before the last :meth:`step`, in the scalar layout."""
        z1, z2, z3, v1, v2, a, av1, av2, aa, last_u = self.previous_state
        out = np.zeros(Controller.STATE_SIZE)
        out[0:18:3], out[1:18:3], out[2:18:3] = z1[:, j], z2[:, j], z3[:, j]
        if v1 is not None:
            out[18:36:3], out[19:36:3], out[20:36:3] = v1[:, j], v2[:, j], a[:, j]
        if av1 is not None:
            out[36:42:3], out[37:42:3], out[38:42:3] = av1[:, j], av2[:, j], aa[:, j]
        if last_u is not None:
            out[42:48] = last_u[:, j]
        return out

    def finite(self) -> np.ndarray:
        """(runs,) bool: every state of the run is finite (a cheap sum: inf - inf and NaN both show)."""
        total = self.z1.sum(0) + self.z2.sum(0) + self.z3.sum(0)
        if self.fixed_time_law:
            total += self.last_u.sum(0)
        else:
            total += self.td_v1.sum(0) + self.td_v2.sum(0) + self.td_a.sum(0)
        if self.attitude_td:
            total += self.att_v1.sum(0) + self.att_v2.sum(0) + self.att_a.sum(0)
        return np.isfinite(total)
