"""Shared by the Model Exchange tests of pyfmu_build (FMI 2.0 and 3.0): the Spring slave, its exact trajectory, and
driving an FMPy FMU2Model or FMU3Model (evaluations, RK4, refused calls)."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from pyfmu_test_support import SLAVES
from scipy.integrate import solve_ivp

SPRING = SLAVES / "spring.py"
#: Spring's parameters (k, c, m) and initial state (x, v) at their start values.
K, C, M, X0, V0 = 4.0, 0.5, 1.0, 1.0, 0.0


def vector(values) -> ctypes.Array:
    return (ctypes.c_double * len(values))(*values)


def exact(times, k=K, c=C, m=M, u=0.0) -> np.ndarray:
    """The spring's trajectory by solve_ivp at tight tolerance (the ground truth)."""
    solution = solve_ivp(lambda t, y: [y[1], (u - k * y[0] - c * y[1]) / m], (0.0, float(times[-1])), [X0, V0],
                         method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    return solution.sol(times)


def derivatives_at(model, time: float, x) -> list[float]:
    """One evaluation: set the time and the states, get the derivatives (FMI 2.0 or 3.0 model)."""
    model.setTime(time)
    model.setContinuousStates(vector(x), len(x))
    dx = (ctypes.c_double * len(x))()
    get = model.getContinuousStateDerivatives if hasattr(model, "getContinuousStateDerivatives") \
        else model.getDerivatives
    get(dx, len(x))
    return list(dx)


def rk4(model, x, steps: int, h: float) -> list[float]:
    """Classical RK4 through the FMU's derivatives, in tests/pyfmu_build/c_host_me.c's order of arithmetic."""
    x = list(x)
    for step in range(steps):
        t = step * h
        k1 = derivatives_at(model, t, x)
        k2 = derivatives_at(model, t + 0.5 * h, [a + 0.5 * h * b for a, b in zip(x, k1)])
        k3 = derivatives_at(model, t + 0.5 * h, [a + 0.5 * h * b for a, b in zip(x, k2)])
        k4 = derivatives_at(model, t + 1.0 * h, [a + 1.0 * h * b for a, b in zip(x, k3)])
        x = [a + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]
        model.setTime(t + h)
        model.setContinuousStates(vector(x), len(x))
        assert model.completedIntegratorStep() == (False, False)
    return x


def refused(model, call, *args) -> str:
    """The messages of a call that must return fmi2Error/fmi3Error (FMPy raises), logged to ``model.recorder``."""
    before = len(model.recorder.messages)
    with pytest.raises(FMICallException):
        call(*args)
    return "\n".join(text for _, _, text in model.recorder.messages[before:])
