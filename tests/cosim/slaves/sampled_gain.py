"""Sampled proportional controller: doStep(t, h) samples r and y at t, outputs u = kp (r - y) over [t, t+h)."""

from pyfmu_build import Real, Slave


class SampledGain(Slave):
    """u = kp (r - y), sampled."""

    kp = Real(3.0, causality="parameter", description="gain")
    r = Real(0.0, causality="input", description="reference")
    y = Real(0.0, causality="input", description="measurement")
    u = Real(causality="output", variability="discrete", description="held control")

    def setup(self, start_time):
        self.u = self.kp * (self.r - self.y)

    def step(self, time, step_size):
        self.u = self.kp * (self.r - self.y)
