"""Per derivative evaluation of Model Exchange FMUs: pyfmu_build vs pythonfmu3 0.3.4 on the same slave, and the plant.

One evaluation is what an integrator does per right-hand side: set the time, set the continuous states, get the
derivatives (``fmi2SetTime`` + ``fmi2SetContinuousStates`` + ``fmi2GetDerivatives``, in FMI 3.0
``fmi3SetTime`` + ``fmi3SetContinuousStates`` + ``fmi3GetContinuousStateDerivatives``), each time with states
that differ from the last ones (so that no FMU can answer from a cache). The FMUs:

- ``pyfmu_build FMI 2.0``: spring_me_slave.py, built by pyfmu_build (FMI 2.0, Model Exchange and co-simulation);
- ``pyfmu_build FMI 3.0``: the same slave as an FMI 3.0 FMU, when this pyfmu_build writes FMI 3.0 Model Exchange;
- ``pythonfmu3``: spring_me_pythonfmu3.py, the same model for pythonfmu3 0.3.4 (FMI 3.0 Model Exchange only);
- ``QuadrotorPlant``: the project's plant (12 states, inputs held), pyfmu_build FMI 2.0.

Hosts: FMPy's low-level calls (``fmu.fmi2SetTime(component, t)`` ... on ctypes arrays built once, what is left
being FMPy's status-checking wrapper around each C function), and for pyfmu_build's FMI 2.0 FMUs the C host
tests/pyfmu_build/c_host_me.c (classical RK4, no Python in the process; its figure is one RK4 step / 4, and one
of the four stages reuses the derivatives of the state the step ended on).

Every (FMU, host) pair runs REPEATS times, interleaved so that machine noise hits all alike; the report gives
the median microseconds per evaluation and the ratio pyfmu_build / pythonfmu3 (target: at most 0.5).

Rerun: ``python3 benchmarks/fmu_wrapper/bench_model_exchange.py [--evaluations 20000] [--repeats 7]
[--out benchmarks/fmu_wrapper/results_model_exchange.json]``
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Model

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(REPO))

from pyfmu_build import build_fmu  # noqa: E402
from pyfmu_build.builder import fmi2_header_dir, load_slave_class  # noqa: E402
from pyfmu_build.model_description import model_description3  # noqa: E402

#: The states an evaluation sets alternate between these two (per state count), so every evaluation is new.
STATE_SETS = {2: ([1.0, 0.0], [0.5, -0.25])}
PLANT_STATES = ([0.1, -0.2, 2.0, 0.05, -0.03, 0.4, 0.3, 0.0, -0.1, 0.2, -0.1, 0.5],
                [0.2, -0.1, 1.9, 0.04, -0.02, 0.3, 0.2, 0.1, -0.2, 0.1, -0.2, 0.4])


def unzip(fmu: Path, target: Path) -> Path:
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(target)
    return target


def build_pythonfmu3(out_dir: Path) -> Path:
    subprocess.run([sys.executable, "-m", "pythonfmu3", "build", "-f", str(HERE / "spring_me_pythonfmu3.py"),
                    "-d", str(out_dir)], check=True, capture_output=True)
    return out_dir / "SpringPythonFMU3.fmu"


def open_fmi2(unzipped: Path):
    """An FMU2Model in Continuous-Time Mode, and its (set_time, set_states, get_derivatives) low-level calls."""
    description = read_model_description(str(unzipped))
    model = FMU2Model(guid=description.guid, unzipDirectory=str(unzipped),
                      modelIdentifier=description.modelExchange.modelIdentifier, instanceName="bench")
    model.instantiate()
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    model.exitInitializationMode()
    model.newDiscreteStates()
    model.enterContinuousTimeMode()
    return model, (model.fmi2SetTime, model.fmi2SetContinuousStates, model.fmi2GetDerivatives)


def open_fmi3(unzipped: Path):
    """An FMU3Model in Continuous-Time Mode, and its low-level calls."""
    description = read_model_description(str(unzipped))
    model = FMU3Model(guid=description.guid, unzipDirectory=str(unzipped),
                      modelIdentifier=description.modelExchange.modelIdentifier, instanceName="bench")
    model.instantiate()
    model.enterInitializationMode(startTime=0.0)
    model.exitInitializationMode()
    model.updateDiscreteStates()
    model.enterContinuousTimeMode()
    return model, (model.fmi3SetTime, model.fmi3SetContinuousStates, model.fmi3GetContinuousStateDerivatives)


def seconds_per_evaluation(unzipped: Path, fmi_version: int, states, evaluations: int) -> float:
    model, (set_time, set_states, get_derivatives) = (open_fmi3 if fmi_version == 3 else open_fmi2)(unzipped)
    nx = len(states[0])
    arrays = [(ctypes.c_double * nx)(*values) for values in states]
    derivatives = (ctypes.c_double * nx)()
    component = model.component
    start = time.perf_counter()
    for i in range(evaluations):
        set_time(component, i * 1e-6)
        set_states(component, arrays[i & 1], nx)
        get_derivatives(component, derivatives, nx)
    elapsed = time.perf_counter() - start
    model.terminate()
    model.freeInstance()
    model.freeLibrary()
    return elapsed / evaluations


def compile_c_host(out_dir: Path) -> Path:
    binary = out_dir / "c_host_me"
    subprocess.run(["cc", "-std=c11", "-O2", "-Wall", "-Wextra", f"-I{fmi2_header_dir()}",
                    str(REPO / "tests" / "pyfmu_build" / "c_host_me.c"), "-o", str(binary), "-ldl"], check=True)
    return binary


def c_host_seconds_per_evaluation(c_host: Path, unzipped: Path, nx: int, evaluations: int, env: dict) -> float:
    description = read_model_description(str(unzipped))
    command = [str(c_host), str(unzipped), description.modelExchange.modelIdentifier, description.guid, str(nx),
               str(max(evaluations // 4, 1)), "1e-4"]
    result = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    if result.returncode != 0:
        raise RuntimeError(f"c_host_me failed on {unzipped.name} (rc {result.returncode}): {result.stderr[-1500:]}")
    line = next(line for line in result.stdout.splitlines() if line.startswith("seconds_per_evaluation"))
    return float(line.split()[1])


def fmi3_model_exchange_available() -> bool:
    """Whether this pyfmu_build writes FMI 3.0 Model Exchange (its FMI 3.0 modelDescription has <ModelExchange>)."""
    return "<ModelExchange" in model_description3(load_slave_class(HERE / "spring_me_slave.py"), "{x}", "SpringBench")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaluations", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--out", type=Path, help="also write the results as JSON here")
    args = parser.parse_args(argv)
    if not 1 <= args.evaluations <= 10_000_000 or not 1 <= args.repeats <= 100:
        parser.error("--evaluations must be 1..10000000 and --repeats 1..100")

    with tempfile.TemporaryDirectory(prefix="bench_me_") as scratch:
        scratch = Path(scratch)
        # (unzipped directory, FMI version, the two state vectors, C host state count or None)
        runs = {"pyfmu_build FMI 2.0": (unzip(build_fmu(HERE / "spring_me_slave.py", scratch / "v2"), scratch / "u2"),
                                        2, STATE_SETS[2], 2),
                "pythonfmu3": (unzip(build_pythonfmu3(scratch / "p3"), scratch / "up3"), 3, STATE_SETS[2], None),
                "QuadrotorPlant": (unzip(build_fmu(REPO / "fmu_src" / "quadrotor_plant.py", scratch / "plant"),
                                         scratch / "uplant"), 2, PLANT_STATES, 12)}
        if fmi3_model_exchange_available():
            fmu = build_fmu(HERE / "spring_me_slave.py", scratch / "v3", fmi_version=3)
            runs["pyfmu_build FMI 3.0"] = (unzip(fmu, scratch / "u3"), 3, STATE_SETS[2], None)
        c_host = compile_c_host(scratch)
        clean_env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON") and k != "LD_PRELOAD"}
        samples = {}
        for _ in range(args.repeats):
            for name, (unzipped, version, states, c_states) in runs.items():
                samples.setdefault((name, "FMPy low-level"), []).append(
                    seconds_per_evaluation(unzipped, version, states, args.evaluations))
                if c_states is not None:
                    samples.setdefault((name, "C host"), []).append(
                        c_host_seconds_per_evaluation(c_host, unzipped, c_states, args.evaluations, clean_env))

    medians = {key: statistics.median(values) for key, values in samples.items()}
    print(f"{args.evaluations} derivative evaluations (set time + set states + get derivatives), median of "
          f"{args.repeats} runs, microseconds per evaluation")
    for (name, host), value in medians.items():
        print(f"{name:<22}{host:<16}{value * 1e6:>10.2f}")
    theirs = samples[("pythonfmu3", "FMPy low-level")]
    ratios = {}
    for name in (name for name in runs if name.startswith("pyfmu_build")):
        ours = samples[(name, "FMPy low-level")]
        ratios[f"{name} / pythonfmu3 (FMPy low-level), of the medians"] = statistics.median(ours) / statistics.median(
            theirs)
        # the same round's runs are close in time: their ratio is steadier than that of medians under a varying load
        ratios[f"{name} / pythonfmu3 (FMPy low-level), median of the rounds' ratios"] = statistics.median(
            a / b for a, b in zip(ours, theirs))
    for label, value in ratios.items():
        print(f"{label:<80}{value:>8.3f}")
    print("target: pyfmu_build / pythonfmu3 <= 0.5 under FMPy's low-level calls")
    if args.out:
        args.out.write_text(json.dumps({
            "evaluations": args.evaluations, "repeats": args.repeats,
            "median_us_per_evaluation": {f"{name} | {host}": value * 1e6 for (name, host), value in medians.items()},
            "samples_us_per_evaluation": {f"{name} | {host}": [v * 1e6 for v in values]
                                          for (name, host), values in samples.items()},
            "ratios": ratios}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
