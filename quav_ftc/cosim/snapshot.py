"""Save and restore a whole co-simulation at a communication point (forks of a run).

A :class:`Snapshot` is what the master needs to go on from ``t_K = start + K h`` as if it had stepped
there itself: each FMU's state, serialized by the FMU's own call (``fmi2GetFMUstate`` +
``fmi2SerializeFMUstate``; FMI 3.0 ``fmi3GetFMUState`` + ``fmi3SerializeFMUState``), and the master's
own state: the step index K, the step size and algorithm, the output buffer at the top of step K
(continuous outputs at ``t_K``, the sampled components' outputs of step K-1), the rows ``0 .. K-1``
recorded so far, each FMI 3.0 component's event-mode flag and clock schedule. libcosim saves and
restores a whole execution the same way (its issue #757, PR #785: every slave's serialized state
plus the execution's own; its PR #777 found that the master's value caches belong to it, as the
output buffer does here).

:func:`take_snapshot` takes it from a co-simulation paused by ``CoSimulation.run(pause_at=K)``;
``CoSimulation.run(resume=snapshot)`` continues it in another co-simulation of the same archive
(:func:`restore_snapshot`, called there after that co-simulation's own initialisation), which may
have been given other parameters. Per component, by its parameters (every value the master applied:
SSD bindings, parameter sets, overrides):

- the same parameters as in the snapshot: its serialized state is deserialized and set into it
  (``fmi2DeSerializeFMUstate`` + ``fmi2SetFMUstate``);
- other parameters: its state cannot come from the snapshot (an FMU state holds the parameters fixed
  at initialisation, e.g. the Scenario FMU's ``scenario_json``), so it is advanced alone from the
  start time over steps ``0 .. K-1`` with its own parameters: the calls the step loop makes to it
  (``doStep(t_k, h)``, then reading its outputs). That is the same trajectory only if nothing else
  reaches it: it must have no input connection in the SSD, be continuous (not sampled) and have no
  input clocks; otherwise the restore is refused. The caller decides that the outputs before ``t_K``
  are the same as the prefix's (e.g. :mod:`quav_ftc.core.forks`); the master does not compare them.

Refused with a ValueError naming the component: an FMU that cannot serialize its state
(``canGetAndSetFMUstate`` or ``canSerializeFMUstate`` false) that would have to be saved or restored,
a component whose parameters differ but that cannot be advanced alone (above), an FMU call that
fails; and a snapshot of another system (another SSD, another FMU by GUID or FMI version, another
algorithm or step size) or not before the run's stop time.
"""

from __future__ import annotations

import ctypes
import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Snapshot:
    """A co-simulation at a communication point (module docstring).

    Attributes
    ----------
    system : str
        Digest of the system: its SSD and each component's name, FMI version and GUID (:func:`system_digest`).
    algorithm : str
        The master's algorithm (``gauss-seidel`` or ``jacobi``).
    step_size : float
        The communication step ``h`` [s].
    step : int
        K: steps ``0 .. K-1`` are done, the FMUs are at ``t_K``.
    buffer : numpy.ndarray
        The master's output buffer at the top of step K (one value per recorded output).
    rows : numpy.ndarray
        The recorded rows ``0 .. K-1`` (shared with the paused run's values, not copied).
    states : dict
        ``{component: bytes}``: each FMU's serialized state.
    parameters : dict
        ``{component: {variable: value text}}``: every parameter value the master applied to it.
    event_mode : dict
        ``{component: bool}``: an FMI 3.0 component is in event mode (False for FMI 2.0).
    clocks : dict
        ``{component: (interval, shift, period, offset)}`` of each component with input clocks.
    sweeps : int
        The initialisation sweeps of the run the snapshot was taken from.
    """

    system: str
    algorithm: str
    step_size: float
    step: int
    buffer: np.ndarray
    rows: np.ndarray
    states: dict
    parameters: dict
    event_mode: dict
    clocks: dict
    sweeps: int

    @property
    def size(self) -> int:
        """The bytes of the FMU states."""
        return sum(len(state) for state in self.states.values())


