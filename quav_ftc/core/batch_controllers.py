"""The cascade controllers of :mod:`quav_ftc.core.controllers` over a run axis: one sample of ``adrc``,
``cc1`` or ``cc2`` for many runs at once, as one compiled kernel (:func:`controller_sample`).

Built from the scalar controllers of the runs (:class:`BatchController`), whose gains, bounds and closure
it reads, so that a preset is turned into a controller in one place. All runs of a batch share the
controller kind and the preset's structural choices (closure, discretisation, attitude reference, ESO
input, rate reference, sub-steps: :func:`structure`); the numbers (gains, B0, bounds, mass) may differ per
run. Arrays are channel-major, ``(channels, runs)``.

The discrete state is one ``(Controller.STATE_SIZE, runs)`` array whose columns are the scalar
:meth:`Controller.get_state` layout, so a run can be handed to the scalar controller for one sample (how
the batched simulator reproduces the scalar one's failure reports) and a batch can fork (:meth:`take`).
The kernel is :meth:`Controller.step` per run statement by statement (laws :mod:`.batch_laws`, observers
:mod:`.batch_observers`), bit for bit (:mod:`quav_ftc.core.jit`).
"""

from __future__ import annotations

import math

import numpy as np

from quav_ftc.core.batch_laws import explicit_feedback, implicit_feedback, tracking_differentiator_update
from quav_ftc.core.batch_observers import fixed_time_update, linear_update, observer_gains
from quav_ftc.core.controllers import Controller
from quav_ftc.core.jit import kernel

#: Flag of a run whose state left the divergence limits before the controller ran (:func:`controller_sample`).
DIVERGED = 1
#: Flag of a run whose controller sample is not finite (or whose floored U_Z is not positive).
SUSPECT = 2

# Indices of the structural switches in BatchController.switches.
_FIXED_TIME_LAW, _LAW_GAIN, _REALISED, _ATTITUDE_TD, _IMPLICIT, _FIXED_TIME_ESO, _ESO_SUBSTEPS, _RATE_REF = range(8)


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


class BatchController:
    """Many controllers of one kind and structure: their gains and their state ``(STATE_SIZE, runs)``."""

    #: Per-run arrays (last axis: runs) that :meth:`take` gathers.
    _PER_RUN = ("eso_gains", "b", "limit", "mass", "min_uz", "tan_max_tilt", "terms", "K1", "K2", "divisor",
                "td_R", "td_h0", "att_R", "att_h0")

    def __init__(self, controllers: list[Controller]):
        kinds = {structure(c) for c in controllers}
        if len(kinds) != 1:
            raise ValueError("a batch needs controllers of one kind and one preset structure")
        first = controllers[0]
        self.kind = first.kind
        self.dt = first.dt
        fixed_time_law = self.kind == "cc2"
        fixed_time_eso, substeps, gains = observer_gains([[c.channels[i].observer for c in controllers]
                                                          for i in range(6)])
        channel = first.channels[0]
        self.switches = np.array([fixed_time_law, channel.law_gain_closure, first._realised,
                                  first.attitude_td is not None,
                                  fixed_time_law and channel.feedback._implicit, fixed_time_eso, substeps,
                                  not fixed_time_law and channel.use_rate_reference], dtype=np.int64)
        self.eso_gains = np.ascontiguousarray(gains)
        self.b = _per_channel(controllers, lambda ch: ch.b)
        self.limit = _per_channel(controllers, lambda ch: ch.limit)
        self.mass = _column(controllers, lambda c: c.mass)
        self.min_uz = _column(controllers, lambda c: c._min_uz)
        self.tan_max_tilt = _column(controllers, lambda c: c._tan_max_tilt)
        runs = len(controllers)
        # The arrays a kind does not use stay zero-sized in their channel axis: the kernel takes one signature.
        if fixed_time_law:
            self.terms = np.array([[c.channels[i].feedback._terms for c in controllers] for i in range(6)])
            self.K1 = self.K2 = self.divisor = self.td_R = self.td_h0 = np.zeros((6, runs))
        else:
            self.terms = np.zeros((6, runs, 13))
            self.K1 = _per_channel(controllers, lambda ch: ch.K1)
            self.K2 = _per_channel(controllers, lambda ch: ch.K2)
            self.divisor = _per_channel(controllers, lambda ch: ch.adrc_divisor)
            self.td_R = _per_channel(controllers, lambda ch: ch.td.R)
            self.td_h0 = _per_channel(controllers, lambda ch: ch.td.h0)
        if first.attitude_td is not None:
            self.att_R = np.array([[c.attitude_td[k].R for c in controllers] for k in range(2)])
            self.att_h0 = np.array([[c.attitude_td[k].h0 for c in controllers] for k in range(2)])
        else:
            self.att_R = self.att_h0 = np.zeros((2, runs))
        self.state = np.ascontiguousarray(np.array([c.get_state() for c in controllers]).T)
        #: The state before the last :meth:`sample` (what a run's scalar replay starts from).
        self.previous = self.state.copy()

    @property
    def runs(self) -> int:
        return self.state.shape[1]

    def set_run_state(self, j: int, state) -> None:
        """Overwrite run ``j``'s state with one scalar state vector."""
        self.state[:, j] = state

    def take(self, index) -> None:
        """Keep the runs ``index``, in that order (repeats allowed: a fork copies a run's state)."""
        index = np.asarray(index, dtype=int)
        for name in self._PER_RUN:
            array = getattr(self, name)
            setattr(self, name, np.ascontiguousarray(array[:, index] if array.ndim > 1 else array[index]))
        self.state = np.ascontiguousarray(self.state[:, index])
        self.previous = self.state.copy()

    def sample(self, x, measured, ref, alive, limits, record, k, fed, flag) -> int:
        """One sample of every live run (:func:`controller_sample`); returns the number of runs flagged."""
        return controller_sample(x, measured, ref, alive, limits, self.switches, self.dt, self.state, self.previous,
                                 self.eso_gains, self.b, self.limit, self.mass, self.min_uz, self.tan_max_tilt,
                                 self.terms, self.K1, self.K2, self.divisor, self.td_R, self.td_h0, self.att_R,
                                 self.att_h0, record, k, fed, flag)


