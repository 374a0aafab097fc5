"""The rotor-level plant of :mod:`quav_ftc.core.rotors` over a run axis, as compiled per-element kernels:
allocation (both saturation policies), rotor faults, the exact motor lag and the RK4 step of
:meth:`RotorPlant.advance_fast_with_accelerations` for many runs at once, states as (12, runs) arrays
and motor states as a (4, runs) array.

A separate implementation by necessity: the scalar plant is float Python on lists and tuples (``sum``
over generator terms, ``min``/``max`` of lists, ``math.cos``), which a compiled loop over many runs
cannot call. Each function here is its scalar namesake statement by statement, in the same arithmetic
order and with the same branches: ``sum`` as the running interpreter's (left to right up to Python
3.11, Neumaier-compensated from 3.12 on; the integer start included), ``min``/``max`` with Python's
comparisons (the first of equal items is kept, so signed zeros and NaN come out as the scalar's), the
RK4 stages of :func:`quav_ftc.core.rotors._stage`. With :func:`quav_ftc.core.jit.kernel` (libm's
``cos``, ``sin``, ``exp``, no fastmath) an element therefore equals the scalar value bit for bit
(tests/core/test_batch_rotors.py). The coefficients are read from the scalar plants
(:meth:`BatchRotorPlant.from_plants`), which form them.

Where the scalar raises: the only exception of the scalar per-sample path is ``math.cos``/``math.sin``
of an infinite angle (``ValueError``) in one of the RK4 stages' accelerations (its divisions are all by
numbers it has checked non-zero). The kernels test for it and then give that run NaN in every one of its
outputs (all 12 ``x_next`` and all 6 accelerations of :meth:`BatchRotorPlant.advance`, all 6 of
:meth:`BatchRotorPlant.accelerations_now`) and leave its motor state as it was, as the scalar does when it
raises; the other runs are untouched. The caller then replays that run's sample with the scalar plant
(its motor state from :meth:`BatchRotorPlant.get_run_state`), whose exception is the run's reported
failure. A run whose outputs are non-finite without an all-NaN pattern is simply the scalar's arithmetic
(inf and NaN propagated, no exception), bit for bit, motor state advanced.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from quav_ftc.core.jit import kernel
from quav_ftc.core.rotors import RotorPlant

# Column offsets of a run's coefficient row (one row per run, read from its scalar plant).
_INV = 0  # the inverse mixer, 16 values row-major (RotorPlant._inverse)
_MIX = 16  # the mixer, 16 values row-major (RotorPlant._mixer)
_TOP = 32  # T_max (RotorPlant._top)
_TAU = 33  # T_m (RotorPlant._tau)
_CLIP = 34  # 1.0 for the ``clip`` policy, 0.0 for ``attitude_priority`` (RotorPlant._clip)
_J = 35  # J1, J2, J3 (RotorPlant._inertia)
_JI = 38  # 1/J1, 1/J2, 1/J3 (RotorPlant._inv_inertia)
_INV_M = 41  # 1/M (RotorPlant._inv_m)
_G = 42  # G (RotorPlant._g)
_KV = 43  # the rigid body's 6 drag coefficients (Plant._kv)
_GYRO = 49  # the rigid body's 3 gyroscopic coefficients (Plant._gyro)
_WIDTH = 52

_NAN6 = (math.nan,) * 6
#: Python's ``sum`` of floats is compensated (Neumaier) from 3.12 on, plain left to right before.
_COMPENSATED_SUM = sys.version_info >= (3, 12)


# -- per-element pieces: the scalar methods, one run at a time ---------------------------------------------
@kernel
def _clamp(v, top):
    """``min(max(v, 0.0), top)`` with Python's comparisons (``max`` keeps ``v`` unless ``0.0 > v``)."""
    if 0.0 > v:
        v = 0.0
    if top < v:
        v = top
    return v


