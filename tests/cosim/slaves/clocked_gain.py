"""Sampled proportional controller with a periodic input clock (FMI 3.0): u = kp (r - y) at each tick, held between.

``ClockedGain``: the interval is the parameter ``period`` (intervalVariability fixed, read by the host
after initialisation); ``ClockedGainConstant``: 0.1 s written in the modelDescription (constant). In an
FMI 2.0 build the clock is left out and every doStep samples (``fmi2="step"``), as sampled_gain.py.
"""

from pyfmu_build import Clock, Real, Slave


class ClockedGain(Slave):
    """u = kp (r - y), sampled at the ticks of a clock of interval ``period``."""

    kp = Real(3.0, causality="parameter", description="gain")
    period = Real(0.1, causality="parameter", variability="fixed", description="sample interval [s]")
    r = Real(0.0, causality="input", description="reference")
    y = Real(0.0, causality="input", description="measurement")
    u = Real(causality="output", variability="discrete", description="held control")
    tick = Clock("sample_interval", clocks=("u",), fmi2="step")

    def sample_interval(self):
        return self.period

    def setup(self, start_time):
        self.u = self.kp * (self.r - self.y)

    def step(self, time, step_size):
        self.u = self.kp * (self.r - self.y)


class ClockedGainConstant(ClockedGain):
    """The same with a constant interval of 0.1 s."""

    tick = Clock(0.1, clocks=("u",), fmi2="step")