def system_digest(cosim) -> str:
    """What identifies ``cosim``'s system for a snapshot: its SSD, and each component's name, FMI version and GUID."""
    digest = hashlib.sha256(Path(cosim._tmp, "ssp", "SystemStructure.ssd").read_bytes())
    for name, component in cosim.components.items():
        digest.update(f"\x00{name}\x00{component.model.fmiVersion}\x00{component.model.guid}".encode())
    return digest.hexdigest()


def _check_serializable(cosim, name: str, action: str) -> None:
    capabilities = cosim.components[name].model.coSimulation
    for flag in ("canGetAndSetFMUstate", "canSerializeFMUstate"):
        if not getattr(capabilities, flag):
            raise ValueError(f"{cosim._labels[name]}: component {name}: cannot {action} its state "
                             f"({flag.replace('FMUstate', 'FMUState') if cosim.components[name].fmi3 else flag} "
                             "is false)")


#: The FMU state calls by FMI version (FMI 2.0 spells FMUstate and DeSerialize, FMI 3.0 FMUState and Deserialize).
_STATE_CALLS = {
    False: {"get": "fmi2GetFMUstate", "serialize": "fmi2SerializeFMUstate", "deserialize": "fmi2DeSerializeFMUstate",
            "set": "fmi2SetFMUstate", "free": "fmi2FreeFMUstate"},
    True: {"get": "fmi3GetFMUState", "serialize": "fmi3SerializeFMUState", "deserialize": "fmi3DeserializeFMUState",
           "set": "fmi3SetFMUState", "free": "fmi3FreeFMUState"},
}


def _state_call(cosim, name: str, call: str, *arguments):
    """FMPy's method for the state ``call`` (a key of :data:`_STATE_CALLS`) of component ``name``; its failure
    (FMPy's FMICallException) as a ValueError with the FMU's log line."""
    component = cosim.components[name]
    function = _STATE_CALLS[component.fmi3][call]
    method = function[4].lower() + function[5:]  # fmi2DeSerializeFMUstate -> FMU2Slave.deSerializeFMUstate
    try:
        return getattr(component.fmu, method)(*arguments)
    except Exception as exc:  # FMICallException, or ctypes refusing the arguments
        raise ValueError(f"{cosim._labels[name]}: component {name}: {function} failed: {component.last_log()} "
                         f"({type(exc).__name__}: {exc})") from None


def take_snapshot(cosim, run) -> Snapshot:
    """The snapshot of ``cosim``, paused at ``run``'s last communication point by ``cosim.run(pause_at=K)``.

    Raises
    ------
    ValueError
        ``cosim`` is not paused where ``run`` ended (a run that failed, or one not paused), or a component
        cannot serialize its state (named), or its serialize call failed.
    """
    paused = run.meta.get("paused_at")
    if run.status != "ok" or paused is None or cosim.paused_at != paused:
        raise ValueError(f"{cosim.system.path}: no snapshot: the co-simulation is not paused where the run ended "
                         f"(run status {run.status!r}, paused at {paused!r}, co-simulation at {cosim.paused_at!r})")
    states = {}
    for name in cosim.components:
        _check_serializable(cosim, name, "save")
        state = _state_call(cosim, name, "get")
        try:
            states[name] = _state_call(cosim, name, "serialize", state)
        finally:
            _state_call(cosim, name, "free", state)
    schedules = {name: component.schedule for name, component in cosim.components.items() if component.clocks}
    return Snapshot(
        system=system_digest(cosim), algorithm=cosim.algorithm, step_size=run.meta["step_size"], step=paused,
        buffer=cosim.buffer_np.copy(), rows=run.values, states=states,
        parameters={name: dict(component.applied) for name, component in cosim.components.items()},
        event_mode={name: bool(getattr(component, "in_event_mode", False))
                    for name, component in cosim.components.items()},
        clocks={name: (s.interval, s.shift, s.period, s.offset) for name, s in schedules.items()},
        sweeps=run.meta["initialisation_sweeps"])