@kernel(inline=True)
def _clip(u, lim):
    return -lim if u < -lim else (lim if u > lim else u)


@kernel(inline=True)
def _law(c, r, r1, r2, j, sw, dt, S, P, b, limit, terms, K1, K2, divisor, td_R, td_h0):
    """``(u, fed)`` of channel ``c`` of run ``j`` (:meth:`quav_ftc.core.controllers._Channel.law`), from the state
    before the sample ``P`` into the new state ``S``."""
    z1, z2, z3 = P[3 * c, j], P[3 * c + 1, j], P[3 * c + 2, j]
    lim, bc = limit[c, j], b[c, j]
    if sw[_FIXED_TIME_LAW]:
        if sw[_IMPLICIT]:
            u0 = implicit_feedback(z1 - r, z2 - r1, dt, terms[c, j], P[42 + c, j])
        else:
            u0 = explicit_feedback(z1 - r, z2 - r1, terms[c, j])
        S[42 + c, j] = u0
        if sw[_LAW_GAIN]:
            u = _clip(u0 + r2 - z3, lim)
            return u, u / bc
        u = _clip((u0 + r2 - z3) / bc, lim)
        return u, u
    v1, v2, a = tracking_differentiator_update(P[18 + 3 * c, j], P[19 + 3 * c, j], r, td_R[c, j], td_h0[c, j], dt)
    S[18 + 3 * c, j], S[19 + 3 * c, j], S[20 + 3 * c, j] = v1, v2, a
    if not sw[_RATE_REF]:
        v2 = 0.0
    # quav_ftc.core.laws.adrc_law with feedforward 0.0 (its "+ feedforward" fixes the sign of a zero)
    u = _clip((K1[c, j] * (v1 - z1) + K2[c, j] * (v2 - z2) + 0.0 - z3) / divisor[c, j], lim)
    return u, (u / bc if sw[_LAW_GAIN] else u)


