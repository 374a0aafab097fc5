"""Per-step cost of each quadrotor FMU, side by side with the core call it adapts (not a test).

For each FMU (plant, cc2 and adrc controller, scenario) and in one run: the core library's own
per-sample call, the slave's ``step`` called in Python (the adapter's overhead), and
``fmi2DoStep`` of the built FMU through FMPy's ``FMU2Slave`` (adds the C wrapper's entry into
Python and its value copies). The three take turns in every repeat; prints the median over the
repeats of the mean time per step and the ratios to the core call.

    python3 benchmarks/fmus/step_cost.py [--steps N] [--repeats R]

It also times the slaves' value blocks (pyfmu_build.RealBlock) on the controller's 24 inputs and
33 outputs against the plain alternatives (attribute access, ``dict.update(zip(...))``).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from pyfmu_build.builder import load_slave_class
from quav_ftc.core.controllers import make_controller
from quav_ftc.core.plant import Plant
from quav_ftc.core.presets import get_preset
from quav_ftc.core.scenario_file import paper_scenario
from quav_ftc.fmus.build import build_fmus, slave_path

H = 1e-3
HOVER = (0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
HOVER_REFERENCE = ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 0.0])


def _per_step(calls, steps: int, repeats: int) -> list:
    """Median over ``repeats`` of the mean wall time [us] per call of each of ``calls`` over ``steps`` calls.

    The calls take turns within every repeat, so a change of the machine's load hits all of them.
    """
    samples = [[] for _ in calls]
    offset = 0
    for _ in range(repeats):
        for call, times in zip(calls, samples):
            started = time.perf_counter()
            for k in range(offset, offset + steps):
                call(k)
            times.append((time.perf_counter() - started) / steps * 1e6)
        offset += steps
    return [statistics.median(times) for times in samples]


def _core_calls():
    plant = Plant()
    hover_u = plant.hover_input().tolist()
    controllers = {kind: make_controller(kind, get_preset("paper")) for kind in ("cc2", "adrc")}
    for controller in controllers.values():
        controller.reset(np.array(HOVER))
    scenario = paper_scenario("constant")

    def scenario_call(k):
        t = (k + 1) * H
        scenario.reference(t).ravel().tolist() + scenario.effectiveness(t).tolist() + scenario.disturbance(t).tolist()

    return {
        "QuadrotorPlant": lambda k: plant.advance_fast(HOVER, hover_u, [1.0] * 6, [0.0] * 6, H, 1),
        "FaultTolerantController cc2": lambda k: controllers["cc2"].step(HOVER, HOVER_REFERENCE),
        "FaultTolerantController adrc": lambda k: controllers["adrc"].step(HOVER, HOVER_REFERENCE),
        "Scenario": scenario_call,
    }


def _fmu_and_slave(name: str, fmus: dict, strings: dict, scratch: Path):
    fmu_name = name.split()[0]
    slave = load_slave_class(slave_path(fmu_name))()
    for key, value in strings.items():
        setattr(slave, key, value)
    if fmu_name == "FaultTolerantController":
        slave.Z = slave.Z_ref = 2.0
    elif fmu_name == "QuadrotorPlant":
        slave.U_Z = 9.8
    slave.setup(0.0)
    description = read_model_description(str(fmus[fmu_name]))
    unzipped = extract(str(fmus[fmu_name]), str(scratch / name.replace(" ", "_")))
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=unzipped,
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    vr = {v.name: v.valueReference for v in description.modelVariables}
    variables = {v.name: v for v in description.modelVariables}
    for key, value in strings.items():
        if variables[key].type == "Enumeration":  # a choice: fmi2SetInteger with its item's value
            items = {item.name: int(item.value) for item in variables[key].declaredType.items}
            fmu.setInteger([vr[key]], [items[value]])
        else:
            fmu.setString([vr[key]], [value])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    if fmu_name == "FaultTolerantController":
        fmu.setReal([vr["Z"], vr["Z_ref"]], [2.0, 2.0])
    elif fmu_name == "QuadrotorPlant":
        fmu.setReal([vr["U_Z"]], [9.8])
    fmu.exitInitializationMode()
    return (lambda k: slave.step(k * H, H)), (lambda k: fmu.doStep(k * H, H)), fmu


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="fmu_step_cost_") as scratch:
        fmus = build_fmus(Path(scratch) / "fmus")
        core = _core_calls()
        print(f"per-step wall time [us], median of {args.repeats} repeats of {args.steps} steps of 1 ms")
        print(f"{'FMU':32s} {'core':>8s} {'slave.step':>11s} {'fmi2DoStep':>11s} {'slave/core':>11s} {'FMU/core':>9s}")
        for name, strings in (("QuadrotorPlant", {}), ("FaultTolerantController cc2", {"controller": "cc2"}),
                              ("FaultTolerantController adrc", {"controller": "adrc"}), ("Scenario", {})):
            slave_call, fmu_call, fmu = _fmu_and_slave(name, fmus, strings, Path(scratch))
            c, s, f = _per_step((core[name], slave_call, fmu_call), args.steps, args.repeats)
            fmu.terminate()
            fmu.freeInstance()
            print(f"{name:32s} {c:8.1f} {s:11.1f} {f:11.1f} {s / c:11.2f} {f / c:9.2f}")
        _value_blocks(args.steps * 10, args.repeats)
    return 0


def _value_blocks(calls: int, repeats: int) -> None:
    """RealBlock.read/write of the controller's blocks against attribute access and update(zip(...))."""
    import operator

    slave_class = load_slave_class(slave_path("FaultTolerantController"))
    inputs, outputs = slave_class.inputs, slave_class.outputs
    slave = slave_class()
    values = [0.5] * len(outputs.names)
    by_attribute = operator.attrgetter(*inputs.names)
    namespace, names = slave.__dict__, outputs.names
    read_block, attribute_read, write_block, update_write = _per_step((
        lambda k: inputs.read(slave), lambda k: by_attribute(slave),
        lambda k: outputs.write(slave, values), lambda k: namespace.update(zip(names, values))), calls, repeats)
    print(f"\nvalue blocks [us per call, median of {repeats} repeats of {calls}]: read {len(inputs.names)} inputs "
          f"RealBlock {read_block:.2f} vs attrgetter {attribute_read:.2f}; write {len(names)} outputs "
          f"RealBlock {write_block:.2f} vs dict.update(zip) {update_write:.2f}")


if __name__ == "__main__":
    raise SystemExit(main())
