"""A slave whose step is interrupted on request: a SIGINT it sends itself, a KeyboardInterrupt it raises, or a
long busy step for a SIGINT from outside to land in."""

import signal
import time

from pyfmu_build import Enumeration, Integer, Real, Slave


class Interruptible(Slave):
    """Counts steps; when the input ``u`` is 2.0 the step is interrupted as ``how`` says."""

    how = Enumeration("raise", items=("raise", "signal", "spin"), declared_type="How", causality="parameter",
                      description="raise: raise KeyboardInterrupt; signal: signal.raise_signal(SIGINT); "
                                  "spin: busy for spin_s seconds (for a SIGINT from outside)")
    spin_s = Real(5.0, causality="parameter", unit="s", description="how long a 'spin' step is busy")
    u = Real(0.0, causality="input", description="2.0 interrupts the step")
    count = Integer(causality="output", initial="exact", start=0, description="steps completed")

    def setup(self, start_time):
        self.count = 0

    def step(self, time_, step_size):
        if self.u == 2.0:
            if self.how == "raise":
                raise KeyboardInterrupt
            if self.how == "signal":
                signal.raise_signal(signal.SIGINT)
            else:
                end = time.perf_counter() + self.spin_s
                while time.perf_counter() < end:
                    pass
        self.count += 1
