"""Per-step and per-call cost of this wrapper's FMI 3.0 co-simulation against its FMI 2.0 one and pythonfmu3 0.3.4.

The model (euler_slave.py, and euler_pythonfmu3.py for pythonfmu3): 6 real inputs, 12 real outputs,
one Euler step. Three FMUs of it:

- ``pyfmu_build FMI 2.0``: ``build_fmu(euler_slave.py)``;
- ``pyfmu_build FMI 3.0``: ``build_fmu(euler_slave.py, fmi_version=3)``, the same slave class;
- ``pythonfmu3 FMI 3.0``: ``pythonfmu3 build`` of euler_pythonfmu3.py (pythonfmu3 0.3.4).

Each runs under FMPy's low-level calls on ctypes arrays built once before the loop
(``FMU2Slave.fmi2SetReal/fmi2DoStep/fmi2GetReal``, ``FMU3Slave.fmi3SetFloat64/fmi3DoStep/fmi3GetFloat64``:
FMPy's thin status-checking wrappers with their argtypes, no per-call array building), in two ways:

- per step: STEPS steps of 1 ms, each ``set`` (6 inputs), ``doStep``, ``get`` (12 outputs);
- per call: STEPS calls of each of the three alone (the inputs set, a step, the outputs read).

Every (FMU, repeat) runs in its own subprocess (``--worker``), the FMUs taking turns in each repeat
so that machine noise hits all alike (and pythonfmu3 0.3.4's instance can corrupt the heap when its
interpreter ends: a worker's crash after its result is printed is ignored). The report gives the
median time per step and per call, and the median over the repeats of the per-repeat ratios.
Target: ours (FMI 3.0) at most half of pythonfmu3's cost per call.

The Model Exchange plant's cost per derivative evaluation is measured by bench_model_exchange.py beside
this script (the same FMUs' ME interface, pythonfmu3's ME on the same slave); this script's
``open_fmu``/``--worker`` are its FMI 3.0 co-simulation counterparts.

Rerun: ``pip install pythonfmu3==0.3.4 && python3 benchmarks/fmu_wrapper/bench_fmi3.py [--steps 10000]
[--repeats 7] [--out FILE.json]``
"""

from __future__ import annotations

import argparse
import ctypes
import json
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from bench_pyfmu import INPUTS, OUTPUTS, STEP, input_values
from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference
from fmpy.fmi3 import fmi3Boolean, fmi3Float64, fmi3ValueReference
from fmpy_driver import close, open_initialised

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(REPO))

from pyfmu_build import build_fmu  # noqa: E402

#: FMU label -> FMI major version.
FMUS = {"pyfmu_build FMI 2.0": 2, "pyfmu_build FMI 3.0": 3, "pythonfmu3 FMI 3.0": 3}
MEASURES = ("step", "set", "doStep", "get")


def build_pythonfmu3(out_dir: Path) -> Path:
    subprocess.run([sys.executable, "-m", "pythonfmu3", "build", "-f", str(HERE / "euler_pythonfmu3.py"),
                    "-d", str(out_dir)], check=True, capture_output=True)
    return out_dir / "EulerPythonFMU3.fmu"


def open_fmu(unzipped: Path, version: int):
    """``(slave, set_values, set_args, do_step, step_args, get_values, get_args)``: the FMU initialised in step
    mode, its three FMPy low-level calls and their arguments on prebuilt arrays.

    ``set_args[k % 5]`` are the arguments of step ``k`` (the inputs cycle through 5 arrays);
    ``do_step(*step_args(k))`` is the step from ``k * STEP``.
    """
    slave, vr = open_initialised(unzipped, "bench")
    value, reference = (fmi3Float64, fmi3ValueReference) if version == 3 else (fmi2Real, fmi2ValueReference)
    vr_in = (reference * len(INPUTS))(*[vr[n] for n in INPUTS])
    vr_out = (reference * len(OUTPUTS))(*[vr[n] for n in OUTPUTS])
    inputs = [(value * len(INPUTS))(*input_values(step)) for step in range(5)]
    outputs = (value * len(OUTPUTS))()
    component, n_in, n_out = slave.component, len(INPUTS), len(OUTPUTS)
    if version == 3:
        # FMI 3.0 takes the number of values beside the number of value references, and returns four flags
        results = [ctypes.byref(flag) for flag in (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())]
        no_set_prior = fmi3Boolean(True)
        return (slave, slave.fmi3SetFloat64, [(component, vr_in, n_in, values, n_in) for values in inputs],
                slave.fmi3DoStep, lambda k: (component, k * STEP, STEP, no_set_prior, *results),
                slave.fmi3GetFloat64, (component, vr_out, n_out, outputs, n_out))
    return (slave, slave.fmi2SetReal, [(component, vr_in, n_in, values) for values in inputs],
            slave.fmi2DoStep, lambda k: (component, k * STEP, STEP, fmi2True),
            slave.fmi2GetReal, (component, vr_out, n_out, outputs))


