"""What a standalone FMU costs against the linked one: size, cold instantiation, per-step time (not a test).

Per quadrotor FMU, both kinds built in this run and measured side by side:

- the zipped size of the .fmu;
- cold instantiation: a new process of the C host (tests/pyfmu_build/c_host.c, no Python in it)
  that loads the FMU, instantiates, initialises, takes no step and exits, timed from outside
  (median of ``--repeats`` processes; the two kinds alternate);
- the per-step cost: ``fmi2SetReal`` + ``fmi2DoStep`` + ``fmi2GetReal`` in the C host with the
  inputs of tests/fmus/test_fmu_standalone.py (the host's median over its repeats, in turns).

Targets of the standalone kind: at most 20 MB zipped, instantiation under 1 s, per step within
1.1x of the linked FMU.

    python3 benchmarks/fmus/standalone_cost.py [--steps N] [--repeats R] [--json OUT]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from pyfmu_build.builder import fmi2_header_dir
from quav_ftc.fmus.build import build_fmus

REPO = Path(__file__).resolve().parents[2]


def _host_support():
    # by file: tests/ on sys.path would make tests/pyfmu_build shadow the pyfmu_build package
    spec = importlib.util.spec_from_file_location("host_support", REPO / "tests" / "host_support.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


compile_c_host, host_command = _host_support().compile_c_host, _host_support().host_command

#: FMU -> (driven inputs, read outputs), as in tests/fmus/test_fmu_standalone.py.
DRIVEN = {
    "QuadrotorPlant": (["U1", "U_X", "U_Y", "U_Z", "U_theta", "U_phi", "U_psi"], ["X", "Y", "Z", "psi"]),
    "FaultTolerantController": (["X", "Y", "Z", "theta", "phi", "psi"], ["U1", "U_X", "U_Y", "U_Z", "U_psi"]),
    "Scenario": ([], ["X_ref", "Y_ref", "Z_ref", "rho_Z"]),
}
KINDS = ("linked", "standalone")


def _unzip(fmu: Path, root: Path) -> Path:
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(root / fmu.stem)
    return root / fmu.stem


def _run(command: list[str]) -> subprocess.CompletedProcess:
    result = subprocess.run(command, capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"}, timeout=600)
    if result.returncode != 0:
        raise RuntimeError(f"{' '.join(command[:3])} failed: {result.stderr[-2000:]}")
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="steps per timed run (default 20000)")
    parser.add_argument("--repeats", type=int, default=7, help="processes / repeats per measurement (default 7)")
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="standalone_cost_") as scratch:
        scratch = Path(scratch)
        fmus, build_s = {}, {}
        for kind in KINDS:
            started = time.perf_counter()
            fmus[kind] = build_fmus(scratch / kind, standalone=kind == "standalone")
            build_s[kind] = time.perf_counter() - started
        host = compile_c_host(scratch, fmi2_header_dir())
        report = {"steps": args.steps, "repeats": args.repeats, "build_s": build_s, "fmus": {}}
        for name, (inputs, outputs) in DRIVEN.items():
            unzipped = {kind: _unzip(fmus[kind][name], scratch / f"{kind}_unzipped") for kind in KINDS}
            instantiate = {kind: [] for kind in KINDS}
            for _ in range(args.repeats):
                for kind in KINDS:
                    started = time.perf_counter()
                    _run(host_command(host, unzipped[kind], 0, inputs, outputs))
                    instantiate[kind].append(time.perf_counter() - started)
            per_step = {kind: [] for kind in KINDS}
            for _ in range(args.repeats):
                for kind in KINDS:
                    out = _run(host_command(host, unzipped[kind], args.steps, inputs, outputs)).stdout
                    per_step[kind].append(float(out.split("seconds_per_step")[1]))
            row = {kind: {"zipped_mb": fmus[kind][name].stat().st_size / 1e6,
                          "instantiate_s": statistics.median(instantiate[kind]),
                          "step_us": 1e6 * statistics.median(per_step[kind])} for kind in KINDS}
            # the ratio within each repeat (the two kinds ran back to back), then the median of those
            row["step_ratios_per_repeat"] = [s / lk for s, lk in zip(per_step["standalone"], per_step["linked"])]
            row["step_ratio"] = statistics.median(row["step_ratios_per_repeat"])
            report["fmus"][name] = row
    print(f"{'FMU':<24} {'kind':<11} {'zipped MB':>9} {'instantiate s':>13} {'us/step':>8}")
    for name, row in report["fmus"].items():
        for kind in KINDS:
            values = row[kind]
            print(f"{name:<24} {kind:<11} {values['zipped_mb']:>9.2f} {values['instantiate_s']:>13.3f} "
                  f"{values['step_us']:>8.2f}")
        print(f"{'':<24} standalone/linked per step, median of the per-repeat ratios: {row['step_ratio']:.3f} "
              f"(per repeat {min(row['step_ratios_per_repeat']):.3f}-{max(row['step_ratios_per_repeat']):.3f})")
    print(f"build time, all three: linked {build_s['linked']:.1f} s, standalone {build_s['standalone']:.1f} s")
    if args.json:
        args.json.write_text(json.dumps(report, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
