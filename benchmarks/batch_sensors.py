"""The batched measurement (quav_ftc/core/batch_sensors.py) against the scalar one, side by side.

Per batch size N: the time of one sample's measurement of the whole batch, scalar (``Measurement.measure``
run by run, on the lists the scalar simulator passes) and batched (``BatchMeasurement.measure``), as the
median of ``--repeats`` timings of ``--samples`` consecutive samples each; the batch's table bytes; and the
time to build the batch from the scalar objects for a run of ``--duration`` s at 1 ms, and the bytes per sample
a scalar ``Measurement`` holds (tracemalloc). Every run has a
sensor model of its own (noise of its own seed, a bias, a delay of 1-20 samples and a frozen window), the
worst case for the tables (runs with equal models share them). The kernels are compiled before timing.

    python3 benchmarks/batch_sensors.py
"""

from __future__ import annotations

import argparse
import statistics
import time
import tracemalloc

import numpy as np

from quav_ftc.core.batch_sensors import BatchMeasurement
from quav_ftc.core.sensors import Measurement, SensorFault, Sensors

DT = 0.001


def _sensors(seed: int) -> Sensors:
    return Sensors(seed=seed, faults=(
        SensorFault("Z", "noise", 0.01), SensorFault("X", "bias", 0.1, start=0.01),
        SensorFault("theta", "delay", 1 + seed % 20, start=0.005), SensorFault("phi_dot", "frozen", start=0.02),
    ))


def _median_per_sample(step, samples: int, repeats: int) -> float:
    times = []
    for r in range(repeats):
        started = time.perf_counter()
        for k in range(samples):
            step(r * samples + k)
        times.append((time.perf_counter() - started) / samples)
    return statistics.median(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 10, 100, 1000])
    parser.add_argument("--samples", type=int, default=200, help="samples per timing (default 200)")
    parser.add_argument("--repeats", type=int, default=5, help="timings per median (default 5)")
    parser.add_argument("--duration", type=float, default=50.0, help="run length for the build time (default 50 s)")
    args = parser.parse_args(argv)
    n = args.samples * args.repeats
    t = np.arange(n) * DT
    x = np.random.default_rng(0).standard_normal((12, max(args.sizes)))
    BatchMeasurement.from_measurements([Measurement(_sensors(0), t, DT)], n).measure(0, x[:, :1])  # compile
    print(f"{'runs':>6} {'scalar [us/sample]':>19} {'batched [us/sample]':>20} {'ratio':>7} {'tables [B/sample]':>18}")
    for size in args.sizes:
        scalars = [Measurement(_sensors(j), t, DT) for j in range(size)]
        batch = BatchMeasurement.from_measurements([Measurement(_sensors(j), t, DT) for j in range(size)], n)
        xb = x[:, :size].copy()
        rows = [tuple(row) for row in xb.T.tolist()]

        def scalar_step(k, scalars=scalars, rows=rows):
            for m, row in zip(scalars, rows):
                m.measure(k, row)

        scalar = _median_per_sample(scalar_step, args.samples, args.repeats)
        batched = _median_per_sample(lambda k, batch=batch, xb=xb: batch.measure(k, xb), args.samples, args.repeats)
        per_sample = (batch._traces.nbytes + batch._masks.nbytes) / n
        print(f"{size:>6} {scalar * 1e6:>19.2f} {batched * 1e6:>20.2f} {scalar / batched:>7.1f} {per_sample:>18.0f}")
    samples = int(round(args.duration / DT))
    grid = np.arange(samples) * DT
    started = time.perf_counter()
    scalars = [Measurement(_sensors(j), grid, DT) for j in range(10)]
    built = time.perf_counter()
    BatchMeasurement.from_measurements(scalars, samples)
    done = time.perf_counter()
    print(f"build for a {args.duration:g} s run at 1 ms, per run: scalar Measurement {(built - started) / 10:.3f} s, "
          f"then BatchMeasurement.from_measurements {(done - built) / 10:.3f} s")
    del scalars
    tracemalloc.start()
    scalar = Measurement(_sensors(1), grid, DT)
    held = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    del scalar
    print(f"a scalar Measurement holds {held / samples:.0f} B/sample")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