@kernel
def _sum4(t0, t1, t2, t3, compensated):
    """Python's ``sum`` of four floats: ``0 + t0`` (the integer start), then left to right; with
    ``compensated`` the Neumaier-compensated float sum of Python >= 3.12 (its ``builtin_sum_impl``)."""
    s = 0.0 + t0
    if not compensated:
        return ((s + t1) + t2) + t3
    c = 0.0
    for x in (t1, t2, t3):
        t = s + x
        if abs(s) >= abs(x):
            c += (s - t) + x
        else:
            c += (x - t) + s
        s = t
    if c != 0.0 and math.isfinite(c):
        s += c
    return s


@kernel
def _dot(coef, j, base, a, b, c, d):
    """``sum(m[i] * w[i] for i in range(4))`` for the matrix row at ``coef[j, base:base + 4]``."""
    return _sum4(coef[j, base] * a, coef[j, base + 1] * b, coef[j, base + 2] * c, coef[j, base + 3] * d,
                 _COMPENSATED_SUM)


@kernel
def _times(coef, j, base, f):
    """``B f`` for the 4x4 matrix at ``coef[j, base:base + 16]`` (:meth:`RotorPlant.wrench`)."""
    return (_dot(coef, j, base, f[0], f[1], f[2], f[3]), _dot(coef, j, base + 4, f[0], f[1], f[2], f[3]),
            _dot(coef, j, base + 8, f[0], f[1], f[2], f[3]), _dot(coef, j, base + 12, f[0], f[1], f[2], f[3]))


@kernel
def _desaturate(f_att, f_collective, f_yaw, top):
    """:func:`quav_ftc.core.rotors._desaturate` on 4-tuples."""
    low, high = f_att[0], f_att[0]
    for i in range(1, 4):
        if f_att[i] < low:
            low = f_att[i]
        if f_att[i] > high:
            high = f_att[i]
    if high - low > top:
        k = top / (high - low)
        low = k * low
        return (_clamp(k * f_att[0] - low, top), _clamp(k * f_att[1] - low, top),
                _clamp(k * f_att[2] - low, top), _clamp(k * f_att[3] - low, top))
    collective = f_collective
    if -low > collective:
        collective = -low
    if top - high < collective:
        collective = top - high
    base = (f_att[0] + collective, f_att[1] + collective, f_att[2] + collective, f_att[3] + collective)
    k = 1.0
    for i in range(4):
        b, y = base[i], f_yaw[i]
        if y > 0.0 and b + y > top:
            z = (top - b) / y
            if z < k:
                k = z
        elif y < 0.0 and b + y < 0.0:
            z = -b / y
            if z < k:
                k = z
    if 0.0 > k:
        k = 0.0
    return (_clamp(base[0] + k * f_yaw[0], top), _clamp(base[1] + k * f_yaw[1], top),
            _clamp(base[2] + k * f_yaw[2], top), _clamp(base[3] + k * f_yaw[3], top))


@kernel
def _allocate(coef, j, u0, u4, u5, u6):
    """:meth:`RotorPlant.allocate` of the inputs U1, U_theta, U_phi, U_psi: the 4 rotor thrust commands."""
    w0, w1, w2, w3 = u0, coef[j, _J] * u5, coef[j, _J + 1] * u4, coef[j, _J + 2] * u6
    top = coef[j, _TOP]
    if coef[j, _CLIP] != 0.0:
        return (_clamp(_dot(coef, j, _INV, w0, w1, w2, w3), top),
                _clamp(_dot(coef, j, _INV + 4, w0, w1, w2, w3), top),
                _clamp(_dot(coef, j, _INV + 8, w0, w1, w2, w3), top),
                _clamp(_dot(coef, j, _INV + 12, w0, w1, w2, w3), top))
    f_att = (coef[j, _INV + 1] * w1 + coef[j, _INV + 2] * w2, coef[j, _INV + 5] * w1 + coef[j, _INV + 6] * w2,
             coef[j, _INV + 9] * w1 + coef[j, _INV + 10] * w2, coef[j, _INV + 13] * w1 + coef[j, _INV + 14] * w2)
    f_yaw = (coef[j, _INV + 3] * w3, coef[j, _INV + 7] * w3, coef[j, _INV + 11] * w3, coef[j, _INV + 15] * w3)
    return _desaturate(f_att, w0 / 4.0, f_yaw, top)


