"""Random FMI call sequences with random values (Hypothesis) on an FMU in this process: every call
returns a status (FMPy raises on an error status), none crashes the host or hangs it, and an output
read after a successful step is finite."""

from __future__ import annotations

import math
import time

from fmpy.fmi1 import FMICallException
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pyfmu_test_support import open_slave

VALUES = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -1.0, 1e308, -1e308,
                                                                                       1e-300, 0.1]))
TIMES = st.one_of(st.floats(-10.0, 10.0), st.sampled_from([0.0, 1e-3, 1e300, -1e-3, math.nan, math.inf]))
STEP_ON = st.tuples(st.just("step_on"), st.one_of(st.floats(1e-6, 0.1), TIMES))
# stepping on from the current time, drawn three times as often, so that sequences get far enough
CALLS = st.lists(st.one_of(STEP_ON, STEP_ON, STEP_ON,
    st.tuples(st.just("setup"), TIMES), st.tuples(st.just("enter")), st.tuples(st.just("exit")),
    st.tuples(st.just("set"), st.sampled_from(["k", "tau", "u", "y"]), VALUES),
    st.tuples(st.just("get"), st.sampled_from(["k", "tau", "u", "y"])),
    st.tuples(st.just("step"), TIMES, TIMES), st.tuples(st.just("reset")), st.tuples(st.just("terminate")),
    st.tuples(st.just("state")), st.tuples(st.just("bytes"), st.binary(max_size=64))), min_size=3, max_size=25)
#: Longest any one call may take [s]: the slowest legal call here is a step of a few sub-steps.
CALL_LIMIT_S = 5.0


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(st.booleans(), CALLS)
def test_random_call_sequences_return_statuses_and_never_non_finite_outputs(unzipped, initialised, calls):
    slave = open_slave(unzipped["Lag"])
    vr = slave.vr
    now = 0.0  # the time a well-behaved host would step from ("step_on")
    if initialised:  # half the sequences start from a running FMU, so that they reach the stepping calls
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
    try:
        for call in calls:
            started = time.monotonic()
            stepped = False
            try:
                kind = call[0]
                if kind == "setup":
                    slave.setupExperiment(startTime=call[1])
                elif kind == "enter":
                    slave.enterInitializationMode()
                elif kind == "exit":
                    slave.exitInitializationMode()
                elif kind == "set":
                    slave.setReal([vr[call[1]]], [call[2]])
                elif kind == "get":
                    slave.getReal([vr[call[1]]])
                elif kind == "step":
                    slave.doStep(call[1], call[2])
                    stepped = True
                elif kind == "step_on":
                    slave.doStep(now, call[1])
                    now += call[1]
                    stepped = True
                elif kind == "reset":
                    slave.reset()
                elif kind == "terminate":
                    slave.terminate()
                elif kind == "state":
                    state = slave.getFMUstate()
                    slave.setFMUstate(state)
                    slave.freeFMUstate(state)
                else:
                    slave.deSerializeFMUstate(call[1])
            except FMICallException:
                continue  # an error status: allowed, the FMU logged why
            finally:
                assert time.monotonic() - started < CALL_LIMIT_S, call
            if stepped:
                assert all(math.isfinite(v) for v in slave.getReal([vr["y"]])), call
    finally:
        slave.freeInstance()
