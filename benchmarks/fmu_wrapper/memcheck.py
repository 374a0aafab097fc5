"""valgrind memcheck of the C host (no Python in the process) running a numpy-based pyfmu_build FMU.

Prints valgrind's error and leak summaries (errors: invalid accesses and definite leaks). The one suppression used
(tests/pyfmu_build/valgrind.supp) covers a known over-read of glibc's ld.so strncmp that appears
whenever a process dlopens an extension module with an $ORIGIN RPATH.

Rerun: ``python3 benchmarks/fmu_wrapper/memcheck.py [--steps 200]``
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from fmpy import read_model_description

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from pyfmu_build import build_fmu  # noqa: E402
from pyfmu_build.builder import fmi2_header_dir  # noqa: E402

TESTS = REPO / "tests" / "pyfmu_build"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="pyfmu_memcheck_") as scratch:
        scratch = Path(scratch)
        fmu = build_fmu(TESTS / "slaves" / "oscillators.py", scratch)
        unzipped = scratch / "unzipped"
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(unzipped)
        host = scratch / "c_host"
        subprocess.run(["cc", "-std=c11", "-O2", "-g", f"-I{fmi2_header_dir()}", str(TESTS / "c_host.c"),
                        "-o", str(host), "-ldl"], check=True)
        description = read_model_description(str(unzipped))
        vr = {v.name: v.valueReference for v in description.modelVariables}
        env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON") and k != "LD_PRELOAD"}
        # leaks count as errors only when definite: Python objects alive at exit are "possibly lost"
        # (the interpreter is never finalised, by design)
        command = ["valgrind", "--leak-check=full", "--errors-for-leak-kinds=definite",
                   f"--suppressions={TESTS / 'valgrind.supp'}", str(host), str(unzipped), "Oscillators",
                   description.guid, str(args.steps), "0.001",
                   ",".join(str(vr[n]) for n in ("u0", "u1", "u2")),
                   ",".join(str(vr[n]) for n in ("x0", "x1", "x2", "energy"))]
        result = subprocess.run(command, capture_output=True, text=True, env=env)
    summary = [line.split("==", 2)[2].strip() for line in result.stderr.splitlines()
               if re.search(r"==\s+(ERROR SUMMARY|(definitely|indirectly|possibly) lost|still reachable"
                            r"|Invalid (read|write))", line)]
    print(f"c_host exit status {result.returncode}; {args.steps} steps of the numpy Oscillators FMU")
    print("\n".join(summary))
    return 0 if result.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
