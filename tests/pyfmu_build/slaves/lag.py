"""First-order lag with variables of all four types (the example of pyfmu_build/slave.py)."""

from pyfmu_build import Boolean, Integer, Real, Slave, String


class Lag(Slave):
    """First-order lag y' = (k u - y) / tau."""

    default_experiment = {"start_time": 0.0, "stop_time": 1.0, "step_size": 1e-3}

    k = Real(1.0, causality="parameter", variability="tunable", description="gain")
    tau = Real(0.1, causality="parameter", unit="s", description="time constant")
    u = Real(0.0, causality="input", description="input signal")
    y = Real(causality="output", description="lagged signal")
    steps = Integer(causality="output", initial="exact", start=0)
    frozen = Boolean(False, causality="input", variability="discrete")
    label = String("lag", causality="parameter")
    echo = String(causality="output", initial="exact", start="")
    # outputs change only in step(): none depends on an input at a communication point (echo declares nothing)
    output_dependencies = {"y": (), "steps": ()}

    def setup(self, start_time):
        self.y = 0.0
        self.steps = 0
        self.echo = self.label

    def step(self, time, step_size):
        if not self.frozen:
            self.y += step_size * (self.k * self.u - self.y) / self.tau
        self.steps += 1
