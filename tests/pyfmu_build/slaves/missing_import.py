"""A slave that imports a module its FMU lacks when PYFMU_TEST_MISSING_IMPORT is set (it is not, at build time)."""

import os

from pyfmu_build import Real, Slave

if os.environ.get("PYFMU_TEST_MISSING_IMPORT"):
    import pyfmu_test_no_such_module  # noqa: F401


class MissingImport(Slave):
    """y = u."""

    u = Real(0.0, causality="input")
    y = Real(causality="output")

    def step(self, time, step_size):
        self.y = self.u
