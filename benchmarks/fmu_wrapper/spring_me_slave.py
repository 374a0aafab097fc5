"""The Model Exchange benchmark's slave for pyfmu_build: a damped spring, x' = v, v' = -k x - c v (2 states).

spring_me_pythonfmu3.py is the same model for pythonfmu3 0.3.4; bench_model_exchange.py times both.
"""

from pyfmu_build import Real, Slave


class SpringBench(Slave):
    """A damped spring with two continuous states and no inputs."""

    k = Real(4.0, causality="parameter")
    c = Real(0.5, causality="parameter")
    x = Real(1.0, causality="output", initial="exact")
    v = Real(0.0, causality="output", initial="exact")
    der_x = Real(causality="local", name="der(x)")
    der_v = Real(causality="local", name="der(v)")
    state_derivatives = {"x": "der_x", "v": "der_v"}
    output_dependencies = {"x": (), "v": ()}

    def derivatives(self, time):
        self.der_x = self.v
        self.der_v = -self.k * self.x - self.c * self.v

    def step(self, time, step_size):
        self.derivatives(time)
        self.x += step_size * self.der_x
        self.v += step_size * self.der_v
