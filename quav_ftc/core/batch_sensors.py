"""The measurement of :mod:`quav_ftc.core.sensors` over a run axis: what the controllers of a batch
measure, states as (12, runs) arrays, computed by one compiled kernel per sample.

Why a separate implementation: the scalar :class:`~quav_ftc.core.sensors.Measurement` works on lists
of floats, one run at a time (a delay line as a list of rows, frozen values as ``None`` or a float);
a batch calling it run by run costs 2 to 15 us per run per sample, where this class's kernel takes
about 0.04 us per run plus 2 us per call (``python3 benchmarks/batch_sensors.py``). Here the
whole batch is one call of a :func:`~quav_ftc.core.jit.kernel` that loops over the runs.

Bit-for-bit contract: per run, :meth:`BatchMeasurement.measure` returns exactly what the scalar
``Measurement.measure(k, x_run)`` returns, and advances the run's delay line and frozen values as
the scalar one does (so :meth:`~BatchMeasurement.get_run_state` equals the scalar ``get_state()``
after the same calls). The kernel does the scalar's operations per element: a delayed or frozen
value is a copy of a stored true state, and the additive term is one IEEE double addition
``y + a`` of the scalar's table entry, done even when the entry is zero (``-0.0 + 0.0`` is
``+0.0``). A run without a measurement (``None``: no sensor faults) measures its true state
itself, as the scalar simulator does.

Tables are read from the scalar objects (:meth:`BatchMeasurement.from_measurements`): the additive
trace (bias + drift + noise), the per-state delays and the delay and frozen windows, so a sensor
model is constructed once, by the scalar class (its private attributes: the tests compare the two
classes bit for bit, so a change there shows). Runs whose tables are equal share one copy
(the runs of a campaign often have the same sensor model; forks always do,
:mod:`quav_ftc.core.forks`).
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from quav_ftc.core.jit import kernel
from quav_ftc.core.sensors import Measurement

#: Bytes of tables a run with its own sensor model holds per sample: the additive trace (12 float64)
#: and the delay/frozen window flags (12 uint8). A table equal to another run's is stored once, an
#: all-zero one not at all; a run without sensor faults holds none. Each run with a measurement also
#: holds its delay line, 96 bytes times (its longest delay + 2), whatever the run's length.
TABLE_BYTES_PER_SAMPLE = 12 * 8 + 12
#: Flag bits of the window table: the state is delayed, the state is frozen.
_DELAYED, _FROZEN = 1, 2


@kernel
def _measure_kernel(k, x, out, active, trace_id, traces, mask_id, masks, delays, depth, offset,
                    history, count, head, frozen, is_frozen):
    """``Measurement.measure(k, x[:, j])`` for every run j into ``out[:, j]`` (module docstring).

    The delay line of run j is the ring ``history[offset[j]: offset[j] + depth[j]]``: ``count[j]``
    rows (the scalar list's length), the next one written at ``head[j]``.
    """
    for j in range(x.shape[1]):
        if not active[j]:
            for i in range(12):
                out[i, j] = x[i, j]
            continue
        d, base = depth[j], offset[j]
        h = head[j]
        for i in range(12):
            history[base + h, i] = x[i, j]
        h += 1
        if h == d:
            h = 0
        head[j] = h
        c = min(count[j] + 1, d)
        count[j] = c
        # Scalar history index n (0 = oldest) is ring row (h - c + n) mod d; h - c >= -d.
        first = h - c
        m, a = mask_id[j], trace_id[j]
        for i in range(12):
            y = x[i, j]
            flags = masks[k, m, i] if m >= 0 else 0
            if flags & _DELAYED:
                n = max(c - 1 - delays[j, i], 0)
                p = first + n
                y = history[base + (p + d if p < 0 else p), i]
            if flags & _FROZEN:
                if not is_frozen[j, i]:
                    # The true state of the sample before (the scalar's history[-2], or [-1] when alone).
                    p = first + (c - 2 if c > 1 else c - 1)
                    frozen[j, i] = history[base + (p + d if p < 0 else p), i]
                    is_frozen[j, i] = True
                y = frozen[j, i]
            else:
                is_frozen[j, i] = False
            out[i, j] = y + (traces[k, a, i] if a >= 0 else 0.0)


@kernel
def _gather_rings(history, offset, depth, index, new_offset, new_history):
    """Copy the delay-line ring of run ``index[r]`` to the rows of new run r."""
    for r in range(index.shape[0]):
        j = index[r]
        for row in range(depth[j]):
            for i in range(12):
                new_history[new_offset[r] + row, i] = history[offset[j] + row, i]


class _Pool:
    """Distinct (samples, 12) tables, each stored once: ``add`` returns the index of an equal table."""

    def __init__(self):
        self.tables, self._by_digest = [], {}

    def add(self, table: np.ndarray) -> int:
        digest = hashlib.blake2b(np.ascontiguousarray(table).data, digest_size=16).digest()
        for index in self._by_digest.get(digest, ()):
            other = self.tables[index]
            # Compared as bit patterns: NaN equals NaN, -0.0 differs from 0.0.
            if table.dtype == other.dtype and np.array_equal(table.view(np.uint8), other.view(np.uint8)):
                return index
        self._by_digest.setdefault(digest, []).append(len(self.tables))
        self.tables.append(table)
        return len(self.tables) - 1

    def stacked(self, n_samples: int, dtype) -> np.ndarray:
        if not self.tables:
            return np.zeros((n_samples, 0, 12), dtype=dtype)
        # Sample-major: a sample's rows of all the tables are contiguous, read in one sweep per sample.
        return np.stack(self.tables, axis=1)


def _offsets(depth: np.ndarray) -> np.ndarray:
    """Where each run's delay-line ring starts in the stacked rows."""
    return (np.cumsum(depth) - depth).astype(np.int64)


class BatchMeasurement:
    """The measurements of a batch of runs (module docstring); build it with :meth:`from_measurements`.

    Memory: :data:`TABLE_BYTES_PER_SAMPLE` (108) bytes per sample for each distinct sensor model of
    the batch (runs with equal tables share them; runs without sensor faults hold none), plus each
    run's delay line, 96 (longest delay + 2) bytes; :attr:`nbytes` says what a batch holds.

    Parameters
    ----------
    n_samples : int
        The samples of the runs' grid (the scalar tables' length).
    active : numpy.ndarray
        (runs,) bool: the run has a measurement (else it measures its true state).
    trace_id, mask_id : numpy.ndarray
        (runs,) int64: the run's row of ``traces`` / ``masks``, -1 for an all-zero table.
    traces : numpy.ndarray
        (n_samples, distinct, 12) float64: additive traces.
    masks : numpy.ndarray
        (n_samples, distinct, 12) uint8: delay (bit 1) and frozen (bit 2) windows.
    delays, depth : numpy.ndarray
        (runs, 12) and (runs,) int64: per-state delays and the delay line's length (the scalar's).
    """

    def __init__(self, n_samples, active, trace_id, mask_id, traces, masks, delays, depth):
        self.n_samples = int(n_samples)
        self._active, self._trace_id, self._mask_id = active, trace_id, mask_id
        self._traces, self._masks = traces, masks
        self._delays, self._depth = delays, depth
        runs = active.shape[0]
        self._offset = _offsets(depth)
        self._history = np.zeros((int(depth.sum()), 12))
        self._count = np.zeros(runs, dtype=np.int64)
        self._head = np.zeros(runs, dtype=np.int64)
        self._frozen = np.zeros((runs, 12))
        self._is_frozen = np.zeros((runs, 12), dtype=np.bool_)
        self._measured0 = None

    @classmethod
    def from_measurements(cls, measurements, n_samples: int) -> "BatchMeasurement":
        """The batch of the runs' scalar measurements, ``None`` for a run without sensor faults.

        ``measurements`` may be any iterable, read once: a generator that builds each run's scalar
        object as it is asked for keeps one alive at a time (a scalar ``Measurement`` holds its tables
        as Python lists, 642 bytes per sample by ``python3 benchmarks/batch_sensors.py``, six times
        this class's tables). Each run starts in its scalar object's run-time state (empty after
        construction or ``reset()``); the scalar objects are not used afterwards. Peak memory: the
        scalar object being read plus twice the distinct tables (they are stacked at the end).

        Raises
        ------
        ValueError
            An element that is neither a :class:`~quav_ftc.core.sensors.Measurement` nor ``None``, or
            whose tables do not have ``n_samples`` samples.
        """
        n_samples = int(n_samples)
        traces, masks = _Pool(), _Pool()
        # Per run: (trace id, mask id, delays, depth, history, frozen), or None without a measurement.
        runs = []
        for j, m in enumerate(measurements):
            if m is None:
                runs.append(None)
                continue
            if not isinstance(m, Measurement):
                raise ValueError(f"run {j}: a measurement must be a sensors.Measurement or None, "
                                 f"got {type(m).__name__}")
            runs.append(_tables(m, n_samples, j, traces, masks)
                        + (m._delays, m._depth, [list(row) for row in m.history], list(m.frozen)))
        active = np.array([r is not None for r in runs], dtype=np.bool_)
        trace_id = np.array([-1 if r is None else r[0] for r in runs], dtype=np.int64)
        mask_id = np.array([-1 if r is None else r[1] for r in runs], dtype=np.int64)
        delays = np.array([[0] * 12 if r is None else r[2] for r in runs], dtype=np.int64).reshape(-1, 12)
        # A run without a measurement keeps a one-row ring it never writes (every run has a slice).
        depth = np.array([1 if r is None else r[3] for r in runs], dtype=np.int64)
        batch = cls(n_samples, active, trace_id, mask_id, traces.stacked(n_samples, np.float64),
                    masks.stacked(n_samples, np.uint8), delays, depth)
        for j, r in enumerate(runs):
            if r is not None:
                batch._set_history(j, r[4], r[5])
        return batch

    @property
    def runs(self) -> int:
        return self._active.shape[0]

    @property
    def nbytes(self) -> int:
        """The bytes the batch holds in arrays (tables, delay lines and per-run state)."""
        arrays = (self._active, self._trace_id, self._mask_id, self._traces, self._masks, self._delays,
                  self._depth, self._offset, self._history, self._count, self._head, self._frozen, self._is_frozen)
        return sum(a.nbytes for a in arrays)

    def measure(self, k: int, x: np.ndarray) -> np.ndarray:
        """The (12, runs) measurement at sample ``k`` of the (12, runs) true states ``x``: per run
        ``Measurement.measure(k, x[:, j])`` (module docstring), advancing every delay line by one row.

        This is the measurement proper; the simulator's loop calls :meth:`measure_initial` and
        :meth:`sample` instead, which keep the scalar simulator's rule for sample 0.
        """
        if not 0 <= k < self.n_samples:
            raise IndexError(f"sample {k} is outside the measurement's {self.n_samples} samples")
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (12, self.runs):
            raise ValueError(f"the states must have the shape (12, {self.runs}), got {x.shape}")
        out = np.empty((12, self.runs))
        _measure_kernel(k, x, out, self._active, self._trace_id, self._traces, self._mask_id, self._masks,
                        self._delays, self._depth, self._offset, self._history, self._count, self._head,
                        self._frozen, self._is_frozen)
        return out

    def measure_initial(self, x0: np.ndarray) -> np.ndarray:
        """Sample 0's measurement of the initial states, for the controllers' reset: ``measured0``.

        The scalar simulator (:func:`~quav_ftc.core.simulator.simulate`) measures sample 0 once,
        before its loop, resets the controller with it, and gives the same value to the controller's
        first step; the loop measures again from sample 1 on. :meth:`sample` keeps that rule: call
        this once, then ``sample(k, x)`` for k = 0, 1, ... (a run without a measurement gets ``x0``).
        """
        self._measured0 = self.measure(0, x0)
        return self._measured0.copy()

    def sample(self, k: int, x: np.ndarray) -> np.ndarray:
        """The loop's measurement at sample ``k``: the ``measured0`` of :meth:`measure_initial` at k = 0
        (without measuring again), ``measure(k, x)`` after."""
        if k:
            return self.measure(k, x)
        if self._measured0 is None:
            raise RuntimeError("measure_initial must be called before the loop's sample 0")
        return self._measured0.copy()

    def take(self, index) -> None:
        """Keep the runs ``index`` (run-axis gather, repeats allowed: a fork copies its run's delay
        line, frozen values and ``measured0``; the tables are shared, not copied)."""
        index = np.arange(self.runs)[index]
        self._active, self._trace_id, self._mask_id = self._active[index], self._trace_id[index], self._mask_id[index]
        self._delays, self._count, self._head = self._delays[index], self._count[index], self._head[index]
        self._frozen, self._is_frozen = self._frozen[index], self._is_frozen[index]
        if self._measured0 is not None:
            self._measured0 = self._measured0[:, index]
        offset, depth = _offsets(self._depth[index]), self._depth[index]
        history = np.empty((int(depth.sum()), 12))
        _gather_rings(self._history, self._offset, self._depth, index.astype(np.int64), offset, history)
        self._history, self._offset, self._depth = history, offset, depth
        self._traces, self._trace_id = _drop_unused(self._traces, self._trace_id)
        self._masks, self._mask_id = _drop_unused(self._masks, self._mask_id)

    def get_run_state(self, j: int):
        """Run ``j``'s delay line and frozen values in the layout of the scalar ``Measurement.get_state()``;
        ``None`` for a run without a measurement."""
        if not self._active[j]:
            return None
        rows = self._history[self._offset[j]: self._offset[j] + self._depth[j]]
        # Oldest first: the ring rows from head - count on.
        order = (self._head[j] - self._count[j] + np.arange(self._count[j])) % self._depth[j]
        out = [float(self._count[j])]
        out += rows[order].reshape(-1).tolist()
        out += np.where(self._is_frozen[j], self._frozen[j], math.nan).tolist()
        return out

    def set_run_state(self, j: int, state) -> None:
        """Set run ``j`` from a :meth:`get_run_state` / scalar ``get_state()`` list (``None`` for a run
        without a measurement).

        Raises
        ------
        ValueError
            A state of the wrong layout (the scalar's check), or of the wrong kind for the run.
        """
        if not self._active[j]:
            if state is not None:
                raise ValueError(f"run {j} has no measurement; its state is None")
            return
        if state is None:
            raise ValueError(f"run {j} has a measurement; its state cannot be None")
        values = [float(v) for v in state]
        m = int(values[0]) if values and math.isfinite(values[0]) else -1
        if not 0 <= m <= self._depth[j] or len(values) != 1 + 12 * m + 12:
            raise ValueError("measurement state has the wrong layout")
        frozen = [None if math.isnan(v) else v for v in values[1 + 12 * m:]]
        self._set_history(j, [values[1 + 12 * r: 13 + 12 * r] for r in range(m)], frozen)

    def _set_history(self, j: int, history: list, frozen: list) -> None:
        """Run ``j``'s delay line from the scalar's list of rows (oldest first) and frozen values (None = not)."""
        m = len(history)
        base = self._offset[j]
        if m:
            self._history[base: base + m] = history
        self._count[j] = m
        self._head[j] = m % self._depth[j]
        self._is_frozen[j] = [v is not None for v in frozen]
        self._frozen[j] = [0.0 if v is None else v for v in frozen]


def _tables(m: Measurement, n_samples: int, j: int, traces: _Pool, masks: _Pool) -> tuple:
    """The pool indices of scalar measurement ``m``'s additive trace and window flags (-1: all zero)."""
    trace = np.array(m._additive, dtype=np.float64).reshape(len(m._additive), 12)
    if trace.shape[0] != n_samples:
        raise ValueError(f"run {j}: the measurement has {trace.shape[0]} samples, the batch {n_samples}")
    flags = np.array(m._delay_on, dtype=np.uint8).T * _DELAYED | np.array(m._frozen_on, dtype=np.uint8).T * _FROZEN
    # A trace of +0.0 only is not stored: the kernel adds 0.0 for it (tested on bit patterns, since
    # adding -0.0 would not be the same operation).
    trace_id = traces.add(trace) if trace.view(np.uint64).any() else -1
    mask_id = masks.add(np.ascontiguousarray(flags)) if np.any(flags) else -1
    return trace_id, mask_id


def _drop_unused(pool: np.ndarray, ids: np.ndarray) -> tuple:
    """``pool`` without the tables no run uses any more, and ``ids`` renumbered (-1 stays)."""
    used = np.unique(ids[ids >= 0])
    if used.size == pool.shape[1]:
        return pool, ids
    # One entry more than the pool, left at -1, so that id -1 (renumber[-1]) stays -1.
    renumber = np.full(pool.shape[1] + 1, -1, dtype=np.int64)
    renumber[used] = np.arange(used.size)
    return pool[:, used], renumber[ids]