@kernel
def _applied(m, r):
    """:meth:`RotorPlant.applied_thrust` of motor thrusts ``m`` under the 8 rotor inputs ``r``."""
    return (r[4] if r[4] >= 0.0 else r[0] * m[0], r[5] if r[5] >= 0.0 else r[1] * m[1],
            r[6] if r[6] >= 0.0 else r[2] * m[2], r[7] if r[7] >= 0.0 else r[3] * m[3])


@kernel
def _motor_at(coef, j, m0, c, s):
    """:meth:`RotorPlant._motor_at`: the motor thrusts ``s`` after the command ``c`` started from ``m0``."""
    tau = coef[j, _TAU]
    if tau == 0.0:
        return c
    decay = math.exp(-s / tau)
    return (c[0] + (m0[0] - c[0]) * decay, c[1] + (m0[1] - c[1]) * decay,
            c[2] + (m0[2] - c[2]) * decay, c[3] + (m0[3] - c[3]) * decay)


@kernel
def _accelerations(coef, j, p, v, w, F):
    """``(accelerations, raises)``: :meth:`Plant.accelerations_fast` under :meth:`RotorPlant._drive` of the
    wrench ``w`` at positions/angles ``p`` and rates ``v``; ``raises`` where ``math.cos`` would (an infinite angle)."""
    theta, phi, psi = p[3], p[4], p[5]
    if math.isinf(theta) or math.isinf(phi) or math.isinf(psi):
        return _NAN6, True
    dz = F[2] - coef[j, _G]
    dth = w[2] * coef[j, _JI + 1] + F[3]
    dph = w[1] * coef[j, _JI] + F[4]
    dps = w[3] * coef[j, _JI + 2] + F[5]
    a = w[0] * coef[j, _INV_M]
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(phi), math.sin(phi)
    cs, ss = math.cos(psi), math.sin(psi)
    ax = a * (cp * st * cs + sp * ss) + F[0] - coef[j, _KV] * v[0]
    ay = a * (cp * st * ss - sp * cs) + F[1] - coef[j, _KV + 1] * v[1]
    az = a * cp * ct + dz - coef[j, _KV + 2] * v[2]
    at = dth - coef[j, _KV + 3] * v[3] + coef[j, _GYRO] * v[4] * v[5]
    ap = dph - coef[j, _KV + 4] * v[4] + coef[j, _GYRO + 1] * v[3] * v[5]
    as_ = dps - coef[j, _KV + 5] * v[5] + coef[j, _GYRO + 2] * v[3] * v[4]
    return (ax, ay, az, at, ap, as_), False


@kernel
def _axpy(a, h, b):
    """``a + h b`` on 6-tuples (the halves of :func:`quav_ftc.core.rotors._stage`)."""
    return (a[0] + h * b[0], a[1] + h * b[1], a[2] + h * b[2], a[3] + h * b[3], a[4] + h * b[4], a[5] + h * b[5])


@kernel
def _mean(a, b, c, d):
    """``(a + 2 (b + c) + d) / 6`` on 6-tuples, the scalar's RK4 weights in its order."""
    return ((a[0] + 2.0 * (b[0] + c[0]) + d[0]) / 6.0, (a[1] + 2.0 * (b[1] + c[1]) + d[1]) / 6.0,
            (a[2] + 2.0 * (b[2] + c[2]) + d[2]) / 6.0, (a[3] + 2.0 * (b[3] + c[3]) + d[3]) / 6.0,
            (a[4] + 2.0 * (b[4] + c[4]) + d[4]) / 6.0, (a[5] + 2.0 * (b[5] + c[5]) + d[5]) / 6.0)


@kernel
def _blend(a, d, b):
    """The wrench ``a + d b`` at lag decay ``d`` (4-tuples)."""
    return (a[0] + d * b[0], a[1] + d * b[1], a[2] + d * b[2], a[3] + d * b[3])