def worker(unzipped: Path, version: int, steps: int) -> dict:
    """Seconds per step and per call (MEASURES) of one FMU, one repeat (the same loops for every FMU)."""
    slave, set_values, set_args, do_step, step_args, get_values, get_args = open_fmu(unzipped, version)
    # the step arguments built before the timed loops: only the FMI calls are timed
    stepping = [step_args(k) for k in range(2 * steps)]
    result = {}
    start = time.perf_counter()
    for k in range(steps):
        set_values(*set_args[k % 5])
        do_step(*stepping[k])
        get_values(*get_args)
    result["step"] = (time.perf_counter() - start) / steps
    start = time.perf_counter()
    for k in range(steps):
        set_values(*set_args[k % 5])
    result["set"] = (time.perf_counter() - start) / steps
    start = time.perf_counter()
    for k in range(steps, 2 * steps):  # the time goes on from the stepping loop's end
        do_step(*stepping[k])
    result["doStep"] = (time.perf_counter() - start) / steps
    start = time.perf_counter()
    for k in range(steps):
        get_values(*get_args)
    result["get"] = (time.perf_counter() - start) / steps
    close(slave)
    return result


def run_worker(unzipped: Path, version: int, steps: int) -> dict:
    command = [sys.executable, str(Path(__file__).resolve()), "--worker", str(unzipped), str(version), str(steps)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    line = next((line for line in done.stdout.splitlines() if line.startswith("{")), None)
    if line is None:  # no result: the worker failed before printing it
        raise RuntimeError(f"{' '.join(command)} failed ({done.returncode}): {done.stderr[-2000:]}")
    return json.loads(line)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--out", type=Path, help="also write the results as JSON here")
    parser.add_argument("--worker", nargs=3, metavar=("UNZIPPED", "VERSION", "STEPS"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        unzipped, version, steps = args.worker
        print(json.dumps(worker(Path(unzipped), int(version), int(steps))), flush=True)
        return 0
    if not 1 <= args.steps <= 10_000_000 or not 1 <= args.repeats <= 1000:
        parser.error("--steps must be in [1, 1e7] and --repeats in [1, 1000]")

    with tempfile.TemporaryDirectory(prefix="bench_fmi3_") as scratch:
        scratch = Path(scratch)
        fmus = {"pyfmu_build FMI 2.0": build_fmu(HERE / "euler_slave.py", scratch / "fmi2"),
                "pyfmu_build FMI 3.0": build_fmu(HERE / "euler_slave.py", scratch / "fmi3", fmi_version=3),
                "pythonfmu3 FMI 3.0": build_pythonfmu3(scratch)}
        unzipped = {}
        for name, fmu in fmus.items():
            target = scratch / name.replace(" ", "_").replace(".", "")
            with zipfile.ZipFile(fmu) as archive:
                archive.extractall(target)
            unzipped[name] = target
        samples = {name: {m: [] for m in MEASURES} for name in FMUS}
        for _ in range(args.repeats):
            for name, version in FMUS.items():
                for measure, seconds in run_worker(unzipped[name], version, args.steps).items():
                    samples[name][measure].append(seconds)

    medians = {name: {m: statistics.median(v) for m, v in by.items()} for name, by in samples.items()}
    print(f"{args.steps} steps of 1 ms / calls, median of {args.repeats} runs (one process each), microseconds; "
          "step = set (6 inputs) + doStep + get (12 outputs), FMPy low-level calls")
    print(f"{'FMU':<22}" + "".join(f"{m:>10}" for m in MEASURES))
    for name in FMUS:
        print(f"{name:<22}" + "".join(f"{medians[name][m] * 1e6:>10.2f}" for m in MEASURES))

    def ratio(a: str, b: str, measure: str) -> float:
        return statistics.median(x / y for x, y in zip(samples[a][measure], samples[b][measure]))

    ratios = {}
    for measure in MEASURES:
        ratios[f"ours FMI 3.0 / pythonfmu3 ({measure})"] = ratio("pyfmu_build FMI 3.0", "pythonfmu3 FMI 3.0", measure)
        ratios[f"ours FMI 3.0 / ours FMI 2.0 ({measure})"] = ratio("pyfmu_build FMI 3.0", "pyfmu_build FMI 2.0",
                                                                   measure)
    for label, value in ratios.items():
        print(f"{label:<48}{value:>8.2f}")
    print("target: ours FMI 3.0 / pythonfmu3 <= 0.5 per call")
    if args.out:
        args.out.write_text(json.dumps({
            "steps": args.steps, "repeats": args.repeats,
            "median_us": {name: {m: v * 1e6 for m, v in by.items()} for name, by in medians.items()},
            "samples_us": {name: {m: [v * 1e6 for v in vs] for m, vs in by.items()} for name, by in samples.items()},
            "ratios": ratios}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
