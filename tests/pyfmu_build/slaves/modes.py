"""Enumerations: a parameter choosing a gain, an input echoed to an output, and the initial dependencies."""

from pyfmu_build import Boolean, Enumeration, Real, Slave, String

GAINS = {"slow": 0.5, "fast": 2.0, "off": 0.0}


class Modes(Slave):
    """Multiplies u by the gain the Enumeration 'mode' picks; echoes the Enumeration input 'shape'."""

    mode = Enumeration("fast", items=tuple(GAINS), declared_type="Mode", causality="parameter",
                       description="which gain")
    fallback = Enumeration(3, items=tuple(GAINS), declared_type="Mode", causality="parameter",
                           description="a second variable of the type Mode, its start given by value")
    shape = Enumeration(items=("square", "round"), declared_type="Shape", causality="input", description="a shape")
    u = Real(1.0, causality="input")
    y = Real(causality="output", description="gain times u")
    echoed = Enumeration(causality="output", items=("square", "round"), declared_type="Shape",
                         description="shape, as set")
    picked = String(causality="output", initial="exact", start="",
                    description="mode/fallback/shape as the slave reads them")
    spoil = Boolean(False, causality="input", variability="discrete",
                    description="make the next step assign an item the type does not have")
    output_dependencies = {"y": (), "echoed": ()}
    # setup() reads u for y and shape for echoed (a slave with an initial probe)
    initial_dependencies = {"y": ("u",), "echoed": ("shape",)}

    def setup(self, start_time):
        self._publish()

    def step(self, time, step_size):
        self._publish()
        if self.spoil:
            self.echoed = "triangle"

    def _publish(self):
        self.y = GAINS[self.mode] * self.u
        self.echoed = self.shape
        self.picked = f"{self.mode}/{self.fallback}/{self.shape}"