@kernel(inline=True)
def _outside(x, j, limits) -> bool:
    """Run ``j``'s state ``x`` is not finite or beyond :data:`~quav_ftc.core.simulator.DIVERGENCE_LIMITS`
    (what :func:`~quav_ftc.core.simulator._divergence_reason` gives a reason for)."""
    for i in range(12):
        if not math.isfinite(x[i, j]) or abs(x[i, j]) > limits[(i % 6) // 3 + 2 * (i // 6)]:
            return True
    return False


@kernel
def controller_sample(x, measured, ref, alive, limits, sw, dt, S, P, eso_gains, b, limit, mass, min_uz,
                      tan_max_tilt, terms, K1, K2, divisor, td_R, td_h0, att_R, att_h0, record, k, fed, flag):
    """One controller sample (:meth:`Controller.step`) for every live run, recorded.

    Parameters
    ----------
    x, measured : (12, runs)
        The true states (checked against ``limits``, recorded) and what the controllers measure.
    ref : (runs, 12) or (1, 12)
        References: X, Y, Z, psi, each value, rate, acceleration (one row: shared by every run).
    alive : (runs,) bool
        The runs still simulated; the others are skipped.
    limits : (4,)
        ``DIVERGENCE_LIMITS``: a run beyond them gets ``flag = DIVERGED`` and no controller sample.
    S, P : (STATE_SIZE, runs)
        The state, advanced in place; ``P`` receives the state before the sample.
    record, k : (runs, samples, 45), int
        Written per run, at sample ``k``: state 0:12, u 12:19, theta_d, phi_d 19:21, the estimates the laws used 21:39.
    fed : (6, runs)
        Written: what each ESO was fed.
    flag : (runs,) int
        ``SUSPECT`` where the sample is not finite or the AISC's floored U_Z is not > 0 (the scalar
        controller raises or returns a non-finite output there, or decides otherwise).

    Returns the number of runs flagged.
    """
    flagged = 0
    shared = ref.shape[0] == 1
    u = np.empty(7)
    for j in range(x.shape[1]):
        if not alive[j]:
            continue
        if _outside(x, j, limits):
            flag[j] = DIVERGED
            flagged += 1
            continue
        for i in range(S.shape[0]):
            P[i, j] = S[i, j]
        rj = 0 if shared else j
        for i in range(12):
            record[j, k, i] = x[i, j]
        for i in range(18):
            record[j, k, 21 + i] = P[i, j]
        ux, fx = _law(0, ref[rj, 0], ref[rj, 1], ref[rj, 2], j, sw, dt, S, P, b, limit, terms, K1, K2, divisor,
                      td_R, td_h0)
        uy, fy = _law(1, ref[rj, 3], ref[rj, 4], ref[rj, 5], j, sw, dt, S, P, b, limit, terms, K1, K2, divisor,
                      td_R, td_h0)
        uz, fz = _law(2, ref[rj, 6], ref[rj, 7], ref[rj, 8], j, sw, dt, S, P, b, limit, terms, K1, K2, divisor,
                      td_R, td_h0)
        psi = measured[5, j]
        # quav_ftc.core.aisc.attitude_inverse (theta_for_roll=None)
        vertical = uz if uz > min_uz[j] else min_uz[j]
        lim = tan_max_tilt[j]
        cs, ss = math.cos(psi), math.sin(psi)
        theta_d = math.atan(_clip((ux * cs + uy * ss) / vertical, lim))
        phi_d = math.atan(_clip(math.cos(theta_d) * (ux * ss - uy * cs) / vertical, lim))
        u1 = mass[j] * vertical / (math.cos(phi_d) * math.cos(theta_d))
        if sw[_ATTITUDE_TD]:
            tv1, tv2, ta = tracking_differentiator_update(P[36, j], P[37, j], theta_d, att_R[0, j], att_h0[0, j], dt)
            pv1, pv2, pa = tracking_differentiator_update(P[39, j], P[40, j], phi_d, att_R[1, j], att_h0[1, j], dt)
            S[36, j], S[37, j], S[38, j], S[39, j], S[40, j], S[41, j] = tv1, tv2, ta, pv1, pv2, pa
            ut, ft = _law(3, tv1, tv2, ta, j, sw, dt, S, P, b, limit, terms, K1, K2, divisor, td_R, td_h0)
            up, fp = _law(4, pv1, pv2, pa, j, sw, dt, S, P, b, limit, terms, K1, K2, divisor, td_R, td_h0)
        else:
            ut, ft = _law(3, theta_d, 0.0, 0.0, j, sw, dt, S, P, b, limit, terms, K1, K2, divisor, td_R, td_h0)
            up, fp = _law(4, phi_d, 0.0, 0.0, j, sw, dt, S, P, b, limit, terms, K1, K2, divisor, td_R, td_h0)
        us, fs = _law(5, ref[rj, 9], ref[rj, 10], ref[rj, 11], j, sw, dt, S, P, b, limit, terms, K1, K2, divisor,
                      td_R, td_h0)
        if sw[_REALISED]:
            # quav_ftc.core.aisc.thrust_vector at the measured attitude
            a = u1 / mass[j]
            cp, sp = math.cos(measured[4, j]), math.sin(measured[4, j])
            ct, st = math.cos(measured[3, j]), math.sin(measured[3, j])
            ax, ay, az = (cp * st * cs + sp * ss) * a, (cp * st * ss - sp * cs) * a, cp * ct * a
            if sw[_LAW_GAIN]:
                fx, fy, fz = ax / b[0, j], ay / b[1, j], az / b[2, j]
            else:
                fx, fy, fz = ax, ay, az
        fed[0, j], fed[1, j], fed[2, j], fed[3, j], fed[4, j], fed[5, j] = fx, fy, fz, ft, fp, fs
        for c in range(6):
            z1, z2, z3, y, g = P[3 * c, j], P[3 * c + 1, j], P[3 * c + 2, j], measured[c, j], eso_gains[c, j]
            if sw[_FIXED_TIME_ESO]:
                z1, z2, z3 = fixed_time_update(z1, z2, z3, y, fed[c, j], dt, sw[_ESO_SUBSTEPS], g)
            else:
                z1, z2, z3 = linear_update(z1, z2, z3, y, fed[c, j], dt, sw[_ESO_SUBSTEPS], g)
            S[3 * c, j], S[3 * c + 1, j], S[3 * c + 2, j] = z1, z2, z3
        u[0], u[1], u[2], u[3], u[4], u[5], u[6] = u1, ux, uy, uz, ut, up, us
        # the scalar simulator's test: math.isfinite(sum(u) + sum(eso))
        total_u, total_eso = 0.0, 0.0
        for i in range(7):
            record[j, k, 12 + i] = u[i]
            total_u += u[i]
        record[j, k, 19], record[j, k, 20] = theta_d, phi_d
        for i in range(18):
            total_eso += record[j, k, 21 + i]
        finite = math.isfinite(total_u + total_eso)
        for i in range(S.shape[0]):
            finite = finite and math.isfinite(S[i, j])
        if not (finite and vertical > 0.0):
            flag[j] = SUSPECT
            flagged += 1
    return flagged
