"""Slave that bundles the package `gadgets` and imports it in the three absolute forms."""

import gadgets.core
from gadgets import FACTOR
from gadgets.core import scaled

from pyfmu_build import Real, Slave


class PackageUser(Slave):
    """y = FACTOR * u, computed through the bundled package."""

    bundle = ("gadgets",)
    u = Real(1.0, causality="input")
    y = Real(causality="output")

    def setup(self, start_time):
        self.step(start_time, 0.0)

    def step(self, time, step_size):
        self.y = scaled(self.u) if gadgets.core.FACTOR == FACTOR else float("nan")
