"""The fixed-step co-simulation master: an .ssp run with FMPy, Gauss-Seidel or Jacobi.

Run
---
1. Read and check the .ssp (:func:`~quav_ftc.cosim.system.read_system`), extract it and every FMU,
   instantiate each component (:class:`~quav_ftc.cosim.components.Component`: FMPy's
   :class:`~fmpy.fmi2.FMU2Slave` for an FMI 2.0 FMU, :class:`~fmpy.fmi3.FMU3Slave` for FMI 3.0; both
   may be mixed in one system), ``setupExperiment(start)`` (FMI 3.0: the start time of
   ``fmi3EnterInitializationMode``) without a stop time (the sampled components take one more sample
   at the stop time, below).
2. Apply parameters: every binding of the SSD in order, then each selected parameter set
   (``resources/<set>.<Component>.ssv``), then explicit overrides; a later value wins.
3. Initialise with output propagation: enter initialisation mode, then repeatedly, in the
   topological order of all connections, set each component's inputs from the connected outputs
   and read its outputs, until no output changes (a fixed point; at most
   :data:`MAX_INITIALISATION_SWEEPS` sweeps), then exit initialisation mode.
4. Step ``k = 0 .. N-1`` at ``t_k = start + k h`` (integer step counting, never ``t += h``), with
   ``N = round((stop - start) / h)``; the stop time must be a multiple of ``h``.
5. Optionally pause at a communication point ``t_K`` (``run(pause_at=K)``) and save the whole co-simulation
   there; another co-simulation of the archive then resumes from that snapshot (``run(resume=snapshot)``,
   :mod:`quav_ftc.cosim.snapshot`): the forks of a run.

Evaluation order
----------------
A component the SSD's system annotation ``org.quav-ftc.sampled-components`` names
(:attr:`~quav_ftc.cosim.system.ComponentDescription.sampled`) is *sampled*: ``doStep(t, h)``
reads its inputs at ``t`` and its outputs afterwards are the values it holds over ``[t, t + h)``
(the FaultTolerantController). Any other component is *continuous*: its outputs after
``doStep(t, h)`` are the values at ``t + h`` (Scenario, QuadrotorPlant). FMI 2.0 has no attribute
for this distinction, hence the annotation.

An FMI 3.0 component with periodic input clocks (:mod:`quav_ftc.cosim.clocks`) says so itself: it
is sampled, annotated or not. It is instantiated with ``eventModeUsed``; at each communication
point ``t_k`` at which its clocks tick (interval and shift read from the FMU after initialisation,
whole numbers of steps), the master enters its event mode, sets its inputs (an FMU with input
clocks gets its inputs only at its ticks), activates every input clock (``fmi3SetClock``), calls
``fmi3UpdateDiscreteStates`` until no discrete state needs an update, and returns it to step mode
before ``fmi3DoStep(t_k, h)``; its outputs change only at ticks. The first tick at the start time
runs in the event mode ``fmi3ExitInitializationMode`` leaves it in.

- ``gauss-seidel`` (default): the components step in an order in which every sampled component
  comes before the components it feeds (a topological order of the connections out of sampled
  components; ties in SSD order). A sampled component's outputs are passed on as soon as it has
  stepped, a continuous component's only at the end of the macro step. Every component therefore
  integrates ``[t_k, t_k+1)`` with its continuous inputs sampled at ``t_k`` and the sampled
  components' responses to them: the true sampled-data loop, no extra delay. For this system the
  order is Scenario, Controller, Plant.
- ``jacobi``: every component steps on the values of ``t_k`` and all outputs are passed on at the
  end of the macro step, so every link out of a sampled component gets one step of delay.

Row ``k`` of the recorded outputs holds what was in effect over ``[t_k, t_k+1)``: continuous outputs
at ``t_k`` and the sampled outputs the consumers used. The last row (``t_N``) holds the continuous
outputs at ``t_N``; under Gauss-Seidel the sampled components step once more from ``t_N`` so that it
also holds their response to them (the rows of :func:`quav_ftc.core.simulator.simulate`).

A component that returns fmi2Discard/fmi2Error/fmi2Fatal (fmi3 alike) ends the run: the rows stop before the
failing step, ``status`` is ``"failed"`` and ``message`` holds the component's last log line.
"""

