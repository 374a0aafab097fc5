"""The reference simulator: the sampled-data closed loop, and a solve_ivp replay as ground truth.

:func:`simulate` runs controller and plant on the sample grid ``t_k = k dt``, k = 0 .. N-1
(N = round(duration/dt) + 1, so the last sample is at ``duration``):

1. the controller reads the measured state (``x_k``, or what the scenario's sensor faults and noise
   make of it, :mod:`quav_ftc.core.sensors`) and the reference ``r(t_k)``;
2. its output ``u_k`` and the scenario's ``rho(t_k)``, ``F(t_k)`` are zero-order held over
   ``[t_k, t_k+1)``: the effectiveness and the disturbance are sampled too, exactly as an FMU
   co-simulation with a 1 ms communication step sees them;
3. the plant advances with ``Preset.plant_substeps`` classical RK4 steps.

Row k of the result holds ``x_k``, ``u_k``, the estimates the controller used at ``t_k`` and the
true total disturbance at ``t_k`` (:func:`~quav_ftc.core.plant.total_disturbance` with ``u_k``).

With the ``rotors`` coupling the plant is :class:`~quav_ftc.core.rotors.RotorPlant`: the controller's
inputs are allocated to four rotors and the scenario's ``rotor_trace`` (per-rotor faults) is held
over each sample in place of the channel effectiveness (recorded as given, unused by that plant);
the result's ``rotor_thrust`` holds the four applied rotor thrusts at each sample.

The sample time is the scenario's ``sample_time`` when it has one, else the preset's.
A non-finite or absurd state (:data:`DIVERGENCE_LIMITS`) or a failure inside the controller ends
the run with ``status = "diverged"``, a reason in ``message`` and arrays that stop at the last good
sample; :func:`simulate` never raises for a diverging run.
"""

from __future__ import annotations

import dataclasses
import math
import time
from array import array

import numpy as np
from scipy.integrate import solve_ivp

from quav_ftc.core.controllers import make_controller
from quav_ftc.core.plant import Plant
from quav_ftc.core.presets import Preset, get_preset
from quav_ftc.core.result import SimulationResult
from quav_ftc.core.rotors import HEALTHY_ROTOR_INPUTS, RotorPlant
from quav_ftc.core.sensors import Measurement
from quav_ftc.limits import available_memory

#: |position| [m], |angle| [rad], |velocity| [m/s], |angular rate| [rad/s] beyond which a run has diverged.
DIVERGENCE_LIMITS = (1e4, 1e3, 1e5, 1e5)


def _resolve_preset(preset) -> Preset:
    return get_preset(preset) if isinstance(preset, str) else preset


def _scenario_series(scenario, t: np.ndarray, known: dict | None = None):
    """Reference (N,4,3), effectiveness (N,6), disturbance (N,6) on the grid; vectorised if offered.

    ``known``: series already computed and checked for this grid (``"reference"``, ``"disturbance"``), taken
    as they are (the batched simulator's runs that share them).
    """
    known = known or {}
    if all(hasattr(scenario, name) for name in ("reference_trace", "effectiveness_trace", "disturbance_trace")):
        ref = known["reference"] if "reference" in known else np.asarray(scenario.reference_trace(t), dtype=float)
        rho = np.asarray(scenario.effectiveness_trace(t), dtype=float)
        dist = known["disturbance"] if "disturbance" in known else np.asarray(scenario.disturbance_trace(t),
                                                                             dtype=float)
    else:
        ref = np.array([scenario.reference(tk) for tk in t], dtype=float)
        rho = np.array([scenario.effectiveness(tk) for tk in t], dtype=float)
        dist = np.array([scenario.disturbance(tk) for tk in t], dtype=float)
    n = t.size
    series = (("reference", ref, (n, 4, 3)), ("effectiveness", rho, (n, 6)), ("disturbance", dist, (n, 6)))
    for name, arr, shape in series:
        if name in known:
            continue
        if arr.shape != shape:
            raise ValueError(f"scenario {name} has shape {arr.shape}, expected {shape}")
        if not np.all(np.isfinite(arr)):
            k = int(np.flatnonzero(~np.isfinite(arr.reshape(n, -1)).any(axis=1))[0])
            raise ValueError(f"scenario {name} is not finite at t={t[k]:g} s")
    bad = (rho < 0.0) | (rho > 1.0)
    if bad.any():
        k, i = np.argwhere(bad)[0]
        raise ValueError(f"scenario effectiveness rho[{i}] = {float(rho[k, i])!r} at t={t[k]:g} s is outside [0, 1]")
    return ref, rho, dist


