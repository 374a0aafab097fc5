"""Reports which variables its host set before the end of initialisation (Slave.set_by_host), with value groups."""

from pyfmu_build import Boolean, Integer, Real, RealBlock, Slave, String, VariableGroup


class HostSet(Slave):
    """Publishes set_by_host() as text; copies its inputs block to its outputs block."""

    a = Real(1.0, causality="parameter", description="a parameter the tests set to its start value")
    b = Real(2.0, causality="parameter", description="a parameter the tests leave alone")
    settings = VariableGroup({
        "n": Integer(3, causality="parameter"),
        "on": Boolean(True, causality="parameter"),
        "label": String("start", causality="parameter"),
        "k": Real(0.5, causality="parameter", variability="tunable"),
    })
    inputs = RealBlock(["u0", "u1", "u2"], "input", units="m", descriptions=lambda name: f"input {name}",
                       starts=[0.0, 1.0, 2.0])
    outputs = RealBlock(["y0", "y1", "y2"], "output", units="m", descriptions="k times the input")
    set_names = String(causality="output", initial="exact", start="",
                       description="sorted set_by_host(), comma-separated")
    set_count = Integer(causality="output", initial="exact", start=0)

    def setup(self, start_time):
        self._report()
        self._copy()

    def step(self, time, step_size):
        self._report()
        self._copy()

    def _report(self):
        names = self.set_by_host()
        self.set_names = ",".join(sorted(names))
        self.set_count = len(names)

    def _copy(self):
        HostSet.outputs.write(self, [self.k * value for value in HostSet.inputs.read(self)])
