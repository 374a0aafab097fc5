"""The benchmark slave (see euler_slave.py) written for pythonfmu3 0.3.4 (FMI 3.0), for the side-by-side comparison."""

from pythonfmu3 import Float64, Fmi3Causality, Fmi3Initial, Fmi3Slave, Fmi3Variability


class EulerPythonFMU3(Fmi3Slave):
    """Six double integrators, semi-implicit Euler."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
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
        # FMI 3.0 requires the independent variable
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        for i in range(1, 7):
            self.register_variable(Float64(f"u{i}", causality=Fmi3Causality.input))
        for i in range(1, 13):
            self.register_variable(Float64(f"y{i}", causality=Fmi3Causality.output, initial=Fmi3Initial.exact))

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