_SMALLEST_LIMIT = min(DIVERGENCE_LIMITS)


def _rotor_series(scenario, t: np.ndarray, max_thrust: float) -> np.ndarray:
    """The rotor inputs (N, 8) on the grid: the scenario's ``rotor_trace`` if it has one, else healthy."""
    if not hasattr(scenario, "rotor_trace"):
        return np.tile(np.asarray(HEALTHY_ROTOR_INPUTS, dtype=float), (t.size, 1))
    if hasattr(scenario, "rotor_faults"):
        scenario.rotor_faults.check_thrust(max_thrust)
    series = np.asarray(scenario.rotor_trace(t), dtype=float)
    if series.shape != (t.size, 8) or not np.all(np.isfinite(series)):
        raise ValueError(f"scenario rotor inputs must be finite, shape ({t.size}, 8), got shape {series.shape}")
    return series


def _divergence_reason(x) -> str:
    # Fast path: finite (a NaN makes the sum NaN, an inf makes the max inf) and below every limit.
    total = sum(x)
    if total == total and max(map(abs, x)) < _SMALLEST_LIMIT:
        return ""
    lp, la, lv, lw = DIVERGENCE_LIMITS
    if not all(math.isfinite(v) for v in x):
        return "non-finite state"
    if max(abs(x[0]), abs(x[1]), abs(x[2])) > lp:
        return f"|position| > {lp:g} m"
    if max(abs(x[3]), abs(x[4]), abs(x[5])) > la:
        return f"|angle| > {la:g} rad"
    if max(abs(x[6]), abs(x[7]), abs(x[8])) > lv:
        return f"|velocity| > {lv:g} m/s"
    if max(abs(x[9]), abs(x[10]), abs(x[11])) > lw:
        return f"|angular rate| > {lw:g} rad/s"
    return ""


def _rows(buffer: array, m: int, width: int) -> np.ndarray:
    """The first ``m`` rows of ``width`` doubles of a recording buffer, as a numpy view (no copy)."""
    if m == 0:
        return np.empty((0, width))
    return np.frombuffer(buffer, count=m * width).reshape(m, width)


#: Memory a run holds per sample [bytes]: 1.8 kB measured for 10 s and 50 s runs at 1 ms (the
#: scenario's tables, the flat lists the loop slices, the recorded arrays and the result); stated
#: with margin.
BYTES_PER_SAMPLE = 2048


def run_memory(scenario, preset) -> float:
    """The memory [bytes] :func:`simulate` needs for ``scenario``: its samples times :data:`BYTES_PER_SAMPLE`."""
    preset = _resolve_preset(preset)
    dt = float(getattr(scenario, "sample_time", None) or preset.sample_time)
    return (float(scenario.duration) / dt + 1.0) * BYTES_PER_SAMPLE


def check_memory(need: float, what: str, runs: int = 1) -> None:
    """Refuse, before any work, ``runs`` runs of ``need`` bytes each that this machine cannot hold.

    Raises
    ------
    ValueError
        Naming ``what``, the need and what the machine has.
    """
    available = available_memory()
    if not math.isfinite(need) or need * runs > available:
        raise ValueError(f"{what}: {runs} run(s) of about {need / 2**30:.3g} GiB each (the samples of the "
                         f"duration at the sample time) do not fit in the {available / 2**30:.1f} GiB of memory "
                         "this machine has available; shorten the duration or raise the sample time")


def resolve_timing(scenario, preset) -> tuple:
    """``(preset, dt, n)`` of a run: the preset (resolved from its name) with the sample time ``dt`` that wins
    (the scenario's, else the preset's), and the number of samples ``n``.

    Raises
    ------
    ValueError
        An unknown preset, or a duration shorter than the sample time.
    """
    preset = _resolve_preset(preset)
    dt = float(getattr(scenario, "sample_time", None) or preset.sample_time)
    if dt != preset.sample_time:
        preset = dataclasses.replace(preset, sample_time=dt)
    duration = float(scenario.duration)
    if not (math.isfinite(duration) and duration >= dt):
        raise ValueError(f"scenario duration {duration!r} must be >= the sample time {dt!r}")
    return preset, dt, int(round(duration / dt)) + 1


