"""Continuous integrator x' = u + d with the inputs held over the step (exact for held inputs)."""

from pyfmu_build import Real, Slave


class Integrator(Slave):
    """x' = u + d."""

    x0 = Real(1.0, causality="parameter", description="initial value")
    u = Real(0.0, causality="input", description="control")
    d = Real(0.0, causality="input", description="disturbance")
    x = Real(causality="output", description="state")

    def setup(self, start_time):
        self.x = self.x0

    def step(self, time, step_size):
        if self.x > 1e6:
            return False
        self.x += step_size * (self.u + self.d)
