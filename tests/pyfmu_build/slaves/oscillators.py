"""Three damped oscillators integrated with numpy (explicit Euler), driven by three inputs."""

import numpy as np

from pyfmu_build import Real, Slave


class Oscillators(Slave):
    """x'' + 2 zeta w x' + w^2 x = u for three independent channels, state in a numpy array."""

    omega = Real(2.0, causality="parameter", variability="tunable")
    zeta = Real(0.1, causality="parameter")
    initial_position = Real(1.0, causality="parameter", description="x(0) of channel 0; halved per channel")
    u0 = Real(0.0, causality="input")
    u1 = Real(0.0, causality="input")
    u2 = Real(0.0, causality="input")
    x0 = Real(causality="output")
    x1 = Real(causality="output")
    x2 = Real(causality="output")
    energy = Real(causality="output")

    def setup(self, start_time):
        self.state = np.zeros((2, 3))
        self.state[0] = self.initial_position * np.array([1.0, 0.5, 0.25])
        self._publish()

    def step(self, time, step_size):
        position, velocity = self.state
        u = np.array([self.u0, self.u1, self.u2])
        acceleration = u - 2.0 * self.zeta * self.omega * velocity - self.omega**2 * position
        self.state = self.state + step_size * np.vstack([velocity, acceleration])
        self._publish()

    def _publish(self):
        self.x0, self.x1, self.x2 = (float(value) for value in self.state[0])
        self.energy = float(0.5 * np.sum(self.state[1] ** 2 + self.omega**2 * self.state[0] ** 2))
