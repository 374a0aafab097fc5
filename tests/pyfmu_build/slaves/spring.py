"""A damped spring-mass with continuous states: a Model Exchange and co-simulation FMU in one archive."""

from pyfmu_build import Real, Slave


class Spring(Slave):
    """m x'' = u - k x - c x' as the states x, v; the host integrates (Model Exchange) or step() does (RK4)."""

    default_experiment = {"start_time": 0.0, "stop_time": 2.0, "step_size": 1e-3}

    k = Real(4.0, causality="parameter", variability="tunable", description="spring constant")
    c = Real(0.5, causality="parameter", description="damping")
    m = Real(1.0, causality="parameter", description="mass")
    u = Real(0.0, causality="input", description="force")
    x = Real(1.0, causality="output", initial="exact", description="position (a continuous state)")
    v = Real(0.0, causality="output", initial="exact", description="velocity (a continuous state)")
    der_x = Real(causality="local", name="der(x)")
    der_v = Real(causality="local", name="der(v)")
    energy = Real(causality="output", description="stored energy, a function of the states")
    state_derivatives = {"x": "der_x", "v": "der_v"}
    output_dependencies = {"x": (), "v": (), "energy": ()}

    def setup(self, start_time):
        if not self.m > 0.0:
            raise ValueError(f"parameter m = {self.m!r}: must be > 0")
        self.derivatives(start_time)

    def derivatives(self, time):
        x, v = self.x, self.v
        self.der_x = v
        self.der_v = (self.u - self.k * x - self.c * v) / self.m
        self.energy = 0.5 * (self.k * x * x + self.m * v * v)

    def step(self, time, step_size):
        # co-simulation: four RK4 sub-steps of the same right-hand side, inputs held
        h = step_size / 4

        def rate(x, v):
            return v, (self.u - self.k * x - self.c * v) / self.m

        x, v = self.x, self.v
        for _ in range(4):
            k1 = rate(x, v)
            k2 = rate(x + 0.5 * h * k1[0], v + 0.5 * h * k1[1])
            k3 = rate(x + 0.5 * h * k2[0], v + 0.5 * h * k2[1])
            k4 = rate(x + h * k3[0], v + h * k3[1])
            x += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        self.x, self.v = x, v
        self.derivatives(time + step_size)
