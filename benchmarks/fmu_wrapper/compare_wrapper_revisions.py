"""Per-step cost of the quadrotor FMUs with pyfmu_build/ of two git revisions, all else the same (not a test).

Exports the repository at ``--tree`` (default HEAD) twice with ``git archive``; in the first
copy ``pyfmu_build/`` is replaced by that of ``--before``. Then it runs
benchmarks/fmus/step_cost.py in the two copies by turns, ``--rounds`` times (so a change of
the machine's load hits both), each copy with its own wrapper build cache. It prints, per FMU,
the median over the rounds of ``fmi2DoStep`` and of ``fmi2DoStep - slave.step`` (what the C
wrapper and FMPy add to the slave's own step), before and after.

    python3 benchmarks/fmu_wrapper/compare_wrapper_revisions.py --before 8575f08^ [--tree HEAD] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
STEP_COST = Path("benchmarks") / "fmus" / "step_cost.py"


def export(revision: str, destination: Path, paths=()) -> None:
    """``git archive`` of ``revision`` (restricted to ``paths`` if given) unpacked into ``destination``."""
    destination.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "-C", str(REPO), "archive", revision, *paths], check=True, capture_output=True)
    subprocess.run(["tar", "-x", "-C", str(destination)], input=archive.stdout, check=True)


def step_cost_rows(tree: Path, cache: Path) -> dict[str, tuple[float, float]]:
    """One step_cost.py run in ``tree``: FMU name -> (slave.step, fmi2DoStep) in microseconds."""
    environment = dict(os.environ, PYTHONPATH=str(tree), XDG_CACHE_HOME=str(cache))
    result = subprocess.run([sys.executable, str(STEP_COST)], cwd=tree, env=environment, capture_output=True,
                            text=True, timeout=1800)
    if result.returncode != 0:
        raise RuntimeError(f"{STEP_COST} failed in {tree}:\n{result.stderr[-2000:]}")
    rows = {}
    for line in result.stdout.splitlines()[2:]:
        fields = line.split()
        # name (may hold a space), core, slave.step, fmi2DoStep, slave/core, FMU/core
        rows[" ".join(fields[:-5])] = (float(fields[-4]), float(fields[-3]))
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True, help="revision whose pyfmu_build/ is the baseline")
    parser.add_argument("--tree", default="HEAD", help="revision of everything else and of the new pyfmu_build/")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="compare_wrapper_") as scratch:
        scratch = Path(scratch)
        trees = {"before": scratch / "before", "after": scratch / "after"}
        export(args.tree, trees["after"])
        export(args.tree, trees["before"])
        shutil.rmtree(trees["before"] / "pyfmu_build")
        export(args.before, trees["before"], ["pyfmu_build"])
        samples = {which: [] for which in trees}
        for _ in range(args.rounds):
            for which, tree in trees.items():
                samples[which].append(step_cost_rows(tree, scratch / f"cache_{which}"))
    print(f"pyfmu_build/ of {args.before} (before) vs {args.tree} (after), everything else {args.tree}; "
          f"median of {args.rounds} rounds of {STEP_COST}, microseconds per step")
    print(f"{'FMU':32s} {'doStep before':>14s} {'doStep after':>13s} {'ratio':>6s} "
          f"{'overhead before':>16s} {'overhead after':>15s}")
    for name in samples["after"][0]:
        do_step = {w: statistics.median(run[name][1] for run in samples[w]) for w in trees}
        overhead = {w: statistics.median(run[name][1] - run[name][0] for run in samples[w]) for w in trees}
        print(f"{name:32s} {do_step['before']:14.1f} {do_step['after']:13.1f} "
              f"{do_step['after'] / do_step['before']:6.2f} {overhead['before']:16.1f} {overhead['after']:15.1f}")
    print("overhead = fmi2DoStep - slave.step: the C wrapper's entry into Python and value copies, plus FMPy's call")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
