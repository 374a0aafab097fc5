"""Twin slave A: module name `model` and helper `helper` are shared with the other twin."""

import helper

from pyfmu_build import Real, Slave


class Model(Slave):
    """Adds the helper's OFFSET to the time."""

    model_identifier = "TwinA"
    bundle = ("helper",)
    y = Real(causality="output")

    def setup(self, start_time):
        self.y = helper.OFFSET + start_time

    def step(self, time, step_size):
        self.y = helper.OFFSET + time + step_size