from __future__ import annotations

import ctypes
import shutil
import tempfile
import time as _time
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from quav_ftc.cosim.clocks import clock_schedule
from quav_ftc.cosim.components import FMI_VERSIONS, Component, value_references
from quav_ftc.cosim.snapshot import restore_snapshot
from quav_ftc.cosim.system import (
    Parameter,
    ParameterBinding,
    SystemDescription,
    read_system,
)
from quav_ftc.cosim.values import typed_text
from quav_ftc.limits import available_memory

ALGORITHMS = ("gauss-seidel", "jacobi")
MAX_INITIALISATION_SWEEPS = 20
#: Progress callbacks per run.
PROGRESS_UPDATES = 100
#: Bytes per recorded value (float64): the record is ``(steps + 1) x outputs`` of them, refused when it does
#: not fit in the machine's available memory (:func:`quav_ftc.errors.available_memory`).
BYTES_PER_VALUE = 8


@dataclass
class CoSimulationRun:
    """The recorded outputs of one run.

    Attributes
    ----------
    t : ndarray (R,)
        ``start + k h``.
    names : list of str
        ``Component.variable`` of each column of ``values``: every Real output of every component.
    values : ndarray (R, len(names))
    status : {"ok", "failed"}
    message : str
    meta : dict
        Algorithm, order, step size, parameter sets, wall time of the step loop.
    """

    t: np.ndarray
    names: list
    values: np.ndarray
    status: str = "ok"
    message: str = ""
    meta: dict = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        try:
            return self.values[:, self.names.index(name)]
        except ValueError:
            raise KeyError(f"no output {name!r} in the run (outputs: {', '.join(self.names)})") from None


def _topological(names: list, edges: set, what: str) -> list:
    """Kahn's algorithm over ``edges`` (pairs ``(a, b)``: a before b), ties in ``names`` order."""
    order, remaining = [], list(names)
    while remaining:
        ready = [n for n in remaining if not any(a in remaining and b == n for a, b in edges)]
        if not ready:
            raise ValueError(f"{what}: the components {', '.join(remaining)} form a loop of sampled "
                             "components (an algebraic loop within one communication step)")
        order.append(ready[0])
        remaining.remove(ready[0])
    return order


def evaluation_order(system: SystemDescription, sampled: dict) -> list:
    """Gauss-Seidel order: each sampled component before the components it feeds (module docstring)."""
    names = [c.name for c in system.components]
    edges = {(c.start_element, c.end_element) for c in system.connections
             if sampled[c.start_element] and c.start_element != c.end_element}
    return _topological(names, edges, str(system.path))


def initialisation_order(system: SystemDescription) -> list:
    """Order of the initialisation sweeps: topological over all connections, loops broken in SSD order."""
    names = [c.name for c in system.components]
    edges = {(c.start_element, c.end_element) for c in system.connections}
    order, remaining = [], list(names)
    while remaining:
        ready = [n for n in remaining if not any(a in remaining and a != n and b == n for a, b in edges)]
        chosen = ready[0] if ready else remaining[0]
        order.append(chosen)
        remaining.remove(chosen)
    return order


