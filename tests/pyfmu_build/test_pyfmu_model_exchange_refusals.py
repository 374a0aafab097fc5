"""The builder refuses, with the reason, continuous states and derivatives that FMI (or the wrapper) cannot express."""

from __future__ import annotations

import textwrap

import pytest
from fmpy import read_model_description

from pyfmu_build import build_fmu
from pyfmu_build.builder import BuildError

#: A valid slave with one state; each case below replaces one part of it.
TEMPLATE = '''
from pyfmu_build import Integer, Real, Slave


class Bad(Slave):
    u = Real(0.0, causality="input")
    p = Real(1.0, causality="parameter")
    x = {state}
    y = Real(causality="output")
    der_x = {derivative}
    state_derivatives = {mapping}

    def step(self, time, step_size):
        self.x += step_size * self.u
{method}
'''
DERIVATIVES = '''
    def derivatives(self, time):
        self.der_x = self.u
'''
GOOD = {"state": 'Real(0.0, causality="output", initial="exact")', "derivative": 'Real(causality="local")',
        "mapping": '{"x": "der_x"}', "method": DERIVATIVES}


@pytest.mark.parametrize("change, message", [
    ({"state": 'Integer(0, causality="output", initial="exact")'},
     "the state 'x' must be a Real: a continuous state is a real number (FMI Real/Float64), not Integer"),
    ({"state": 'Real(0.0, causality="input")'},
     "the state 'x' must be an output or a local: the integrator sets a state, so it cannot have causality 'input'"),
    ({"state": 'Real(0.0, causality="parameter")'},
     "cannot have causality 'parameter'"),
    ({"state": 'Real(0.0, causality="output", variability="discrete", initial="exact")'},
     "the state 'x' must be continuous: a continuous state changes between events, not variability 'discrete'"),
    ({"mapping": '{"x": None}'},
     "the state 'x' has no derivative; map it to the Real local or output that derivatives(time) computes"),
    ({"mapping": '{"x": "der_z"}'}, "the derivative 'der_z' must be a declared variable"),
    ({"mapping": '{"z": "der_x"}'}, "the state 'z' must be a declared Real variable (not a declared variable)"),
    ({"mapping": '{"x": "p"}'},
     "the derivative 'p' must be an output or a local that derivatives() computes, not causality 'parameter'"),
    ({"mapping": '{"x": "u"}'}, "not causality 'input'"),
    ({"derivative": 'Integer(causality="local")'}, "the derivative 'der_x' must be a Real: a derivative is a real "
                                                   "number, not Integer"),
    ({"derivative": 'Real(0.0, causality="local", initial="exact")'},
     "the derivative 'der_x' must be computed (initial 'calculated' or 'approx'), not initial 'exact'"),
    ({"mapping": '{"x": "der_x", "der_x": "y"}'},
     "the derivative 'der_x' is a continuous state itself; declare a variable of its own for the derivative"),
    ({"mapping": '{"x": "der_x", "y": "der_x"}'},
     "'der_x' is the derivative of 'x' already; each state needs a derivative of its own"),
    ({"method": ""}, "Bad.state_derivatives declares continuous states, but Bad does not implement derivatives(time)"),
    ({"mapping": "{}"}, "Bad implements derivatives(time) but declares no state_derivatives"),
    ({"mapping": '[("x", "der_x")]'}, "Bad.state_derivatives must be a dict (state attribute -> derivative attribute), "
                                      "not list"),
])
def test_the_builder_refuses_what_cannot_be_expressed_with_the_reason(tmp_path, change, message):
    source = tmp_path / "bad.py"
    source.write_text(textwrap.dedent(TEMPLATE.format(**{**GOOD, **change})))
    with pytest.raises(BuildError) as refused:
        build_fmu(source, tmp_path / "out")
    assert message in str(refused.value)
    assert str(source) in str(refused.value)
    assert not (tmp_path / "out" / "Bad.fmu").exists()


def test_the_template_itself_builds_with_both_interfaces(tmp_path):
    source = tmp_path / "good.py"
    source.write_text(textwrap.dedent(TEMPLATE.format(**GOOD)))
    fmu = build_fmu(source, tmp_path / "out")
    description = read_model_description(str(fmu))
    assert description.modelExchange is not None and description.coSimulation is not None
    assert [d.variable.name for d in description.derivatives] == ["der_x"]
