"""The reference simulator's loop for many runs in lockstep: :func:`simulate_batch`.

Each run is what :func:`quav_ftc.core.simulator.simulate` would do with it (the same sampled-data
loop, the same checks and the same :class:`~quav_ftc.core.result.SimulationResult`, bit for bit); the
runs advance together sample by sample, each sample one compiled kernel call for the controllers
(:mod:`.batch_controllers`, with the laws :mod:`.batch_laws` and observers :mod:`.batch_observers`) and
one for the plants (:mod:`.batch_plant`), which loop over the runs (:mod:`quav_ftc.core.jit`: why
compiled, and why that makes the batch equal the scalar core on any CPU); sensor faults and noise are
measured by :mod:`.batch_sensors`. Runs are grouped by what a lockstep batch must share (controller
kind, the preset's structural choices and coupling, sample time and number of samples;
:func:`batch_key`) and each group is one batch; gains, B0, bounds, faults, disturbances, sensors and
initial states may differ from run to run.

Failures are reported as the scalar simulator reports them. A run whose state leaves the limits is
stopped with the scalar's reason; a run in which anything of the controller's sample is not finite
(or the AISC's floored U_Z is not positive) has that one sample redone by the scalar controller from
the run's saved state, which then decides: its exception ("controller failed at t=...: ..."), its
non-finite output, or, if it returns normally, its values replace the batch's for that run. A
stopped run does not disturb the others (its lane is skipped from then on). A run
the scalar simulator would refuse (a bad scenario, not enough memory) gets that exception as its
outcome instead of a result.

Forks (``fork=True``, :mod:`.forks`): runs that share everything up to the first sample at which
their scenarios' signals can differ (typically the fault onset) are simulated as one lane up to
that sample; the lane is then copied into one lane per run (plant state, controller state, its
solver's warm start) and each continues with its own signals. Every element's arithmetic is
independent of the lane it sits in, so a forked run equals the unforked run bit for bit
(tests/core/test_forks.py).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time

import numpy as np

from quav_ftc.core.batch_controllers import DIVERGED, BatchController, structure
from quav_ftc.core.batch_plant import BatchPlant
from quav_ftc.core.batch_rotors import BatchRotorPlant
from quav_ftc.core.batch_sensors import TABLE_BYTES_PER_SAMPLE, BatchMeasurement
from quav_ftc.core.controllers import make_controller
from quav_ftc.core.forks import fork_groups
from quav_ftc.core.plant import Plant
from quav_ftc.core.result import SimulationResult
from quav_ftc.core.rotors import RotorPlant
from quav_ftc.core.scenario import Scenario
from quav_ftc.core.sensors import Measurement
from quav_ftc.core.simulator import (
    DIVERGENCE_LIMITS,
    _divergence_reason,
    _resolve_preset,
    _rotor_series,
    _scenario_series,
    check_memory,
    resolve_timing,
    run_memory,
)

#: Recorded doubles per run and sample: state 12, control 7, attitude references 2, ESO 18, true total
#: disturbance 6.
_RECORD_WIDTH = 45
#: With the ``rotors`` coupling four more: the applied rotor thrusts.
_THRUST = slice(45, 49)
_STATE, _CONTROL, _ATTITUDE, _ESO, _TRUTH = slice(0, 12), slice(12, 19), slice(19, 21), slice(21, 39), slice(39, 45)
#: A run's signals on the grid (:class:`_Run`): reference (samples, 12), what the plant takes besides u and F
#: (samples, 6: the effectiveness; 8 with the ``rotors`` coupling: the rotor inputs) and disturbance (samples, 6).
_SIGNALS = ("reference", "plant_input", "disturbance")
#: Scenario fields the batched simulator knows how to run; any other field must keep its default.
_KNOWN_FIELDS = {"name", "description", "duration", "sample_time", "initial", "reference_spec", "disturbances",
                 "faults", "wind", "rotor_faults", "sensors"}


@dataclasses.dataclass(frozen=True)
class BatchRun:
    """One run of a batch: what :func:`~quav_ftc.core.simulator.simulate` takes."""

    scenario: object
    preset: object
    controller: str


def batch_refusal(scenario, preset) -> str:
    """Why the batched simulator cannot run ``scenario`` on ``preset`` exactly as the scalar one ('' if it can).

    Refused: any scenario field this module does not know with a value other than its default, and a
    scenario without the vectorised signal methods. A refused run goes to the scalar simulator.
    """
    if dataclasses.is_dataclass(scenario):
        for f in dataclasses.fields(scenario):
            if f.name in _KNOWN_FIELDS:
                continue
            default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
            if getattr(scenario, f.name) != default:
                return f"scenario field {f.name!r} is not simulated by the batched simulator"
    for name in ("reference_trace", "effectiveness_trace", "disturbance_trace"):
        if not hasattr(scenario, name):
            return f"the scenario has no vectorised {name}"
    return ""


def batch_key(run: BatchRun) -> tuple:
    """What the runs of one lockstep batch share: controller structure, coupling, substeps and samples (the
    sample time is part of the structure)."""
    preset, _, n = resolve_timing(run.scenario, run.preset)
    return _key(make_controller(run.controller, preset), preset, n)


def _key(controller, preset, samples: int) -> tuple:
    return (structure(controller), preset.coupling, preset.plant_substeps, samples)


def batch_memory(samples: int, runs: int) -> float:
    """Bytes a batch of ``runs`` runs of ``samples`` samples holds: the records and the scenario series of every
    run, and one result being assembled (the scalar simulator's per-sample figure)."""
    # per run: the records, its signals and at most as much again in the lanes' time-major signal tables, and
    # a sensor model's tables (batch_sensors)
    from_batch = samples * runs * ((_THRUST.stop + 52) * 8.0 + TABLE_BYTES_PER_SAMPLE)
    return from_batch + samples * 2048.0


def batch_runs_fitting(samples: int, memory: float) -> int:
    """How many runs of ``samples`` samples one batch may hold in ``memory`` bytes (:func:`batch_memory`; >= 1)."""
    per_run = batch_memory(samples, 2) - batch_memory(samples, 1)
    return max(1, int((memory - batch_memory(samples, 0)) // per_run))


@dataclasses.dataclass
class _Run:
    """A prepared run: its resolved preset, grid, signals and scalar controller (for replays and state)."""

    index: int
    run: BatchRun
    preset: object
    t: np.ndarray
    reference: np.ndarray  # (n, 12): rows X, Y, Z, psi x (value, rate, acceleration)
    effectiveness: np.ndarray  # (n, 6)
    disturbance: np.ndarray  # (n, 6)
    x0: np.ndarray
    controller: object
    plant: Plant | RotorPlant
    plant_input: np.ndarray  # (n, 6) the effectiveness, or (n, 8) the rotor inputs
    samples: int = 0
    status: str = "ok"
    message: str = ""
    error: Exception | None = None


def _known_series(scenario, like: _Run | None, n: int, dt: float) -> dict:
    """The series of ``like`` (the run prepared before) that ``scenario`` has alike on the same grid, by the fields
    that make them: the reference (``reference_spec``) and the disturbance (``disturbances``, ``wind``, sample
    time, duration). Only for the core's :class:`~quav_ftc.core.scenario.Scenario`, whose traces these fields
    define; a campaign's runs usually differ in their faults alone."""
    if like is None or type(scenario) is not Scenario or type(like.run.scenario) is not Scenario:
        return {}
    if like.t.size != n or float(like.preset.sample_time) != dt:
        return {}
    a, b = scenario, like.run.scenario
    known = {}
    if a.reference_spec == b.reference_spec:
        known["reference"] = like.reference.reshape(n, 4, 3)
    if (a.disturbances, a.wind, a.sample_time, a.duration) == (b.disturbances, b.wind, b.sample_time, b.duration):
        known["disturbance"] = like.disturbance
    return known


def _prepare(index: int, run: BatchRun, like: _Run | None = None) -> _Run:
    """Everything the scalar simulator checks before its loop, in its order; raises what it raises. ``like``: the
    run prepared before, whose reference and disturbance this one may share (:func:`_known_series`)."""
    preset, dt, n = resolve_timing(run.scenario, run.preset)
    check_memory(run_memory(run.scenario, preset), f"scenario {getattr(run.scenario, 'name', '?')}")
    t = np.arange(n) * dt
    ref, rho, dist = _scenario_series(run.scenario, t, _known_series(run.scenario, like, n, dt))
    x0 = np.asarray(run.scenario.initial_state, dtype=float).reshape(-1)
    if x0.size != 12 or not np.all(np.isfinite(x0)):
        raise ValueError(f"scenario initial_state must be 12 finite numbers, got {run.scenario.initial_state!r}")
    rotors = preset.coupling == "rotors"
    plant = RotorPlant(preset.plant, preset.rotors) if rotors else Plant(preset.plant, preset.coupling)
    controller = make_controller(run.controller, preset)
    controller.reset(x0)
    plant_input = _rotor_series(run.scenario, t, preset.rotors.max_thrust) if rotors else rho
    return _Run(index, run, preset, t, ref.reshape(n, 12), rho, dist, x0, controller, plant, plant_input)


def _share_signals(first: _Run, run: _Run) -> None:
    """Let ``run`` hold the arrays of ``first`` (its batch's first run) that it has equal: the grid, the reference
    usually, the disturbance often. Done as each run is prepared, so that the copies are freed at once and their
    memory serves the next run (memory freed to the system is slow to get back: :class:`RecordPool`); shared
    signals also need no lane table (:func:`_signal_sources`)."""
    for name in ("t", "effectiveness", *_SIGNALS):
        if np.array_equal(getattr(run, name), getattr(first, name)):
            setattr(run, name, getattr(first, name))


class RecordPool:
    """The memory of a batch's records, kept for the next batch once no result of the last one is alive.

    A batch's records (every run's trajectory, 45 doubles per run and sample: about 18 MB per 50 s run) are
    its one large allocation, and each run's result is a view of them. Freed and allocated again for every
    batch, that memory has to be faulted in anew each time, which costs far more than writing it where the
    host reclaims freed memory: on this project's CI machines (virtual machines whose balloon driver returns
    freed pages to the host within seconds) first touching memory costs about 34 us per 4 KB page against
    0.5 us for memory the process keeps (measured: a 2 GB array 16 s against 0.3 s), which for a batch of
    50 s runs exceeded the simulation itself. A campaign worker therefore passes one pool to all its
    batches (:func:`iter_batch`); the pool holds, per use (``key``: the records, each signal table), the
    largest buffer it handed out until it is dropped.
    """

    def __init__(self):
        self._buffers: dict = {}
        self._unused: dict = {}

    def array(self, shape, key: str = "record") -> np.ndarray:
        """An uninitialised float array of ``shape``: a view of the buffer kept for ``key`` when it is large enough
        and no view of it is alive any more (numpy views hold a reference to the buffer), else a new buffer, kept."""
        size = math.prod(shape)
        buffer = self._buffers.get(key)
        # A buffer no view refers to has the reference count it had when it was made, counted here the same
        # way (what an interpreter counts for locals and arguments differs between Python versions).
        if buffer is None or buffer.size < size or sys.getrefcount(buffer) > self._unused[key]:
            buffer = np.empty(max(size, buffer.size if buffer is not None else 0))
            self._buffers[key] = buffer
            self._unused[key] = sys.getrefcount(buffer)
        return buffer[:size].reshape(shape)


def simulate_batch(runs, *, fork: bool = True) -> list:
    """Simulate ``runs`` (:class:`BatchRun`, or ``(scenario, preset, controller)`` tuples) in lockstep batches.

    Parameters
    ----------
    runs : sequence
        The runs; any mix of controllers and presets (grouped by :func:`batch_key`).
    fork : bool
        Simulate the prefix that runs share once (module docstring).

    Returns
    -------
    list
        Per run, in order: its :class:`SimulationResult` (``meta["wall_time_s"]`` is its share of the
        batch's wall time; its arrays are views of the batch's records, which stay in memory while any
        result of the batch does), or the exception :func:`~quav_ftc.core.simulator.simulate` would raise
        for it.

    Raises
    ------
    ValueError
        A run the batched simulator refuses (:func:`batch_refusal`), or a batch that does not fit in memory.
    """
    outcomes: list = [None] * len(runs)
    for i, outcome in iter_batch(runs, fork=fork):
        outcomes[i] = outcome
    return outcomes


def iter_batch(runs, *, fork: bool = True, pool: RecordPool | None = None):
    """:func:`simulate_batch` as a generator of ``(run index, outcome)``: a result is assembled only when it is
    yielded, so a caller that reduces each one (a campaign's table record) holds one at a time. ``pool``: where
    the records' memory comes from (:class:`RecordPool`; default: allocated for each batch)."""
    runs = [r if isinstance(r, BatchRun) else BatchRun(*r) for r in runs]
    # A preset name resolved once per run (get_preset builds every preset).
    runs = [dataclasses.replace(r, preset=_resolve_preset(r.preset)) for r in runs]
    for i, run in enumerate(runs):
        reason = batch_refusal(run.scenario, run.preset)
        if reason:
            raise ValueError(f"run {i}: {reason}")
    groups: dict = {}
    like = None
    for i, run in enumerate(runs):
        try:
            prepared = like = _prepare(i, run, like)
        except (ValueError, TypeError) as exc:  # what simulate raises before its loop
            yield i, exc
            continue
        group = groups.setdefault(_key(prepared.controller, prepared.preset, prepared.t.size), [])
        if group:
            _share_signals(group[0], prepared)
        group.append(prepared)
    for prepared in groups.values():
        check_memory(batch_memory(prepared[0].t.size, len(prepared)), "batch", runs=1)
        lockstep = _Lockstep(prepared, fork)
        lockstep.simulate(pool)
        for j, run in enumerate(prepared):
            yield run.index, lockstep.outcome(j)


class _Lockstep:
    """One batch: runs of one :func:`batch_key`, advanced sample by sample, with an optional fork."""

    def __init__(self, runs: list[_Run], fork: bool):
        self.runs = runs
        self.n = runs[0].t.size
        self.t = runs[0].t
        self.dt = float(runs[0].preset.sample_time)
        self.substeps = runs[0].preset.plant_substeps
        self.rotors = runs[0].preset.coupling == "rotors"
        # Lanes before the fork: one per group of runs that share their prefix (each run alone when not forking).
        groups, fork_at = fork_groups([(r.run.scenario, r.preset, r.run.controller, r.x0) for r in runs], self.t) \
            if fork else ([[i] for i in range(len(runs))], 0)
        self.fork_at = fork_at if fork_at > 0 and len(groups) < len(runs) else 0
        if self.fork_at == 0:
            groups = [[i] for i in range(len(runs))]
        self.lane_runs = groups
        self.run_lane = np.empty(len(runs), dtype=int)
        for lane, members in enumerate(groups):
            self.run_lane[members] = lane

    def simulate(self, pool: RecordPool | None = None) -> None:
        """Advance every run to its end (or its stop) into :attr:`record` (runs, samples, width), read by
        :meth:`outcome`; a fork's prefix is recorded once per lane and copied into its runs' rows."""
        started = time.perf_counter()
        shape = (len(self.runs), self.n, _THRUST.stop if self.rotors else _RECORD_WIDTH)
        self.pool = pool
        self.record = pool.array(shape) if pool is not None else np.empty(shape)
        with np.errstate(all="ignore"):
            prefix = None
            if self.fork_at:
                prefix = self._phase(0, self.fork_at, [g[0] for g in self.lane_runs])
                for lane, members in enumerate(self.lane_runs):
                    self.record[members, :self.fork_at] = prefix["record"][lane]
            self._phase(self.fork_at, self.n, list(range(len(self.runs))), prefix, self.record)
        self.wall_share = (time.perf_counter() - started) / len(self.runs)

    # -- one phase: samples [k0, k1) for the lanes' runs ----------------------------------------------
    def _phase(self, k0: int, k1: int, lane_of: list[int], previous=None, record=None) -> dict:
        """Advance lanes (``lane_of[l]`` = the run whose signals lane l follows) over samples [k0, k1).

        ``previous``: the phase before a fork, whose lanes are copied into these (by :attr:`run_lane`).
        ``record``: where the rows go, (lanes, samples, width) indexed by the sample (default: a new array of
        ``k1`` samples). Returns the phase's records and its end state.
        """
        runs = [self.runs[i] for i in lane_of]
        lanes = len(runs)
        # The runs each lane stands for: before the fork a lane is its whole group.
        members = self.lane_runs if previous is None and self.fork_at else [[i] for i in lane_of]
        if previous is None:
            x = np.array([r.x0 for r in runs]).T.copy()
            plant = (BatchRotorPlant if self.rotors else BatchPlant).from_plants([r.plant for r in runs])
            alive = np.ones(lanes, dtype=bool)
            measurement = self._measurement(runs, x)
            controller = BatchController([r.controller for r in runs])
        else:
            index = self.run_lane[lane_of]
            x = previous["x"][:, index].copy()
            controller, plant, measurement = previous["controller"], previous["plant"], previous["measurement"]
            controller.take(index)
            plant.take(index)
            if measurement is not None:
                measurement.take(index)
            alive = previous["alive"][index].copy()
        stop = _Stopper(self.runs, members, alive, self.t)
        # run-major: a run's rows are one contiguous (samples, width) block, whose columns its result's arrays are
        # (views with a short row stride, as the scalar simulator's); the kernels take the whole record and the
        # sample index, so each compiles once (one array layout)
        if record is None:
            record = np.empty((lanes, k1, _THRUST.stop if self.rotors else _RECORD_WIDTH))
        references, plant_inputs, disturbance = _signal_sources(runs, k0, k1, self.pool)
        fed, x_next = np.empty((6, lanes)), np.empty((12, lanes))
        flag = np.zeros(lanes, dtype=np.int64)
        limits = np.array(DIVERGENCE_LIMITS, dtype=float)
        for k in range(k0, k1):
            rows = record[:, k]
            ref = references[k - k0]
            measured = x if measurement is None else measurement.sample(k, x)
            if controller.sample(x, measured, ref, alive, limits, record, k, fed, flag):
                for lane in np.flatnonzero(flag):
                    if flag[lane] == DIVERGED:
                        stop(lane, k, f"{_divergence_reason(x[:, lane].tolist())} at t={self.t[k]:.6g} s")
                    else:
                        self._replay(runs[lane].controller, stop, lane, k, measured, _lane(ref, lane), controller, rows,
                                     fed)
                    flag[lane] = 0
            rho, dist = plant_inputs[k - k0], disturbance[k - k0]
            advance = k + 1 < self.n
            if self.rotors:
                self._rotor_sample(plant, runs, stop, k, x, rows, rho, dist, controller.b, fed, advance, x_next)
            elif plant.sample(x, record, k, rho, dist, controller.b, fed, self.dt, self.substeps, advance, alive,
                              x_next, flag):
                for lane in np.flatnonzero(flag):
                    self._replay_plant(runs[lane].plant, stop, lane, k, x, rows[lane, _CONTROL], _lane(rho, lane),
                                       _lane(dist, lane))
                    flag[lane] = 0
            if advance:
                x, x_next = x_next, x
        return {"record": record, "k0": k0, "x": x, "controller": controller, "plant": plant, "alive": alive,
                "measurement": measurement}

    def _measurement(self, runs: list[_Run], x0) -> BatchMeasurement | None:
        """The lanes' sensor models (None: no lane has one); a lane with one gets its controller reset at its first
        measurement, as the scalar simulator does."""
        sensors = [getattr(r.run.scenario, "sensors", None) for r in runs]
        if not any(s is not None and s.faults for s in sensors):
            return None
        # a generator: each scalar Measurement is read and dropped (its lists hold 642 bytes per sample)
        measurement = BatchMeasurement.from_measurements(
            (Measurement(s, self.t, self.dt) if s is not None and s.faults else None for s in sensors), self.n)
        measured0 = measurement.measure_initial(x0)
        for lane, (run, s) in enumerate(zip(runs, sensors)):
            if s is not None and s.faults:
                run.controller.reset(measured0[:, lane])
        return measurement

    def _replay(self, scalar, stop, lane, k, x, ref, controller, rows, fed) -> None:
        """Redo sample k of ``lane`` with its scalar controller (module docstring) and take its verdict."""
        scalar.set_state(controller.previous[:, lane])
        try:
            us, ts, ps, es, fs = scalar.step(x[:, lane].tolist(), ref.reshape(4, 3).tolist())
        except (ArithmeticError, ValueError) as exc:
            stop(lane, k, f"controller failed at t={self.t[k]:.6g} s: {exc}")
            return
        if not math.isfinite(sum(us) + sum(es)):
            stop(lane, k, f"non-finite controller output at t={self.t[k]:.6g} s")
            return
        rows[lane, _CONTROL], rows[lane, 19], rows[lane, 20] = us, ts, ps
        rows[lane, _ESO], fed[:, lane] = es, fs
        controller.set_run_state(lane, scalar.get_state())

    def _rotor_sample(self, plant, runs, stop, k, x, rows, inputs, F, b, fed, advance, x_next) -> None:
        """One sample of the rotors plant (:class:`~quav_ftc.core.batch_rotors.BatchRotorPlant`, channel-major):
        the applied thrusts, the step into ``x_next`` and the true total disturbance into ``rows``; a run the step
        left non-finite is replayed on its scalar plant (:meth:`_replay_plant`)."""
        u, inputs, F = rows[:, _CONTROL].T, inputs.T, F.T
        rows[:, _THRUST] = plant.held_thrust(u, inputs).T
        if advance:
            motor = plant.motor.copy()
            x_next[:], acc = plant.advance(x, u, inputs, F, self.dt, self.substeps)
            for lane in np.flatnonzero(~np.isfinite(x_next.sum(axis=0)) & stop.alive):
                self._replay_plant(runs[lane].plant, stop, lane, k, x, u[:, lane], _lane(inputs.T, lane),
                                   _lane(F.T, lane), motor=motor[:, lane])
        else:
            acc = plant.accelerations_now(x, u, inputs, F)
        rows[:, _TRUTH] = (acc - b * fed).T

    def _replay_plant(self, scalar, stop, lane, k, x, u, rho, dist, motor=None) -> None:
        """Redo the plant step of ``lane`` that went non-finite (from the rotors' ``motor`` state before the step):
        the scalar plant may raise there (math.cos(inf)), and its exception decides."""
        if motor is not None:
            scalar.set_state(motor.tolist())
        try:
            scalar.advance_fast_with_accelerations(x[:, lane].tolist(), u.tolist(), rho.tolist(),
                                                   dist.tolist(), self.dt, self.substeps)
        except ArithmeticError as exc:
            stop(lane, k, f"plant integration failed after t={self.t[k]:.6g} s: {exc}")
        except ValueError as exc:  # the scalar simulator does not catch it: simulate raises
            stop(lane, k, "", error=exc)

    # -- results ------------------------------------------------------------------------------------
    def outcome(self, j: int):
        """Run ``j``'s :class:`SimulationResult` (or the exception it raised), assembled from the records."""
        run = self.runs[j]
        if run.error is not None:
            return run.error
        m = self.n if run.status == "ok" else run.samples
        rec = self.record[j, :m]  # a view: the result's arrays are views of the batch's records
        reference = np.empty((m, 6))
        reference[:, [0, 1, 2, 5]] = run.reference[:m, 0:12:3]
        reference[:, 3:5] = rec[:, _ATTITUDE]
        preset = run.preset
        return SimulationResult(
            t=run.t[:m].copy(),
            state=rec[:, _STATE],
            reference=reference,
            control=rec[:, _CONTROL],
            effectiveness=run.effectiveness[:m].copy(),
            disturbance=run.disturbance[:m].copy(),
            eso=rec[:, _ESO].reshape(m, 6, 3),
            total_disturbance=rec[:, _TRUTH],
            status=run.status,
            message=run.message,
            **({"rotor_thrust": rec[:, _THRUST]} if self.rotors else {}),
            meta={
                "preset": preset.name,
                "controller": run.run.controller,
                "scenario": getattr(run.run.scenario, "name", ""),
                "sample_time": self.dt,
                "plant_substeps": self.substeps,
                "coupling": preset.coupling,
                "feedback_discretisation": preset.feedback_discretisation,
                "closure": preset.closure,
                "samples": m,
                "wall_time_s": self.wall_share,
                "batch_runs": len(self.runs),
                "forked_at_sample": self.fork_at,
            },
        )


def _lane(values, lane: int):
    """Lane ``lane`` of per-lane signals (first axis), or the one row of signals all lanes share."""
    return values[lane if values.shape[0] > 1 else 0]


def _signal_sources(runs: list[_Run], k0: int, k1: int, pool: RecordPool | None) -> list[np.ndarray]:
    """The lanes' reference, plant input and disturbance over samples [k0, k1), time-major: (samples, lanes, width).

    A signal every lane has alike (one array, :func:`_share_signals`) is one shared row (samples, 1, width), a
    view: the reference usually is. The others are tables from ``pool`` when given.
    """
    out = []
    for name in _SIGNALS:
        first = getattr(runs[0], name)
        if all(getattr(r, name) is first for r in runs[1:]):
            out.append(first[k0:k1, None])
            continue
        shape = (k1 - k0, len(runs), first.shape[1])
        table = pool.array(shape, key=name) if pool is not None else np.empty(shape)
        for lane, r in enumerate(runs):
            table[:, lane] = getattr(r, name)[k0:k1]
        out.append(table)
    return out


class _Stopper:
    """Ends the runs a lane stands for at sample k (they keep the samples before k)."""

    def __init__(self, runs: list[_Run], members: list[list[int]], alive: np.ndarray, t: np.ndarray):
        self.runs, self.members, self.alive, self.t = runs, members, alive, t

    def __call__(self, lane: int, k: int, message: str, error: Exception | None = None) -> None:
        self.alive[lane] = False
        for i in self.members[lane]:
            run = self.runs[i]
            run.samples, run.status, run.message, run.error = k, "diverged", message, error