def restore_snapshot(cosim, snapshot: Snapshot, step_size: float, steps: int, schedules: dict) -> int:
    """Bring ``cosim`` (initialised, clocks scheduled) to the snapshot's communication point; returns K.

    Called by ``CoSimulation.run(resume=snapshot)``: ``step_size`` and ``steps`` are that run's, ``schedules``
    its clock schedules (module docstring for what is restored and what is advanced alone).

    Raises
    ------
    ValueError
        A snapshot of another system, algorithm or step size, or not before the run's end; a component that
        can neither be restored nor advanced alone (named); an FMU call that failed.
    """
    where = f"{cosim.system.path}: snapshot"
    if not isinstance(snapshot, Snapshot):
        raise ValueError(f"{where}: {type(snapshot).__name__} is not a Snapshot")
    if snapshot.system != system_digest(cosim):
        raise ValueError(f"{where}: taken from another system (another SSD or other FMUs); a snapshot restores only "
                         "into co-simulations of the same archive")
    if snapshot.algorithm != cosim.algorithm or snapshot.step_size != step_size:
        raise ValueError(f"{where}: taken with {snapshot.algorithm} at a step of {snapshot.step_size!r} s, this run "
                         f"is {cosim.algorithm} at {step_size!r} s")
    if not 0 < snapshot.step < steps:
        raise ValueError(f"{where}: taken at step {snapshot.step}, not inside this run of {steps} steps")
    if snapshot.buffer.shape != cosim.buffer_np.shape or snapshot.rows.shape != (snapshot.step, len(cosim.names)):
        raise ValueError(f"{where}: its buffer or rows do not match the {len(cosim.names)} outputs of the system")
    alone = [name for name, component in cosim.components.items()
             if component.applied != snapshot.parameters.get(name)]
    for name in alone:
        _check_alone(cosim, name)
    for name, component in cosim.components.items():
        if name in alone:
            continue
        _check_serializable(cosim, name, "restore")
        if component.clocks and snapshot.clocks.get(name) != _timing(schedules[name]):
            raise ValueError(f"{where}: component {name}: its clocks' schedule {_timing(schedules[name])} differs "
                             f"from the snapshot's {snapshot.clocks.get(name)}")
        _set_state(cosim, name, snapshot.states[name])
        if component.fmi3:
            component.in_event_mode = snapshot.event_mode[name]
    cosim.buffer_np[:] = snapshot.buffer
    for name in alone:  # their outputs in the buffer become their own (continuous: at t_K)
        _advance_alone(cosim, name, snapshot.step, step_size)
    return snapshot.step


def _timing(schedule) -> tuple:
    return (schedule.interval, schedule.shift, schedule.period, schedule.offset)


def _check_alone(cosim, name: str) -> None:
    """Refuse to advance component ``name`` alone unless nothing reaches it (module docstring)."""
    label = cosim._labels[name]
    feeding = sorted({c.start_element for c in cosim.system.connections if c.end_element == name})
    reason = (f"its inputs are connected to {', '.join(feeding)}" if feeding else
              "it is sampled" if cosim.sampled[name] else
              "it has input clocks" if cosim.components[name].clocks else "")
    if reason:
        raise ValueError(f"{label}: component {name}: its parameters differ from the snapshot's, so its state cannot "
                         f"be restored, and it cannot be advanced alone over the prefix: {reason}")


def _set_state(cosim, name: str, data: bytes) -> None:
    """Deserialize ``data`` into component ``name`` and set it (the FMU checks the bytes)."""
    state = _state_call(cosim, name, "deserialize", data)
    try:
        _state_call(cosim, name, "set", state)
    finally:
        _state_call(cosim, name, "free", state)


def _advance_alone(cosim, name: str, steps: int, step_size: float) -> None:
    """Steps ``0 .. steps-1`` of component ``name`` as the step loop makes them: ``doStep(t_k, h)``, outputs read.

    It has no inputs, so its trajectory is the step loop's (:func:`_check_alone`); its outputs land in its
    columns of the master's buffer.
    """
    component, *_, get_args = cosim._plan[name]
    start, label = cosim.system.start_time, cosim._labels[name]
    t_c, h_c = ctypes.c_double(), ctypes.c_double(step_size)
    step_args = component.step_arguments(t_c, h_c)
    do_step, get_real = component.do_step, component.get_real
    for k in range(steps):
        t = t_c.value = start + k * step_size
        failed = component.step_call if do_step(*step_args) > 1 else (component.step_request() if component.fmi3
                                                                         else "")
        if not failed and get_args is not None and get_real(*get_args) > 1:
            failed = component.get_call
        if failed:
            raise ValueError(f"{label}: component {name}: {failed} at t={t:.6g} s failed while advanced alone over "
                             f"the snapshot's prefix: {component.last_log()}")