@kernel
def _stride(a):
    """1, or 0 when ``a`` is one column shared by every run (last axis 1): run j's column is ``j * stride``."""
    return 0 if a.shape[1] == 1 else 1


@kernel
def _motor_and_faults(motor, ri, j, jr):
    """Run ``j``'s motor state and its rotor inputs (column ``jr``).

    The kernels' reads are small helpers like this one, which LLVM inlines: an array passed to a call it
    does not inline costs reference counting, several times the arithmetic of a sample.
    """
    return ((motor[0, j], motor[1, j], motor[2, j], motor[3, j]),
            (ri[0, jr], ri[1, jr], ri[2, jr], ri[3, jr], ri[4, jr], ri[5, jr], ri[6, jr], ri[7, jr]))


@kernel
def _disturbance(F, jf):
    """The six disturbances of column ``jf``."""
    return (F[0, jf], F[1, jf], F[2, jf], F[3, jf], F[4, jf], F[5, jf])


@kernel
def _state(x, j):
    """Run ``j``'s state as (positions and angles, their rates)."""
    return ((x[0, j], x[1, j], x[2, j], x[3, j], x[4, j], x[5, j]),
            (x[6, j], x[7, j], x[8, j], x[9, j], x[10, j], x[11, j]))


# -- the kernels over runs ---------------------------------------------------------------------------------
@kernel
def _held_thrust_kernel(coef, motor, u, ri, out):
    su, sr = _stride(u), _stride(ri)
    for j in range(out.shape[1]):
        m0, r = _motor_and_faults(motor, ri, j, j * sr)
        ju = j * su
        c = _allocate(coef, j, u[0, ju], u[4, ju], u[5, ju], u[6, ju])
        f = _applied(_motor_at(coef, j, m0, c, 0.0), r)
        for i in range(4):
            out[i, j] = f[i]


@kernel
def _accelerations_now_kernel(coef, motor, x, u, ri, F, out):
    su, sr, sf = _stride(u), _stride(ri), _stride(F)
    for j in range(x.shape[1]):
        m0, r = _motor_and_faults(motor, ri, j, j * sr)
        ju = j * su
        c = _allocate(coef, j, u[0, ju], u[4, ju], u[5, ju], u[6, ju])
        p, v = _state(x, j)
        w = _times(coef, j, _MIX, _applied(_motor_at(coef, j, m0, c, 0.0), r))
        a, _ = _accelerations(coef, j, p, v, w, _disturbance(F, j * sf))
        for i in range(6):
            out[i, j] = a[i]


