"""The benchmark slave (see euler_slave.py) written for pythonfmu 0.7.0, for the side-by-side comparison."""

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Real


class EulerPythonFMU(Fmi2Slave):
    """Six double integrators, semi-implicit Euler."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u1 = 0.0
        self.u2 = 0.0
        self.u3 = 0.0
        self.u4 = 0.0
        self.u5 = 0.0
        self.u6 = 0.0
        self.y1 = 0.0
        self.y2 = 0.0
        self.y3 = 0.0
        self.y4 = 0.0
        self.y5 = 0.0
        self.y6 = 0.0
        self.y7 = 0.0
        self.y8 = 0.0
        self.y9 = 0.0
        self.y10 = 0.0
        self.y11 = 0.0
        self.y12 = 0.0
        for i in range(1, 7):
            self.register_variable(Real(f"u{i}", causality=Fmi2Causality.input))
        for i in range(1, 13):
            self.register_variable(Real(f"y{i}", causality=Fmi2Causality.output, initial=Fmi2Initial.exact))

    def do_step(self, current_time, step_size):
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
        return True
