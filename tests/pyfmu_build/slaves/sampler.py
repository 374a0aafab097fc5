"""A sampled slave with a periodic input clock (pyfmu_build.clocks): at every tick y = 2 u + the interval."""

from pyfmu_build import Clock, Integer, Real, Slave


class Sampler(Slave):
    """Samples and holds 2 u (plus the interval, to show which step size the tick passes) at each clock tick."""

    default_experiment = {"start_time": 0.0, "stop_time": 1.0, "step_size": 0.01}

    u = Real(0.0, causality="input", description="sampled signal")
    y = Real(causality="output", description="2 u + the interval at the last tick")
    ticks = Integer(causality="output", initial="exact", start=0, description="ticks so far")
    level = Real(causality="output", description="not clocked: the last sample's u, also held")
    tick = Clock(0.01, clocks=("y", "ticks"), fmi2="step", description="the sample instants")
    output_dependencies = {"y": (), "ticks": (), "level": ()}

    def setup(self, start_time):
        self.y = 0.0
        self.ticks = 0
        self.level = self.u

    def step(self, time, step_size):
        self.y = 2.0 * self.u + step_size
        self.ticks += 1
        self.level = self.u
