"""The Model Exchange benchmark's slave (see spring_me_slave.py) written for pythonfmu3 0.3.4 (FMI 3.0)."""

from pythonfmu3 import Float64, Fmi3Causality, Fmi3Initial, Fmi3SlaveBase, Fmi3Variability, ModelExchange


class SpringPythonFMU3(Fmi3SlaveBase, ModelExchange):
    """A damped spring with two continuous states and no inputs."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.k, self.c = 4.0, 0.5
        self.x, self.v = 1.0, 0.0
        self.der_x, self.der_v = 0.0, 0.0
        continuous = Fmi3Variability.continuous
        self.register_variable(Float64("time", causality=Fmi3Causality.independent, variability=continuous))
        self.register_variable(Float64("k", causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed))
        self.register_variable(Float64("c", causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed))
        self.register_variable(Float64("x", causality=Fmi3Causality.output, variability=continuous,
                                       initial=Fmi3Initial.exact, start=1.0))
        self.register_variable(Float64("v", causality=Fmi3Causality.output, variability=continuous,
                                       initial=Fmi3Initial.exact, start=0.0))
        # derivative= is the state's value reference (x is 3, v is 4: "time" is 0)
        self.register_variable(Float64("der_x", causality=Fmi3Causality.local, variability=continuous, derivative=3))
        self.register_variable(Float64("der_v", causality=Fmi3Causality.local, variability=continuous, derivative=4))

    def get_continuous_state_derivatives(self):
        self.der_x = self.v
        self.der_v = -self.k * self.x - self.c * self.v
        return [self.der_x, self.der_v]
