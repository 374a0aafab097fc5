"""The quadrotor SSP system: its installed description (ssp/) and its results as a SimulationResult.

System (``ssp/SystemStructure.ssd``, generated from the core by ``tools/ssp_generate.py``, which
documents the wiring and the parameter-set groups): components ``Scenario`` (Scenario.fmu),
``Controller`` (FaultTolerantController.fmu, annotated as sampled) and ``Plant``
(QuadrotorPlant.fmu); every connection joins two variables of the same name but the Plant's
``measured_<state>`` -> the Controller's ``<state>`` (docs/fmus.md).
The files are installed with the package as ``quav_ftc.ssp``; :func:`system_files` reads them.
"""

from __future__ import annotations

from importlib.resources import files

import numpy as np

from quav_ftc.core.plant import total_disturbance
from quav_ftc.core.result import SimulationResult
from quav_ftc.core.rotors import ROTOR_INPUT_NAMES, RotorPlant
from quav_ftc.core.vocabulary import CONTROL_NAMES, STATE_NAMES
from quav_ftc.fmus.build import CONTROLLER_FMU, PLANT_FMU, SCENARIO_FMU
from quav_ftc.fmus.interface import DISTURBANCE_NAMES, EFFECTIVENESS_NAMES, ESO_INPUT_NAMES, ESO_NAMES, MOTOR_NAMES

#: Component name -> FMU name, in the SSD's order.
COMPONENT_FMUS = {"Scenario": SCENARIO_FMU, "Controller": CONTROLLER_FMU, "Plant": PLANT_FMU}
#: The installed system description (the repository's ssp/).
SYSTEM_PACKAGE = "quav_ftc.ssp"


def system_files() -> dict:
    """``{path relative to ssp/: bytes}``: ``SystemStructure.ssd``, ``parameters/<set>.<Component>.ssv`` and the
    variants ``variants/<set>.ssd`` (one SSD per shipped set but ``default``, tools/ssp_generate.py)."""
    root = files(SYSTEM_PACKAGE)
    found = {"SystemStructure.ssd": (root / "SystemStructure.ssd").read_bytes()}
    for folder, suffix in (("parameters", ".ssv"), ("variants", ".ssd")):
        found.update({f"{folder}/{entry.name}": entry.read_bytes()
                      for entry in sorted((root / folder).iterdir(), key=lambda e: e.name)
                      if entry.name.endswith(suffix)})
    return found


def variant_names() -> list:
    """The sets with a variant SSD in the archive (``<set>.ssd`` in its root)."""
    return [name[len("variants/"):-len(".ssd")] for name in system_files() if name.startswith("variants/")]


def parameter_set_names() -> set:
    """The names of the project's own parameter sets (``<set>`` of ``parameters/<set>.<Component>.ssv``)."""
    return {name[len("parameters/"):].split(".", 1)[0] for name in system_files() if name.startswith("parameters/")}


