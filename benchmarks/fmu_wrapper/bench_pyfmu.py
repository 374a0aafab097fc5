"""Per-step cost of this wrapper vs pythonfmu 0.7.0 vs a native C FMU, same model, two hosts.

The model (euler_slave.py / euler_pythonfmu.py / native_euler.c): 6 real inputs, 12 real outputs,
one Euler step. Each FMU runs STEPS steps of 1 ms, each step setReal(6 inputs), doStep,
getReal(12 outputs), driven

- by FMPy's ``FMU2Slave`` in this Python process,
- by the same FMU2Slave's lower-level calls (``fmi2SetReal(component, vr_array, n, value_array)``
  etc.) with ctypes arrays built once before the loop, which removes FMPy's per-call array
  building, so that what remains is FMPy's thin status-checking wrapper and the FMU itself, and
- by the C host tests/pyfmu_build/c_host.c (no Python in the process; pythonfmu needs
  LD_PRELOAD/PYTHONHOME/PYTHONPATH there, set here for it only).

Every (FMU, host) pair runs REPEATS times, interleaved so that machine noise hits all alike; the
report gives the median per-step time and the ratios against pythonfmu and a native C FMU.

Rerun: ``python3 benchmarks/fmu_wrapper/bench_pyfmu.py [--steps 10000] [--repeats 5] [--out FILE.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import sysconfig
import tempfile
import time
import zipfile
from pathlib import Path

from fmpy import read_model_description
from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference
from fmpy_driver import close, open_initialised

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(REPO))

from pyfmu_build import build_fmu  # noqa: E402
from pyfmu_build.builder import fmi2_header_dir, load_slave_class, model_description  # noqa: E402

INPUTS = [f"u{i}" for i in range(1, 7)]
OUTPUTS = [f"y{i}" for i in range(1, 13)]
STEP = 1e-3
HOSTS = ("FMPy", "FMPy low-level", "C host")


def input_values(step: int) -> list:
    """The inputs of step ``step``; they repeat every 5 steps."""
    return [((step + k) % 5) * 0.5 for k in range(6)]


def build_native(out_dir: Path) -> Path:
    """The native C FMU, with the modelDescription of the same interface (no state, no sources)."""
    binary = out_dir / "NativeEuler.so"
    subprocess.run(["cc", "-std=c11", "-O2", "-fPIC", "-shared", "-Wall", f"-I{fmi2_header_dir()}",
                    str(HERE / "native_euler.c"), "-o", str(binary)], check=True)
    slave_class = load_slave_class(HERE / "euler_slave.py")
    xml = model_description(slave_class, "{00000000-0000-0000-0000-0000000e1e70}", "NativeEuler")
    xml = (xml.replace('canGetAndSetFMUstate="true" canSerializeFMUstate="true"',
                       'canGetAndSetFMUstate="false" canSerializeFMUstate="false"')
           .replace(xml[xml.index("    <SourceFiles>"):xml.index("</SourceFiles>\n") + len("</SourceFiles>\n")], "")
           .replace('modelName="EulerBench"', 'modelName="NativeEuler"'))
    fmu = out_dir / "NativeEuler.fmu"
    with zipfile.ZipFile(fmu, "w") as archive:
        archive.writestr("modelDescription.xml", xml)
        archive.write(binary, "binaries/linux64/NativeEuler.so")
    return fmu


def build_pythonfmu(out_dir: Path) -> Path:
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(HERE / "euler_pythonfmu.py"),
                    "-d", str(out_dir)], check=True, capture_output=True)
    return out_dir / "EulerPythonFMU.fmu"


def compile_c_host(out_dir: Path) -> Path:
    binary = out_dir / "c_host"
    subprocess.run(["cc", "-std=c11", "-O2", "-Wall", "-Wextra", f"-I{fmi2_header_dir()}",
                    str(REPO / "tests" / "pyfmu_build" / "c_host.c"), "-o", str(binary), "-ldl"], check=True)
    return binary


def fmpy_seconds_per_step(unzipped: Path, steps: int) -> float:
    slave, vr = open_initialised(unzipped, "bench")
    vr_in, vr_out = [vr[n] for n in INPUTS], [vr[n] for n in OUTPUTS]
    start = time.perf_counter()
    for step in range(steps):
        slave.setReal(vr_in, input_values(step))
        slave.doStep(step * STEP, STEP)
        slave.getReal(vr_out)
    elapsed = time.perf_counter() - start
    close(slave)
    return elapsed / steps


def fmpy_low_level_seconds_per_step(unzipped: Path, steps: int) -> float:
    """The same loop through FMU2Slave.fmi2SetReal/fmi2DoStep/fmi2GetReal on preallocated ctypes arrays."""
    slave, vr = open_initialised(unzipped, "bench")
    vr_in = (fmi2ValueReference * len(INPUTS))(*[vr[n] for n in INPUTS])
    vr_out = (fmi2ValueReference * len(OUTPUTS))(*[vr[n] for n in OUTPUTS])
    inputs = [(fmi2Real * len(INPUTS))(*input_values(step)) for step in range(5)]
    outputs = (fmi2Real * len(OUTPUTS))()
    component, set_real, do_step, get_real = slave.component, slave.fmi2SetReal, slave.fmi2DoStep, slave.fmi2GetReal
    n_in, n_out = len(INPUTS), len(OUTPUTS)
    start = time.perf_counter()
    for step in range(steps):
        set_real(component, vr_in, n_in, inputs[step % 5])
        do_step(component, step * STEP, STEP, fmi2True)
        get_real(component, vr_out, n_out, outputs)
    elapsed = time.perf_counter() - start
    close(slave)
    return elapsed / steps


def c_host_seconds_per_step(c_host: Path, unzipped: Path, steps: int, env: dict) -> float:
    description = read_model_description(str(unzipped))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    command = [str(c_host), str(unzipped), description.coSimulation.modelIdentifier, description.guid,
               str(steps), repr(STEP), ",".join(str(vr[n]) for n in INPUTS), ",".join(str(vr[n]) for n in OUTPUTS)]
    result = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    if result.returncode != 0:
        raise RuntimeError(f"c_host failed on {unzipped.name} (rc {result.returncode}): {result.stderr[-1500:]}")
    line = next(line for line in result.stdout.splitlines() if line.startswith("seconds_per_step"))
    return float(line.split()[1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, help="also write the results as JSON here")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="bench_pyfmu_") as scratch:
        scratch = Path(scratch)
        fmus = {"pyfmu_build": build_fmu(HERE / "euler_slave.py", scratch),
                "pythonfmu": build_pythonfmu(scratch), "native C": build_native(scratch)}
        unzipped = {}
        for name, fmu in fmus.items():
            target = scratch / name.replace(" ", "_")
            with zipfile.ZipFile(fmu) as archive:
                archive.extractall(target)
            unzipped[name] = target
        c_host = compile_c_host(scratch)
        clean_env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON") and k != "LD_PRELOAD"}
        libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
        pythonfmu_env = dict(clean_env, LD_PRELOAD=str(libpython), PYTHONHOME=sys.base_prefix,
                             PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
        envs = {"pyfmu_build": clean_env, "pythonfmu": pythonfmu_env, "native C": clean_env}

        samples = {(name, host): [] for name in fmus for host in HOSTS}
        for _ in range(args.repeats):
            for name in fmus:
                samples[(name, "FMPy")].append(fmpy_seconds_per_step(unzipped[name], args.steps))
                samples[(name, "FMPy low-level")].append(fmpy_low_level_seconds_per_step(unzipped[name], args.steps))
                samples[(name, "C host")].append(
                    c_host_seconds_per_step(c_host, unzipped[name], args.steps, envs[name]))

    medians = {key: statistics.median(values) for key, values in samples.items()}
    print(f"{args.steps} steps of 1 ms, median of {args.repeats} runs, microseconds per step "
          "(setReal x6 + doStep + getReal x12)")
    print(f"{'FMU':<14}{'FMPy FMU2Slave':>16}{'FMPy low-level':>16}{'C host':>10}")
    for name in fmus:
        print(f"{name:<14}{medians[(name, 'FMPy')] * 1e6:>16.2f}{medians[(name, 'FMPy low-level')] * 1e6:>16.2f}"
              f"{medians[(name, 'C host')] * 1e6:>10.2f}")
    ratios = {}
    for host in HOSTS:
        ours = medians[("pyfmu_build", host)]
        ratios[f"pyfmu_build / pythonfmu ({host})"] = ours / medians[("pythonfmu", host)]
        ratios[f"pyfmu_build / native C ({host})"] = ours / medians[("native C", host)]
        # what each wrapper adds on top of the host's own cost (the native FMU's time)
        floor = medians[("native C", host)]
        ratios[f"wrapper cost above native: pyfmu_build / pythonfmu ({host})"] = (
            (ours - floor) / (medians[("pythonfmu", host)] - floor))
    for label, value in ratios.items():
        print(f"{label:<72}{value:>8.2f}")
    print("targets: pyfmu_build / pythonfmu (FMPy) <= 0.5; pyfmu_build / native C (FMPy) <= 2")
    if args.out:
        args.out.write_text(json.dumps({
            "steps": args.steps, "repeats": args.repeats,
            "median_us_per_step": {f"{name} | {host}": value * 1e6 for (name, host), value in medians.items()},
            "samples_us_per_step": {f"{name} | {host}": [v * 1e6 for v in values]
                                    for (name, host), values in samples.items()},
            "ratios": ratios}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
