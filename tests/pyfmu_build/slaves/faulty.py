"""A slave that fails on request: raises in setup or step, refuses a step, logs messages."""

from pyfmu_build import Boolean, Integer, Real, Slave


class Faulty(Slave):
    """Counts steps; misbehaves at chosen steps."""

    can_get_and_set_state = False

    raise_at_step = Integer(-1, causality="parameter", variability="tunable")
    refuse_at_step = Integer(-1, causality="parameter", variability="tunable")
    wrong_type_at_step = Integer(-1, causality="parameter", variability="tunable")
    fail_setup = Boolean(False, causality="parameter")
    count = Integer(causality="output", initial="exact", start=0)
    y = Real(causality="output")

    def setup(self, start_time):
        if self.fail_setup:
            raise RuntimeError("setup failed on purpose")
        self.log("setup ran", "info")
        self.count = 0

    def step(self, time, step_size):
        if self.count == self.raise_at_step:
            raise ZeroDivisionError(f"step {self.count} failed on purpose")
        if self.count == self.refuse_at_step:
            return False
        if self.count == self.wrong_type_at_step:
            self.y = "not a number"
            return True
        if self.count == 2:
            self.log("third step is warned about", "warning")
        self.count += 1
        self.y = time + step_size
        return True