def to_simulation_result(run, preset_name: str = "", controller: str = "", scenario: str = "", *,
                         plant=None, eso_gains=None) -> SimulationResult:
    """The outputs of a co-simulation of this system as a :class:`SimulationResult` (result.py columns).

    Parameters
    ----------
    run : quav_ftc.cosim.master.CoSimulationRun
    preset_name, controller, scenario : str
        Labels for ``meta``.
    plant : quav_ftc.core.plant.Plant or quav_ftc.core.rotors.RotorPlant, optional
        The plant the Plant FMU ran (its Table 1 values and coupling; for ``rotors`` its airframe too, and
        the result then has ``rotor_thrust``, the core's applied thrusts of the recorded motor states), and
    eso_gains : array_like (6,), optional
        the Controller's ESO input gains (``Controller.eso_gains`` of its preset): with both,
        ``total_disturbance`` is the true total disturbance (:func:`true_total_disturbance`);
        without, NaN (``eso_estimation_error`` is then undefined).
    """
    col = run.column
    state = np.column_stack([col(f"Plant.{n}") for n in STATE_NAMES])
    reference = np.column_stack([col("Scenario.X_ref"), col("Scenario.Y_ref"), col("Scenario.Z_ref"),
                                 col("Controller.theta_d"), col("Controller.phi_d"), col("Scenario.psi_ref")])
    n = run.t.size
    control = np.column_stack([col(f"Controller.{c}") for c in CONTROL_NAMES]).reshape(n, 7)
    effectiveness = np.column_stack([col(f"Scenario.{c}") for c in EFFECTIVENESS_NAMES]).reshape(n, 6)
    disturbance = np.column_stack([col(f"Scenario.{c}") for c in DISTURBANCE_NAMES]).reshape(n, 6)
    extra = {}
    if isinstance(plant, RotorPlant):
        rotor_inputs = np.column_stack([col(f"Scenario.{c}") for c in ROTOR_INPUT_NAMES]).reshape(n, 8)
        motors = np.column_stack([col(f"Plant.{c}") for c in MOTOR_NAMES]).reshape(n, 4)
        extra["rotor_thrust"], accelerations = rotor_thrust_and_accelerations(plant, state, control, rotor_inputs,
                                                                              disturbance, motors)
    if plant is not None and eso_gains is not None:
        eso_input = np.column_stack([col(f"Controller.{c}") for c in ESO_INPUT_NAMES]).reshape(n, 6)
        if isinstance(plant, RotorPlant):
            truth = accelerations - np.asarray(eso_gains, dtype=float) * eso_input
        else:
            truth = true_total_disturbance(plant, eso_gains, state, control, effectiveness, disturbance, eso_input)
    else:
        truth = np.full((n, 6), np.nan)
    return SimulationResult(
        t=run.t.copy(), state=state, reference=reference, control=control, effectiveness=effectiveness,
        disturbance=disturbance, eso=np.column_stack([col(f"Controller.{c}") for c in ESO_NAMES]).reshape(n, 6, 3),
        total_disturbance=truth,
        status="ok" if run.status == "ok" else "diverged", message=run.message, **extra,
        meta={"preset": preset_name, "controller": controller, "scenario": scenario, "sample_time": run.meta["step_size"],
              "samples": n, **{f"cosim_{k}": v for k, v in run.meta.items()}},
    )


def rotor_thrust_and_accelerations(plant: RotorPlant, state, control, rotor_inputs, disturbance, motors) -> tuple:
    """Row by row, the applied rotor thrusts (N, 4) and the true accelerations (N, 6) of the rotors coupling.

    The core's :meth:`RotorPlant.held_thrust` and :meth:`RotorPlant.accelerations_now` with the plant's motors
    set to the recorded motor states (the Plant FMU's ``motor_rotor*`` outputs), as the reference simulator
    records them at the start of each sample; a row with a non-finite value gets NaN. ``plant``'s motor
    states are left at the last row's.
    """
    n = state.shape[0]
    thrust, accelerations = np.full((n, 4), np.nan), np.full((n, 6), np.nan)
    finite = np.isfinite(np.hstack([state, control, rotor_inputs, disturbance, motors])).all(axis=1)
    for k in np.flatnonzero(finite):
        plant.set_state(motors[k])
        u, inputs = control[k].tolist(), rotor_inputs[k].tolist()
        thrust[k] = plant.held_thrust(u, inputs)
        accelerations[k] = plant.accelerations_now(state[k].tolist(), u, inputs, disturbance[k].tolist())
    return thrust, accelerations


def true_total_disturbance(plant, eso_gains, state, control, effectiveness, disturbance, eso_input) -> np.ndarray:
    """Row by row, what each ESO's Z3 should equal: :func:`quav_ftc.core.plant.total_disturbance`.

    The core's function on the recorded rows (the state, the held control, rho, F and the input each
    ESO was fed at that sample), as the reference simulator records it; a row with a non-finite
    value (the last rows of a failing run) gets NaN.

    Returns
    -------
    numpy.ndarray (N, 6)
    """
    truth = np.full((state.shape[0], 6), np.nan)
    finite = np.isfinite(np.hstack([state, control, effectiveness, disturbance, eso_input])).all(axis=1)
    for k in np.flatnonzero(finite):
        truth[k] = total_disturbance(plant, state[k], control[k], effectiveness[k], disturbance[k], eso_input[k],
                                     eso_gains)
    return truth
