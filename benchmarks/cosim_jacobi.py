"""What Jacobi's one-step delay does to the metrics: the .ssp under Gauss-Seidel and under Jacobi.

Every controller on every paper fault case (50 s at 1 ms), each run twice with our master
(``--algorithm gauss-seidel`` = the sampled-data loop, equal to the reference simulator, and
``jacobi``, where the plant applies the controller's previous sample), metrics as in
``quav-ftc reproduce``. Prints a markdown table (Jacobi value, Gauss-Seidel value, relative change)
and writes every metric of both runs to ``--json``.

Run::

    python3 benchmarks/cosim_jacobi.py                      # 18 runs of 50 s, 2 processes (minutes)
    python3 benchmarks/cosim_jacobi.py --duration 30 --jobs 1
    python3 benchmarks/cosim_jacobi.py --preset-set rigid_body
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

CONTROLLERS = ("adrc", "cc1", "cc2")
CASES = ("none", "constant", "time_varying")
#: (channel, metric) columns of the printed table.
COLUMNS = (("X", "rmse"), ("Y", "rmse"), ("Z", "rmse"), ("psi", "rmse"), ("Z", "max_abs_error_post_fault"),
           ("Z", "recovery_time_relative_s"), ("Z", "control_effort"), ("Z", "chattering_index"))


def _run(ssp, preset_set, controller, case, algorithm, duration):
    from quav_ftc.core.metrics import run_metrics
    from quav_ftc.paper.simulate import simulate_ssp_file

    outcome = simulate_ssp_file(ssp, [preset_set, controller, case], stop_time=duration, algorithm=algorithm)
    return outcome.result.status, run_metrics(outcome.result, outcome.scenario)


def _format(value) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value:.4g}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=50.0)
    parser.add_argument("--preset-set", default="table1", choices=("table1", "rigid_body"))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--ssp", type=Path, default=None, help="an archive of quav-ftc build (default: build one)")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)

    from quav_ftc.system.archive import default_ssp

    ssp = args.ssp or default_ssp()
    tasks = {(c, case, a): (ssp, args.preset_set, c, case, a, args.duration)
             for c in CONTROLLERS for case in CASES for a in ("gauss-seidel", "jacobi")}
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {key: pool.submit(_run, *task) for key, task in tasks.items()}
        results = {key: future.result() for key, future in futures.items()}

    print(f"Jacobi vs Gauss-Seidel, preset set {args.preset_set}, {args.duration:g} s at 1 ms. "
          "Cells: Jacobi / Gauss-Seidel (relative change).\n")
    print("| case | controller | " + " | ".join(f"{m} {ch}" for ch, m in COLUMNS) + " |")
    print("|---|---|" + "---|" * len(COLUMNS))
    record = {}
    for case in CASES:
        for controller in CONTROLLERS:
            (gs_status, gs), (j_status, jac) = results[(controller, case, "gauss-seidel")], results[(controller, case, "jacobi")]
            cells = []
            for channel, metric in COLUMNS:
                a, b = jac[channel][metric], gs[channel][metric]
                # a relative change of a value at rounding level (e.g. RMSE 1e-16) means nothing
                change = "" if a is None or b is None or abs(b) < 1e-9 else f" ({(a - b) / abs(b):+.2%})"
                cells.append(f"{_format(a)} / {_format(b)}{change}")
            status = "" if gs_status == j_status == "ok" else f" [{j_status}/{gs_status}]"
            print(f"| {case} | {controller}{status} | " + " | ".join(cells) + " |")
            record[f"{case}/{controller}"] = {"gauss-seidel": gs, "jacobi": jac, "status": [gs_status, j_status]}
    if args.json:
        args.json.write_text(json.dumps(record, indent=1, default=lambda v: None) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
