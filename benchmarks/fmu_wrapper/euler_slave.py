"""Benchmark slave for this wrapper: 6 real inputs, 12 real outputs, one Euler step per doStep.

Six double integrators: velocity y(6+i) integrates input u(i), position y(i) integrates the velocity
(semi-implicit Euler). euler_pythonfmu.py and native_euler.c implement exactly the same.
"""

from pyfmu_build import Real, Slave


class EulerBench(Slave):
    """Six double integrators, semi-implicit Euler."""

    u1 = Real(0.0, causality="input")
    u2 = Real(0.0, causality="input")
    u3 = Real(0.0, causality="input")
    u4 = Real(0.0, causality="input")
    u5 = Real(0.0, causality="input")
    u6 = Real(0.0, causality="input")
    y1 = Real(0.0, causality="output", initial="exact")
    y2 = Real(0.0, causality="output", initial="exact")
    y3 = Real(0.0, causality="output", initial="exact")
    y4 = Real(0.0, causality="output", initial="exact")
    y5 = Real(0.0, causality="output", initial="exact")
    y6 = Real(0.0, causality="output", initial="exact")
    y7 = Real(0.0, causality="output", initial="exact")
    y8 = Real(0.0, causality="output", initial="exact")
    y9 = Real(0.0, causality="output", initial="exact")
    y10 = Real(0.0, causality="output", initial="exact")
    y11 = Real(0.0, causality="output", initial="exact")
    y12 = Real(0.0, causality="output", initial="exact")

    def step(self, time, step_size):
        self.y7 += step_size * self.u1
        self.y8 += step_size * self.u2
        self.y9 += step_size * self.u3
        self.y10 += step_size * self.u4
        self.y11 += step_size * self.u5
        self.y12 += step_size * self.u6
        self.y1 += step_size * self.y7
        self.y2 += step_size * self.y8
        self.y3 += step_size * self.y9
        self.y4 += step_size * self.y10
        self.y5 += step_size * self.y11
        self.y6 += step_size * self.y12