@kernel
def _advance_kernel(coef, motor, x, u, ri, F, dt, substeps, x_next, acc):
    su, sr, sf = _stride(u), _stride(ri), _stride(F)
    h = dt / substeps
    for j in range(x.shape[1]):
        m0, r = _motor_and_faults(motor, ri, j, j * sr)
        ju = j * su
        c = _allocate(coef, j, u[0, ju], u[4, ju], u[5, ju], u[6, ju])
        f = _disturbance(F, j * sf)
        # The scalar's affine split of the applied thrust in the lag's decay (RotorPlant.advance_fast_...).
        w_fixed = _times(coef, j, _MIX, _applied(c, r))
        fading = (0.0 if r[4] >= 0.0 else r[0] * (m0[0] - c[0]), 0.0 if r[5] >= 0.0 else r[1] * (m0[1] - c[1]),
                  0.0 if r[6] >= 0.0 else r[2] * (m0[2] - c[2]), 0.0 if r[7] >= 0.0 else r[3] * (m0[3] - c[3]))
        w_fading = _times(coef, j, _MIX, fading)
        tau = coef[j, _TAU]
        p, v = _state(x, j)
        start = _NAN6
        raises = False
        for step in range(substeps):
            s0 = step * h
            if tau == 0.0:
                d1, d2, d4 = 0.0, 0.0, 0.0
            else:
                d1, d2, d4 = math.exp(-s0 / tau), math.exp(-(s0 + 0.5 * h) / tau), math.exp(-(s0 + h) / tau)
            w1, w2, w4 = _blend(w_fixed, d1, w_fading), _blend(w_fixed, d2, w_fading), _blend(w_fixed, d4, w_fading)
            k1, bad1 = _accelerations(coef, j, p, v, w1, f)
            if step == 0:
                start = k1
            pa, va = _axpy(p, 0.5 * h, v), _axpy(v, 0.5 * h, k1)
            k2, bad2 = _accelerations(coef, j, pa, va, w2, f)
            pb, vb = _axpy(p, 0.5 * h, va), _axpy(v, 0.5 * h, k2)
            k3, bad3 = _accelerations(coef, j, pb, vb, w2, f)
            pc, vc = _axpy(p, h, vb), _axpy(v, h, k3)
            k4, bad4 = _accelerations(coef, j, pc, vc, w4, f)
            if bad1 or bad2 or bad3 or bad4:
                # The scalar raised in this step: no state, no motor update (module docstring).
                raises = True
                break
            p, v = _axpy(p, h, _mean(v, va, vb, vc)), _axpy(v, h, _mean(k1, k2, k3, k4))
        if raises:
            p, v, start = _NAN6, _NAN6, _NAN6
        else:
            m = _motor_at(coef, j, m0, c, dt)
            for i in range(4):
                motor[i, j] = m[i]
        for i in range(6):
            x_next[i, j] = p[i]
            x_next[6 + i, j] = v[i]
            acc[i, j] = start[i]


# -- the batch -----------------------------------------------------------------------------------------------
_FLOAT64 = np.dtype(np.float64)


def _check(name: str, array, rows: int, runs: int, shared: bool = True) -> None:
    """Refuse an input that is not a float64 (rows, runs) array, or (rows, 1) where ``shared``.

    Attribute and tuple comparisons only: it runs for every input of every sample.
    """
    shape = getattr(array, "shape", None)
    if (shape != (rows, runs) and not (shared and shape == (rows, 1))) or getattr(array, "dtype", None) != _FLOAT64:
        wanted = f"({rows}, {runs})" + (f" or ({rows}, 1)" if shared else "")
        raise ValueError(f"batched rotor plant input {name} must be a float64 array of shape {wanted}, "
                         f"got {getattr(array, 'dtype', type(array).__name__)} {np.shape(array)}")