def simulate(scenario, preset, controller_name: str, *, progress=None, controller=None) -> SimulationResult:
    """Run one closed-loop scenario (module docstring).

    Parameters
    ----------
    scenario
        Object with ``duration``, ``sample_time`` (optional), ``initial_state`` (12,),
        ``reference(t)`` (4, 3), ``effectiveness(t)`` (6,), ``disturbance(t)`` (6,); the
        vectorised ``*_trace(t_array)`` variants are used when present.
    preset : Preset or str
        Plant, coupling, gains and discretisation (:func:`~quav_ftc.core.presets.get_preset`).
    controller_name : {"adrc", "cc1", "cc2"}
    progress : callable, optional
        Called as ``progress(samples_done, samples_total)`` about a hundred times per run.
    controller : Controller, optional
        The controller to run (``make_controller(controller_name, preset)`` by default; it is reset here).
        Afterwards it holds its state after the last sample: how a batch's fork continues a run
        (:mod:`quav_ftc.core.batch_simulator`).

    Returns
    -------
    SimulationResult
        ``meta`` holds preset, controller, scenario name, sample time, plant sub-steps, coupling,
        wall time and the number of samples.

    Raises
    ------
    ValueError
        A bad scenario, or one whose samples do not fit in this machine's memory (:func:`check_memory`).
    """
    preset, dt, n = resolve_timing(scenario, preset)
    check_memory(run_memory(scenario, preset), f"scenario {getattr(scenario, 'name', '?')}")
    t = np.arange(n) * dt
    ref, rho, dist = _scenario_series(scenario, t)
    x0 = np.asarray(scenario.initial_state, dtype=float).reshape(-1)
    if x0.size != 12 or not np.all(np.isfinite(x0)):
        raise ValueError(f"scenario initial_state must be 12 finite numbers, got {scenario.initial_state!r}")

    rotor_plant = preset.coupling == "rotors"
    plant = RotorPlant(preset.plant, preset.rotors) if rotor_plant else Plant(preset.plant, preset.coupling)
    sensors = getattr(scenario, "sensors", None)
    measurement = Measurement(sensors, t, dt) if sensors is not None and sensors.faults else None
    controller = make_controller(controller_name, preset) if controller is None else controller
    measured0 = None if measurement is None else measurement.measure(0, x0.tolist())
    controller.reset(x0 if measurement is None else measured0)
    substeps = preset.plant_substeps
    # What the plant takes per sample besides u and F: the channel effectiveness (6), or the rotor inputs (8).
    plant_rho, rho_width = rho, 6
    if rotor_plant:
        plant_rho, rho_width = _rotor_series(scenario, t, preset.rotors.max_thrust), 8
    thrusts = array("d")

    # The tables as flat lists, sliced per sample: ``tolist()`` of the (n, 4, 3) and (n, 6) arrays
    # would make 300 000 small lists up front, and scanning those kept the garbage collector busy
    # for about a tenth of a 50 s run; seven slices per sample cost a tenth of that.
    ref_flat, rho_flat, dist_flat = ref.reshape(-1).tolist(), plant_rho.reshape(-1).tolist(), dist.reshape(-1).tolist()
    # Recorded into flat arrays of doubles, viewed as numpy arrays at the end without a copy:
    # per-sample tuples/lists would each be a container the cyclic garbage collector keeps
    # scanning as the run grows (about 15 % of a 50 s run), and converting Python lists to numpy
    # took another 10 %.
    states, controls, attitude_refs, esos, feds, accelerations = (array("d") for _ in range(6))
    x = tuple(x0.tolist())
    status, message = "ok", ""
    report_every = max(1, n // 100)
    step = controller.step
    advance = plant.advance_fast_with_accelerations
    started = time.perf_counter()
    for k in range(n):
        reason = _divergence_reason(x)
        if reason:
            status, message = "diverged", f"{reason} at t={t[k]:.6g} s"
            break
        r = ref_flat[12 * k: 12 * k + 12]
        # The measurement of sample 0 was taken for the reset; the controller's first sample sees the same.
        measured = x if measurement is None else (measurement.measure(k, x) if k else measured0)
        try:
            u, theta_d, phi_d, eso, fed = step(measured, (r[0:3], r[3:6], r[6:9], r[9:12]))
        except (ArithmeticError, ValueError) as exc:
            status, message = "diverged", f"controller failed at t={t[k]:.6g} s: {exc}"
            break
        if not math.isfinite(sum(u) + sum(eso)):
            status, message = "diverged", f"non-finite controller output at t={t[k]:.6g} s"
            break
        states.extend(x)
        controls.extend(u)
        attitude_refs.extend((theta_d, phi_d))
        esos.extend(eso)
        feds.extend(fed)
        rho_k, dist_k = rho_flat[rho_width * k: rho_width * k + rho_width], dist_flat[6 * k: 6 * k + 6]
        try:
            if rotor_plant:
                thrusts.extend(plant.held_thrust(u, rho_k))
            if k + 1 < n:
                x_next, acc = advance(x, u, rho_k, dist_k, dt, substeps)
            elif rotor_plant:
                acc = plant.accelerations_now(x, u, rho_k, dist_k)
            else:
                drive, thrust = plant.held_drive(u, rho_k, dist_k)
                acc = plant.accelerations_fast(x, drive, thrust)
        except ArithmeticError as exc:
            status, message = "diverged", f"plant integration failed after t={t[k]:.6g} s: {exc}"
            break
        accelerations.extend(acc)
        if k + 1 < n:
            x = x_next
        if progress is not None and (k % report_every == 0 or k == n - 1):
            progress(k + 1, n)
    wall = time.perf_counter() - started

    # A failure inside the plant step leaves sample k without its acceleration: stop before it.
    m = len(accelerations) // 6
    extra = {"rotor_thrust": _rows(thrusts, m, 4).copy()} if rotor_plant else {}
    state = _rows(states, m, 12)
    control = _rows(controls, m, 7)
    fed = _rows(feds, m, 6)
    # Desired values per channel: X_d, Y_d, Z_d and psi_d from the scenario, theta_d, phi_d from the AISC.
    reference = np.empty((m, 6))
    reference[:, [0, 1, 2, 5]] = ref[:m, :, 0]
    reference[:, 3:5] = _rows(attitude_refs, m, 2)
    # The true total disturbance: actual acceleration at t_k minus B0 * (what the ESO was fed).
    truth = _rows(accelerations, m, 6) - controller.eso_gains * fed
    return SimulationResult(
        t=t[:m].copy(),
        state=state,
        reference=reference,
        control=control,
        effectiveness=rho[:m].copy(),
        disturbance=dist[:m].copy(),
        eso=_rows(esos, m, 18).reshape(m, 6, 3),
        total_disturbance=truth,
        status=status,
        message=message,
        **extra,
        meta={
            "preset": preset.name,
            "controller": controller_name,
            "scenario": getattr(scenario, "name", ""),
            "sample_time": dt,
            "plant_substeps": substeps,
            "coupling": preset.coupling,
            "feedback_discretisation": preset.feedback_discretisation,
            "closure": preset.closure,
            "samples": m,
            "wall_time_s": wall,
        },
    )


def simulate_continuous_plant(result: SimulationResult, preset, *, rtol: float = 1e-11, atol: float = 1e-12,
                              method: str = "DOP853") -> np.ndarray:
    """Replay a run's zero-order-held inputs through the plant with a tight-tolerance ``solve_ivp``.

    Each sample interval is integrated separately (the held inputs jump at the sample instants),
    starting from the previous interval's end, from ``result.state[0]``.

    Parameters
    ----------
    result : SimulationResult
        A run of :func:`simulate` (its ``control``, ``effectiveness``, ``disturbance`` rows).
    preset : Preset or str
        The preset the run used (plant parameters and coupling).
    rtol, atol : float
        Tolerances of ``solve_ivp``.
    method : str
        ``solve_ivp`` method.

    Returns
    -------
    numpy.ndarray (N, 12)
        The ground-truth state at the run's sample times.
    """
    preset = _resolve_preset(preset)
    plant = Plant(preset.plant, preset.coupling)
    t = result.t
    out = np.empty((t.size, 12))
    x = np.array(result.state[0], dtype=float)
    out[0] = x
    for k in range(t.size - 1):
        drive, thrust = plant.held_drive(result.control[k].tolist(), result.effectiveness[k].tolist(),
                                     result.disturbance[k].tolist())

        def rhs(_t, y, drive=drive, thrust=thrust):
            return np.concatenate([y[6:], plant.accelerations_fast(y, drive, thrust)])

        sol = solve_ivp(rhs, (t[k], t[k + 1]), x, method=method, rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed on [{t[k]}, {t[k + 1]}]: {sol.message}")
        x = sol.y[:, -1]
        out[k + 1] = x
    return out