class CoSimulation:
    """An .ssp set up for running (module docstring). Use as a context manager, or call :meth:`close`.

    Parameters
    ----------
    ssp : str or Path
        The .ssp archive.
    parameter_sets : sequence of str
        Extra parameter sets applied after the SSD's bindings, in order.
    overrides : dict, optional
        ``{"Component.variable": value}`` applied last (Real, Integer, Boolean or String by the
        variable's type).
    algorithm : {"gauss-seidel", "jacobi"}
    """

    def __init__(self, ssp, parameter_sets=(), overrides=None, algorithm: str = "gauss-seidel"):
        if algorithm not in ALGORITHMS:
            raise ValueError(f"algorithm must be one of {ALGORITHMS}, got {algorithm!r}")
        self.system = read_system(ssp)
        self.algorithm = algorithm
        self.parameter_sets = list(parameter_sets)
        selected = [self.system.parameter_set(name) for name in self.parameter_sets]
        by_component = _overrides_by_component(self.system, overrides or {})
        self._tmp = Path(tempfile.mkdtemp(prefix="quav-cosim-"))
        self.components: dict = {}
        self._labels: dict = {}
        #: The communication point K a run paused at (``run(pause_at=K)``), None otherwise.
        self.paused_at = None
        try:
            self._extract(self.system.path, self._tmp / "ssp", str(self.system.path))
            for description in self.system.components:
                fmu_path = self._tmp / "ssp" / description.source
                unzip = self._tmp / "fmus" / description.name
                label = self._labels[description.name] = f"{self.system.path}:{description.source}"
                self._extract(fmu_path, unzip, label)
                try:
                    component = Component(description.name, fmu_path, unzip, label=label, fmi_versions=FMI_VERSIONS)
                except RuntimeError as exc:  # the instantiation failed: the FMU's logged reason
                    raise ValueError(f"{label}: component {exc}") from None
                self.components[description.name] = component
                try:
                    component.setup_experiment(self.system.start_time)
                except RuntimeError as exc:
                    raise ValueError(f"{label}: component {exc}") from None
                for binding in description.bindings:
                    component.apply(binding)
                for chosen in selected:
                    if description.name in chosen:
                        component.apply(chosen[description.name])
                if description.name in by_component:
                    component.apply(by_component[description.name])
            self._wire()
        except BaseException:
            self.close()
            raise

    # ----------------------------------------------------------------------------------------
    # Set-up

    @staticmethod
    def _extract(archive: Path, into: Path, label: str) -> None:
        """Extract a zip archive (the .ssp, or an FMU in it); a broken one is a ValueError naming ``label``."""
        try:
            with zipfile.ZipFile(archive) as zf:
                zf.extractall(into)
        except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, zlib.error, NotImplementedError) as exc:
            raise ValueError(f"{label}: not a readable zip archive ({exc})") from None

    def _wire(self) -> None:
        system = self.system
        # a component with input clocks is sampled by its own declaration (module docstring)
        self.sampled = {c.name: c.sampled or bool(self.components[c.name].clocks) for c in system.components}
        self.order = evaluation_order(system, self.sampled)
        self.names, offsets = [], {}
        for description in system.components:
            component = self.components[description.name]
            offsets[description.name] = len(self.names)
            self.names += [f"{description.name}.{name}" for name in component.real_outputs]
        self.buffer = (ctypes.c_double * max(1, len(self.names)))()
        self.buffer_np = np.ctypeslib.as_array(self.buffer)
        column = {name: i for i, name in enumerate(self.names)}
        driver = {(c.end_element, c.end_connector): f"{c.start_element}.{c.start_connector}"
                  for c in system.connections}
        self._plan = {}
        for description in system.components:
            component = self.components[description.name]
            where = f"{system.path}: connector of component {description.name}"
            for name in description.outputs:
                component.variable(name, "output", where)
            outputs = component.real_outputs
            out_vrs = value_references([component.variables[n].valueReference for n in outputs])
            out_ptr = ctypes.cast(ctypes.addressof(self.buffer) + 8 * offsets[description.name],
                                  ctypes.POINTER(ctypes.c_double))
            in_names = description.inputs
            in_vrs = value_references([component.variable(n, "input", where).valueReference for n in in_names])
            in_values = (ctypes.c_double * max(1, len(in_names)))()
            gather = np.array([column[driver[(description.name, n)]] for n in in_names], dtype=np.intp)
            # the counts as c_size_t: the component's FMI calls take ctypes arguments only (components.py);
            # the argument tuples of the set and get calls are built once (no set call without inputs, no
            # get call without outputs: None)
            n_in, n_out = ctypes.c_size_t(len(in_names)), ctypes.c_size_t(len(outputs))
            self._plan[description.name] = (
                component, gather, np.ctypeslib.as_array(in_values)[:len(in_names)],
                component.value_arguments(in_vrs, n_in, in_values) if in_names else None,
                component.value_arguments(out_vrs, n_out, out_ptr) if outputs else None,
            )

    def _exchange_inputs(self, name: str) -> int:
        component, gather, in_np, set_args, _ = self._plan[name]
        if set_args is None:
            return 0
        self.buffer_np.take(gather, out=in_np, mode="clip")
        return component.set_real(*set_args)

    def _read_outputs(self, name: str) -> int:
        component, *_, get_args = self._plan[name]
        return component.get_real(*get_args) if get_args is not None else 0

    def initialise(self) -> int:
        """Initialisation with output propagation (module docstring); returns the sweeps it took.

        Raises
        ------
        ValueError
            A component refused its parameters or initial inputs (its log line in the message).
        """
        try:
            return self._initialise()
        except RuntimeError as exc:
            raise ValueError(f"{self.system.path}: initialisation failed: {exc}") from None

    def _initialise(self) -> int:
        for component in self.components.values():
            component.enter_initialization()
        order = initialisation_order(self.system)
        for name in order:
            component = self.components[name]
            component.check(self._read_outputs(name), f"{component.get_call} (initialisation)")
        for sweep in range(1, MAX_INITIALISATION_SWEEPS + 1):
            before = self.buffer_np.copy()
            for name in order:
                component = self.components[name]
                component.check(self._exchange_inputs(name), f"{component.set_call} (initialisation)")
                component.check(self._read_outputs(name), f"{component.get_call} (initialisation)")
            if np.array_equal(before, self.buffer_np, equal_nan=True):
                break
        else:
            worst = int(np.nanargmax(np.abs(self.buffer_np - before)))
            raise RuntimeError(f"{self.system.path}: initialisation did not reach consistent outputs in "
                               f"{MAX_INITIALISATION_SWEEPS} sweeps ({self.names[worst]} still changes)")
        for component in self.components.values():
            component.exit_initialization()
        for name in order:
            component = self.components[name]
            component.check(self._read_outputs(name), f"{component.get_call} (after initialisation)")
        return sweep

    # ----------------------------------------------------------------------------------------
    # Running

    def run(self, stop_time: float | None = None, step_size: float | None = None, progress=None, *,
            pause_at: int | None = None, resume=None) -> CoSimulationRun:
        """Initialise and run to ``stop_time`` with communication step ``step_size``.

        Parameters
        ----------
        stop_time, step_size : float, optional
            Default: the SSD's DefaultExperiment stop time and step-size annotation.
        progress : callable, optional
            ``progress(steps_done, steps_total)``, about :data:`PROGRESS_UPDATES` times.
        pause_at : int, optional
            Stop at the communication point ``t_K`` of ``K = pause_at`` (``0 < K < N``) before stepping from it:
            the run holds rows ``0 .. K-1`` and the FMUs stay at ``t_K`` for
            :func:`quav_ftc.cosim.snapshot.take_snapshot` (:attr:`paused_at` is then K).
        resume : quav_ftc.cosim.snapshot.Snapshot, optional
            Continue the snapshot's run from its communication point instead of stepping from the start time
            (:func:`quav_ftc.cosim.snapshot.restore_snapshot`, after this co-simulation's own initialisation);
            the run holds the snapshot's rows, then this one's.

        Returns
        -------
        CoSimulationRun
        """
        start = self.system.start_time
        stop = self.system.stop_time if stop_time is None else float(stop_time)
        h = self.system.step_size if step_size is None else float(step_size)
        if stop is None or h is None:
            raise ValueError(f"{self.system.path}: no stop time / step size given and none in the SSD's "
                             "DefaultExperiment")
        steps = int(round((stop - start) / h))
        if not (h > 0 and steps >= 1 and abs(start + steps * h - stop) <= 1e-9 * max(1.0, abs(stop))):
            raise ValueError(f"{self.system.path}: stop time {stop!r} must be start time {start!r} plus a positive "
                             f"whole number of steps of {h!r} s")
        last = steps if pause_at is None else int(pause_at)
        if pause_at is not None and not 0 < last < steps:
            raise ValueError(f"{self.system.path}: pause_at={pause_at!r} is not a communication point inside the run "
                             f"(1 .. {steps - 1})")
        self._check_memory(steps, stop, h)
        sweeps = self.initialise()
        record = np.empty((last + 1, len(self.names)))
        gauss_seidel = self.algorithm == "gauss-seidel"
        t_c, h_c = ctypes.c_double(), ctypes.c_double(h)
        schedules = self._clock_schedules(h)
        first = 0
        if resume is not None:
            first = restore_snapshot(self, resume, h, steps, schedules)
            if first >= last:
                raise ValueError(f"{self.system.path}: pause_at={last} is not after the snapshot's step {first}")
            record[:first] = resume.rows
        self.paused_at = None
        # One flat tuple per component, unpacked in the loop: no per-step object creation. The FMI calls
        # take prebuilt argument tuples (Component.value_arguments / step_arguments; None: no inputs or no
        # outputs); t and h go to the step call as the c_doubles t_c and h_c, read at each call
        stepping = []
        for name in self.order:
            component, gather, in_np, set_args, get_args = self._plan[name]
            now = gauss_seidel and self.sampled[name] and get_args is not None
            stepping.append((component, gather, in_np, component.set_real, set_args, component.do_step,
                             component.step_arguments(t_c, h_c), component.get_real, get_args, now, component.fmi3,
                             schedules.get(name)))
        late = [(e[0], e[7], e[8]) for e in stepping if not e[9] and e[8] is not None]
        # the bound method: numpy's np.take function adds microseconds of dispatch per call;
        # mode="clip" avoids the buffered copy of the bounds-checking default (indices are valid)
        buffer_np, take = self.buffer_np, self.buffer_np.take
        every = max(1, steps // PROGRESS_UPDATES)
        status, message, rows = "ok", "", steps + 1
        started = _time.perf_counter()
        k = first
        try:
            for k in range(first, last):
                t = t_c.value = start + k * h
                for (component, gather, in_np, set_real, set_args, do_step, step_args, get_real, get_args, now, fmi3,
                     clock) in stepping:
                    if clock is None:
                        if set_args is not None:
                            take(gather, out=in_np, mode="clip")
                            if set_real(*set_args) > 1:
                                raise _StepFailed(component, component.set_call, t)
                    elif clock.ticks(k):
                        if set_args is not None:
                            take(gather, out=in_np, mode="clip")
                        failed = component.tick(set_args)
                        if failed:
                            raise _StepFailed(component, failed, t)
                    if do_step(*step_args) > 1:
                        raise _StepFailed(component, component.step_call, t)
                    if fmi3:
                        failed = component.step_request()
                        if failed:
                            raise _StepFailed(component, failed, t)
                    if now and get_real(*get_args) > 1:
                        raise _StepFailed(component, component.get_call, t)
                record[k] = buffer_np
                for component, get_real, get_args in late:
                    if get_real(*get_args) > 1:
                        raise _StepFailed(component, component.get_call, t)
                if progress is not None and k % every == 0:
                    progress(k + 1, steps)
            k = last
            if last < steps:  # paused at t_K: the FMUs wait there for a snapshot
                rows, self.paused_at = last, last
            else:
                t = t_c.value = start + steps * h
                for (component, gather, in_np, set_real, set_args, do_step, step_args, get_real, get_args, now,
                     fmi3, clock) in stepping:
                    if not now:
                        continue
                    if clock is None:
                        if set_args is not None:
                            take(gather, out=in_np, mode="clip")
                            if set_real(*set_args) > 1:
                                raise _StepFailed(component, component.set_call, t)
                        if do_step(*step_args) > 1 or get_real(*get_args) > 1:
                            raise _StepFailed(component, component.step_call, t)
                    elif clock.ticks(steps):  # a clocked component's sample at t_N is its tick there, no step
                        if set_args is not None:
                            take(gather, out=in_np, mode="clip")
                        failed = component.tick(set_args)
                        if failed or get_real(*get_args) > 1:
                            raise _StepFailed(component, failed or component.get_call, t)
                record[steps] = buffer_np
                if progress is not None:
                    progress(steps, steps)
        except _StepFailed as failure:
            status, message, rows = "failed", str(failure), k
        wall = _time.perf_counter() - started
        return CoSimulationRun(
            t=start + np.arange(rows) * h, names=list(self.names), values=record[:rows], status=status, message=message,
            meta={"ssp": str(self.system.path), "algorithm": self.algorithm, "order": list(self.order),
                  "sampled": [n for n in self.order if self.sampled[n]], "step_size": h, "stop_time": stop,
                  "steps": steps, "parameter_sets": list(self.parameter_sets), "initialisation_sweeps": sweeps,
                  "clocks": {n: {"interval": c.interval, "shift": c.shift} for n, c in schedules.items()},
                  "fmi_versions": {n: c.model.fmiVersion for n, c in self.components.items()}, "wall_time_s": wall,
                  **({"resumed_at": first} if resume is not None else {}),
                  **({"paused_at": last} if last < steps else {})},
        )

    def _clock_schedules(self, h: float) -> dict:
        """``{component: ClockSchedule}`` of every component with input clocks, at step ``h`` (after initialisation).

        A component whose clocks do not tick at the start time leaves the event mode of its initialisation here.
        """
        schedules = {}
        for name, component in self.components.items():
            if not component.clocks:
                continue
            schedule = component.schedule = clock_schedule(component, h, self._labels[name])
            if not schedule.ticks(0):
                failed = component.leave_event_mode()
                if failed:
                    raise ValueError(f"{self._labels[name]}: component {name}: {failed} failed after initialisation: "
                                     f"{component.last_log()}")
            schedules[name] = schedule
        return schedules

    def _check_memory(self, steps: int, stop: float, h: float) -> None:
        """Refuse, before any work, a run whose record (and time column) does not fit in the available memory."""
        need = (steps + 1) * (len(self.names) + 1) * BYTES_PER_VALUE
        available = available_memory()
        if need > available:
            raise ValueError(f"{self.system.path}: stop time {stop!r} s at a step of {h!r} s is {steps + 1} rows of "
                             f"{len(self.names)} outputs, about {need / 2**30:.3g} GiB, more than the "
                             f"{available / 2**30:.1f} GiB of memory available; shorten the run or lengthen the step")

    def close(self) -> None:
        """Free every instance and remove the extracted files."""
        for component in getattr(self, "components", {}).values():
            component.free()
        self.components = {}
        shutil.rmtree(getattr(self, "_tmp", ""), ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _StepFailed(Exception):
    def __init__(self, component, call: str, t: float):
        super().__init__(f"{component.name}: {call} at t={t:.6g} s failed: {component.last_log()}")


def _overrides_by_component(system: SystemDescription, overrides: dict) -> dict:
    """``{"Comp.var": value}`` -> ``{Comp: ParameterBinding}`` (the type is resolved when applied)."""
    grouped: dict = {}
    for key, value in overrides.items():
        component, _, variable = key.partition(".")
        system.component(component)
        kind, text = typed_text(value if isinstance(value, (bool, int, float)) else str(value))
        grouped.setdefault(component, []).append(Parameter(variable, kind, text))
    return {c: ParameterBinding("override", tuple(ps)) for c, ps in grouped.items()}