class BatchRotorPlant:
    """Many rotor plants (:class:`~quav_ftc.core.rotors.RotorPlant`) advanced in lockstep (module docstring).

    Parameters
    ----------
    coefficients : numpy.ndarray
        (runs, 52): each run's coefficients, as :meth:`from_plants` lays them out.
    motor : numpy.ndarray
        (4, runs): each run's four motor thrusts [N] (advanced in place by :meth:`advance`).
    """

    coupling = "rotors"

    def __init__(self, coefficients, motor):
        coefficients = np.ascontiguousarray(coefficients, dtype=float)
        motor = np.ascontiguousarray(motor, dtype=float)
        if coefficients.ndim != 2 or coefficients.shape[1] != _WIDTH or coefficients.shape[0] < 1:
            raise ValueError(f"rotor batch coefficients must have shape (runs >= 1, {_WIDTH}), "
                             f"got {coefficients.shape}")
        if motor.shape != (4, coefficients.shape[0]):
            raise ValueError(f"rotor batch motor states must have shape (4, {coefficients.shape[0]}), "
                             f"got {motor.shape}")
        self._coefficients, self.motor = coefficients, motor

    @classmethod
    def from_plants(cls, plants: list[RotorPlant]) -> "BatchRotorPlant":
        """The batch of ``plants`` (one run each, in order): their coefficients and current motor states."""
        if not plants:
            raise ValueError("a rotor batch needs at least one plant")
        couplings = {getattr(p, "coupling", type(p).__name__) for p in plants}
        if couplings != {"rotors"}:
            raise ValueError(f"a rotor batch needs plants of the rotors coupling, got {sorted(couplings)}")
        rows = [[*(v for row in p._inverse for v in row), *(v for row in p._mixer for v in row), p._top, p._tau,
                 1.0 if p._clip else 0.0, *p._inertia, *p._inv_inertia, p._inv_m, p._g, *p._body._kv,
                 *p._body._gyro] for p in plants]
        return cls(np.array(rows, dtype=float), np.array([p.get_state() for p in plants], dtype=float).T)

    @property
    def runs(self) -> int:
        """The number of runs."""
        return self._coefficients.shape[0]

    def take(self, index) -> None:
        """Keep the runs ``index`` (run-axis gather; repeats copy a run, motor state included, as a fork does)."""
        self._coefficients = self._coefficients[index].copy()
        self.motor = self.motor[:, index].copy()

    def get_run_state(self, j: int) -> list:
        """Run ``j``'s four motor thrusts [N], as :meth:`RotorPlant.get_state`."""
        return self.motor[:, j].tolist()

    def set_run_state(self, j: int, state) -> None:
        """Run ``j``'s motor thrusts from ``state`` in the :meth:`RotorPlant.get_state` layout (4 finite values)."""
        values = np.asarray(state, dtype=float).reshape(-1)
        if values.size != 4 or not np.all(np.isfinite(values)):
            raise ValueError(f"rotor plant state must be 4 finite motor thrusts, got {state!r}")
        self.motor[:, j] = values

    def held_thrust(self, u, rotor_inputs):
        """:meth:`RotorPlant.held_thrust` per run: (4, runs) applied thrusts at the start of the sample.

        ``u`` (7, runs), ``rotor_inputs`` (8, runs); either may be one column (7, 1) / (8, 1) shared by every run.
        """
        runs = self.runs
        _check("u", u, 7, runs)
        _check("rotor_inputs", rotor_inputs, 8, runs)
        out = np.empty((4, runs))
        _held_thrust_kernel(self._coefficients, self.motor, u, rotor_inputs, out)
        return out

    def accelerations_now(self, x, u, rotor_inputs, F):
        """:meth:`RotorPlant.accelerations_now` per run: (6, runs) at states ``x`` (12, runs), motor states unchanged.

        ``F`` (6, runs) or (6, 1); ``u``, ``rotor_inputs`` as for :meth:`held_thrust`. A run for which the
        scalar raises (an infinite angle) gets six NaN (module docstring).
        """
        runs = self.runs
        _check("x", x, 12, runs, shared=False)
        _check("u", u, 7, runs)
        _check("rotor_inputs", rotor_inputs, 8, runs)
        _check("F", F, 6, runs)
        out = np.empty((6, runs))
        _accelerations_now_kernel(self._coefficients, self.motor, x, u, rotor_inputs, F, out)
        return out

    def advance(self, x, u, rotor_inputs, F, dt: float, substeps: int = 1):
        """:meth:`RotorPlant.advance_fast_with_accelerations` per run: ``(x_next (12, runs), acc (6, runs))``.

        Advances the motor states in place as the scalar does. Inputs as for :meth:`accelerations_now`;
        ``dt`` > 0 and ``substeps`` >= 1 are shared by every run. A run for which the scalar raises (an
        infinite angle in an RK4 stage) gets NaN in all 12 + 6 outputs and keeps its motor state
        (module docstring).
        """
        runs = self.runs
        _check("x", x, 12, runs, shared=False)
        _check("u", u, 7, runs)
        _check("rotor_inputs", rotor_inputs, 8, runs)
        _check("F", F, 6, runs)
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0) or int(substeps) != substeps or substeps < 1:
            raise ValueError(f"rotor batch step needs a finite dt > 0 and an integer substeps >= 1, "
                             f"got dt={dt!r}, substeps={substeps!r}")
        x_next = np.empty((12, runs))
        acc = np.empty((6, runs))
        _advance_kernel(self._coefficients, self.motor, x, u, rotor_inputs, F, dt, int(substeps), x_next, acc)
        return x_next, acc
