"""Continuous source r(t) = a + b t: its output at communication point t is r(t)."""

from pyfmu_build import Real, Slave


class RampSource(Slave):
    """r(t) = a + b t."""

    a = Real(0.5, causality="parameter", description="offset")
    b = Real(2.0, causality="parameter", description="slope")
    r = Real(causality="output", description="ramp value")

    def setup(self, start_time):
        self.r = self.a + self.b * start_time

    def step(self, time, step_size):
        self.r = self.a + self.b * (time + step_size)
